name: p1-train-3
description: 'P1 Fig. 3 (training environments; the robot moved only inside the oval border): bricks
  lining the border and a pair in the middle. Reconstructed layout (the figure is not available).'
label: none
robot: {x: 0.0, y: 0.0, heading_deg: 0.0}
bricks:
  - {x: 1.44, y: 0.0, yaw_deg: 90.0, size: [0.24, 0.115, 0.071]}
  - {x: 1.2471, y: 0.495, yaw_deg: 120.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.72, y: 0.8574, yaw_deg: 150.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.0, y: 0.99, yaw_deg: 180.0, size: [0.24, 0.115, 0.071]}
  - {x: -0.72, y: 0.8574, yaw_deg: 210.0, size: [0.24, 0.115, 0.071]}
  - {x: -1.2471, y: 0.495, yaw_deg: 240.0, size: [0.24, 0.115, 0.071]}
  - {x: -1.44, y: 0.0, yaw_deg: 270.0, size: [0.24, 0.115, 0.071]}
  - {x: -1.2471, y: -0.495, yaw_deg: 300.0, size: [0.24, 0.115, 0.071]}
  - {x: -0.72, y: -0.8574, yaw_deg: 330.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.0, y: -0.99, yaw_deg: 360.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.72, y: -0.8574, yaw_deg: 390.0, size: [0.24, 0.115, 0.071]}
  - {x: 1.2471, y: -0.495, yaw_deg: 420.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.0, y: 0.32, yaw_deg: 0.0, size: [0.24, 0.071, 0.115]}
  - {x: 0.0, y: -0.32, yaw_deg: 0.0, size: [0.24, 0.071, 0.115]}
border: {shape: oval, a: 1.6, b: 1.1}
