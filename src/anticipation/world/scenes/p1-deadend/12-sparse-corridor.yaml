name: p1-deadend-12-sparse-corridor
description: 'P1 Fig. 11, setup 12 (passage): the sparse pocket without its end; the robot at the
  entrance, heading -20 deg. Bricks are listed in order along the walls, so consecutive bricks bound
  the gaps. Reconstructed layout (the figure is not available).'
label: passage
robot: {x: 0.0, y: 0.0, heading_deg: -20.0}
bricks:
  - {x: 0.45, y: 0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.75, y: 0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.05, y: 0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 1.05, y: -0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.75, y: -0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.45, y: -0.5355, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
