name: p1-deadend-11-sparse-corridor
description: 'P1 Fig. 11, setup 11 (passage): the sparse pocket without its end; the robot at the
  entrance, heading -0 deg. Bricks are listed in order along the walls, so consecutive bricks bound
  the gaps. Reconstructed layout (the figure is not available).'
label: passage
robot: {x: 0.0, y: 0.0, heading_deg: -0.0}
bricks:
  - {x: 0.45, y: 0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.75, y: 0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.05, y: 0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.05, y: -0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.75, y: -0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.45, y: -0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
