name: p1-train-3
description: 'P1 Fig. 3 (training environments; the robot moved only inside the oval border): twelve
  lying bricks lining the border. Reconstructed layout (the figure is not available).'
label: none
robot: {x: 0.0, y: 0.0, heading_deg: 0.0}
bricks:
  - {x: 1.472, y: 0.0, yaw_deg: 90.0, size: [0.24, 0.115, 0.071]}
  - {x: 1.2748, y: 0.506, yaw_deg: 120.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.736, y: 0.8764, yaw_deg: 150.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.0, y: 1.012, yaw_deg: 180.0, size: [0.24, 0.115, 0.071]}
  - {x: -0.736, y: 0.8764, yaw_deg: 210.0, size: [0.24, 0.115, 0.071]}
  - {x: -1.2748, y: 0.506, yaw_deg: 240.0, size: [0.24, 0.115, 0.071]}
  - {x: -1.472, y: 0.0, yaw_deg: 270.0, size: [0.24, 0.115, 0.071]}
  - {x: -1.2748, y: -0.506, yaw_deg: 300.0, size: [0.24, 0.115, 0.071]}
  - {x: -0.736, y: -0.8764, yaw_deg: 330.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.0, y: -1.012, yaw_deg: 360.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.736, y: -0.8764, yaw_deg: 390.0, size: [0.24, 0.115, 0.071]}
  - {x: 1.2748, y: -0.506, yaw_deg: 420.0, size: [0.24, 0.115, 0.071]}
border: {shape: oval, a: 1.6, b: 1.1}
