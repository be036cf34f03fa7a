name: p1-train-2
description: 'P1 Fig. 3 (training environments; the robot moved only inside the oval border): short
  walls of two or three bricks and two single bricks. Reconstructed layout (the figure is not available).'
label: none
robot: {x: 0.0, y: 0.0, heading_deg: 0.0}
bricks:
  - {x: 0.55, y: -0.33, yaw_deg: 90.0, size: [0.24, 0.071, 0.115]}
  - {x: 0.55, y: 0.03, yaw_deg: 90.0, size: [0.24, 0.071, 0.115]}
  - {x: -0.55, y: 0.33, yaw_deg: -90.0, size: [0.24, 0.071, 0.115]}
  - {x: -0.55, y: -0.03, yaw_deg: -90.0, size: [0.24, 0.071, 0.115]}
  - {x: -0.28, y: 0.85, yaw_deg: 0.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.0, y: 0.85, yaw_deg: 0.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.28, y: 0.85, yaw_deg: 0.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.28, y: -0.85, yaw_deg: 180.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.0, y: -0.85, yaw_deg: 180.0, size: [0.24, 0.115, 0.071]}
  - {x: -0.28, y: -0.85, yaw_deg: 180.0, size: [0.24, 0.115, 0.071]}
  - {x: 1.25, y: 0.35, yaw_deg: 60.0, size: [0.115, 0.071, 0.24]}
  - {x: -1.25, y: -0.35, yaw_deg: 60.0, size: [0.115, 0.071, 0.24]}
border: {shape: oval, a: 1.6, b: 1.1}
