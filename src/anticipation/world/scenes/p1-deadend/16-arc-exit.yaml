name: p1-deadend-16-arc-exit
description: 'P1 Fig. 11, setup 16 (passage): an arc of bricks on end, radius 1.0 m, with a wide exit
  ahead; the robot at the entrance, heading -20 deg. Bricks are listed in order along the walls, so
  consecutive bricks bound the gaps. Reconstructed layout (the figure is not available).'
label: passage
robot: {x: 0.0, y: 0.0, heading_deg: -20.0}
bricks:
  - {x: 0.5736, y: 0.9848, yaw_deg: 170.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.9, y: 0.866, yaw_deg: 150.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.166, y: 0.6428, yaw_deg: 130.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.166, y: -0.6428, yaw_deg: 50.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.9, y: -0.866, yaw_deg: 30.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.5736, y: -0.9848, yaw_deg: 10.0, size: [0.115, 0.071, 0.24]}
