name: p1-train-1
description: 'P1 Fig. 3 (training environments; the robot moved only inside the oval border): single
  bricks (on end, lying, on edge) scattered around. Reconstructed layout (the figure is not available).'
label: none
robot: {x: 0.0, y: 0.0, heading_deg: 0.0}
bricks:
  - {x: 0.95, y: 0.45, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.95, y: -0.5, yaw_deg: 30.0, size: [0.24, 0.115, 0.071]}
  - {x: -0.95, y: 0.5, yaw_deg: 60.0, size: [0.24, 0.071, 0.115]}
  - {x: -0.95, y: -0.45, yaw_deg: 0.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.0, y: 0.85, yaw_deg: 0.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.0, y: -0.85, yaw_deg: 90.0, size: [0.24, 0.071, 0.115]}
  - {x: 1.4, y: 0.0, yaw_deg: 90.0, size: [0.115, 0.071, 0.24]}
  - {x: -1.4, y: 0.0, yaw_deg: 90.0, size: [0.24, 0.115, 0.071]}
border: {shape: oval, a: 1.6, b: 1.1}
