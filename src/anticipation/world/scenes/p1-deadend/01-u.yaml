name: p1-deadend-01-u
description: 'P1 Fig. 11, setup 1 (dead end): a straight pocket 0.90 m wide of bricks on edge; the
  robot at the entrance, heading 0 deg. Bricks are listed in order along the walls, so consecutive
  bricks bound the gaps. Reconstructed layout (the figure is not available).'
label: dead_end
robot: {x: 0.0, y: 0.0, heading_deg: 0.0}
bricks:
  - {x: 0.47, y: 0.4855, yaw_deg: 0.0, size: [0.24, 0.071, 0.115]}
  - {x: 0.725, y: 0.4855, yaw_deg: 0.0, size: [0.24, 0.071, 0.115]}
  - {x: 0.98, y: 0.4855, yaw_deg: 0.0, size: [0.24, 0.071, 0.115]}
  - {x: 1.1355, y: 0.3, yaw_deg: -90.0, size: [0.24, 0.071, 0.115]}
  - {x: 1.1355, y: 0.0, yaw_deg: -90.0, size: [0.24, 0.071, 0.115]}
  - {x: 1.1355, y: -0.3, yaw_deg: -90.0, size: [0.24, 0.071, 0.115]}
  - {x: 0.98, y: -0.4855, yaw_deg: 0.0, size: [0.24, 0.071, 0.115]}
  - {x: 0.725, y: -0.4855, yaw_deg: 0.0, size: [0.24, 0.071, 0.115]}
  - {x: 0.47, y: -0.4855, yaw_deg: 0.0, size: [0.24, 0.071, 0.115]}
