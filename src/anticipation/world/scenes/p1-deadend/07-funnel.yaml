name: p1-deadend-07-funnel
description: 'P1 Fig. 11, setup 7 (passage): a funnel with a wide exit; the robot at the entrance,
  heading 0 deg. Bricks are listed in order along the walls, so consecutive bricks bound the gaps.
  Reconstructed layout (the figure is not available).'
label: passage
robot: {x: 0.0, y: 0.0, heading_deg: 0.0}
bricks:
  - {x: 0.4664, y: 0.8209, yaw_deg: -14.036243467926473, size: [0.24, 0.071, 0.115]}
  - {x: 0.7888, y: 0.7403, yaw_deg: -14.036243467926473, size: [0.24, 0.071, 0.115]}
  - {x: 1.1112, y: 0.6597, yaw_deg: -14.036243467926473, size: [0.24, 0.071, 0.115]}
  - {x: 1.4336, y: 0.5791, yaw_deg: -14.036243467926473, size: [0.24, 0.071, 0.115]}
  - {x: 1.4336, y: -0.5791, yaw_deg: 14.036243467926473, size: [0.24, 0.071, 0.115]}
  - {x: 1.1112, y: -0.6597, yaw_deg: 14.036243467926473, size: [0.24, 0.071, 0.115]}
  - {x: 0.7888, y: -0.7403, yaw_deg: 14.036243467926473, size: [0.24, 0.071, 0.115]}
  - {x: 0.4664, y: -0.8209, yaw_deg: 14.036243467926473, size: [0.24, 0.071, 0.115]}
