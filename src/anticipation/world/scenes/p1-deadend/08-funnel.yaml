name: p1-deadend-08-funnel
description: 'P1 Fig. 11, setup 8 (passage): a funnel with a wide exit; the robot at the entrance,
  heading 20 deg. Bricks are listed in order along the walls, so consecutive bricks bound the gaps.
  Reconstructed layout (the figure is not available).'
label: passage
robot: {x: 0.0, y: 0.0, heading_deg: 20.0}
bricks:
  - {x: 0.4614, y: 0.7554, yaw_deg: -21.80140948635181, size: [0.24, 0.071, 0.115]}
  - {x: 0.725, y: 0.65, yaw_deg: -21.80140948635181, size: [0.24, 0.071, 0.115]}
  - {x: 0.9886, y: 0.5446, yaw_deg: -21.80140948635181, size: [0.24, 0.071, 0.115]}
  - {x: 0.9886, y: -0.5446, yaw_deg: 21.80140948635181, size: [0.24, 0.071, 0.115]}
  - {x: 0.725, y: -0.65, yaw_deg: 21.80140948635181, size: [0.24, 0.071, 0.115]}
  - {x: 0.4614, y: -0.7554, yaw_deg: 21.80140948635181, size: [0.24, 0.071, 0.115]}
