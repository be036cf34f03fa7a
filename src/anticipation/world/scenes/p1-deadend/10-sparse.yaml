name: p1-deadend-10-sparse
description: 'P1 Fig. 11, setup 10 (dead end): a pocket of single bricks standing on end; the robot
  at the entrance, heading -20 deg. Bricks are listed in order along the walls, so consecutive bricks
  bound the gaps. Reconstructed layout (the figure is not available).'
label: dead_end
robot: {x: 0.0, y: 0.0, heading_deg: -20.0}
bricks:
  - {x: 0.45, y: 0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.75, y: 0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.05, y: 0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.12, y: 0.36, yaw_deg: 90.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.12, y: 0.12, yaw_deg: 90.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.12, y: -0.12, yaw_deg: 90.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.12, y: -0.36, yaw_deg: 90.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.05, y: -0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.75, y: -0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.45, y: -0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
