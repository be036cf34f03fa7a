name: p1-train-2
description: 'P1 Fig. 3 (training environments; the robot moved only inside the oval border): four
  short walls of two bricks each. Reconstructed layout (the figure is not available).'
label: none
robot: {x: 0.0, y: 0.0, heading_deg: 0.0}
bricks:
  - {x: 0.75, y: -0.13, yaw_deg: 90.0, size: [0.24, 0.071, 0.115]}
  - {x: 0.75, y: 0.13, yaw_deg: 90.0, size: [0.24, 0.071, 0.115]}
  - {x: -0.75, y: 0.13, yaw_deg: -90.0, size: [0.24, 0.071, 0.115]}
  - {x: -0.75, y: -0.13, yaw_deg: -90.0, size: [0.24, 0.071, 0.115]}
  - {x: -0.18, y: 0.9, yaw_deg: 0.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.18, y: 0.9, yaw_deg: 0.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.18, y: -0.9, yaw_deg: 180.0, size: [0.24, 0.115, 0.071]}
  - {x: -0.18, y: -0.9, yaw_deg: 180.0, size: [0.24, 0.115, 0.071]}
border: {shape: oval, a: 1.6, b: 1.1}
