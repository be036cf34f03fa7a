name: p1-deadend-13-horseshoe
description: 'P1 Fig. 11, setup 13 (dead end): a horseshoe of 9 bricks on end, radius 0.55 m; the
  robot at the entrance, heading -0 deg. Bricks are listed in order along the walls, so consecutive
  bricks bound the gaps. Reconstructed layout (the figure is not available).'
label: dead_end
robot: {x: 0.0, y: 0.0, heading_deg: -0.0}
bricks:
  - {x: 0.681, y: 0.5416, yaw_deg: 170.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.8605, y: 0.4763, yaw_deg: 150.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.0068, y: 0.3535, yaw_deg: 130.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.1023, y: 0.1881, yaw_deg: 110.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.1355, y: 0.0, yaw_deg: 90.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.1023, y: -0.1881, yaw_deg: 70.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.0068, y: -0.3535, yaw_deg: 50.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.8605, y: -0.4763, yaw_deg: 30.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.681, y: -0.5416, yaw_deg: 10.0, size: [0.115, 0.071, 0.24]}
