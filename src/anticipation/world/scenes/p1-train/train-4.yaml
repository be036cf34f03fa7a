name: p1-train-4
description: 'P1 Fig. 3 (training environments; the robot moved only inside the oval border): two
  L-shaped corners and four single bricks. Reconstructed layout (the figure is not available).'
label: none
robot: {x: 0.0, y: 0.0, heading_deg: 0.0}
bricks:
  - {x: 0.85, y: 0.45, yaw_deg: 0.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.6725, y: 0.5675, yaw_deg: 90.0, size: [0.24, 0.115, 0.071]}
  - {x: -0.85, y: -0.45, yaw_deg: 0.0, size: [0.24, 0.115, 0.071]}
  - {x: -0.6725, y: -0.5675, yaw_deg: 90.0, size: [0.24, 0.115, 0.071]}
  - {x: -0.8, y: 0.55, yaw_deg: 30.0, size: [0.24, 0.071, 0.115]}
  - {x: 0.8, y: -0.55, yaw_deg: 30.0, size: [0.24, 0.071, 0.115]}
  - {x: 1.35, y: 0.0, yaw_deg: 90.0, size: [0.24, 0.115, 0.071]}
  - {x: -1.35, y: 0.0, yaw_deg: 90.0, size: [0.24, 0.115, 0.071]}
border: {shape: oval, a: 1.6, b: 1.1}
