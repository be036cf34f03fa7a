name: p1-train-1
description: 'P1 Fig. 3 (training environments; the robot moved only inside the oval border): scattered
  single bricks (on end, lying, on edge) on a ring. Reconstructed layout (the figure is not available).'
label: none
robot: {x: 0.0, y: -0.45, heading_deg: 0.0}
bricks:
  - {x: 1.2174, y: 0.2719, yaw_deg: 108.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.7524, y: 0.7119, yaw_deg: 144.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.0, y: 0.88, yaw_deg: 180.0, size: [0.24, 0.071, 0.115]}
  - {x: -0.7524, y: 0.7119, yaw_deg: 216.0, size: [0.115, 0.071, 0.24]}
  - {x: -1.2174, y: 0.2719, yaw_deg: 252.0, size: [0.24, 0.115, 0.071]}
  - {x: -1.2174, y: -0.2719, yaw_deg: 288.0, size: [0.24, 0.071, 0.115]}
  - {x: -0.7524, y: -0.7119, yaw_deg: 324.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.0, y: -0.88, yaw_deg: 360.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.7524, y: -0.7119, yaw_deg: 396.0, size: [0.24, 0.071, 0.115]}
  - {x: 1.2174, y: -0.2719, yaw_deg: 432.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.0, y: 0.0, yaw_deg: 90.0, size: [0.115, 0.071, 0.24]}
border: {shape: oval, a: 1.6, b: 1.1}
