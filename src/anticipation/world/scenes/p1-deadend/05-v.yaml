name: p1-deadend-05-v
description: 'P1 Fig. 11, setup 5 (dead end): a V of bricks on edge closing to a slot; the robot at
  the entrance, heading 0 deg. Bricks are listed in order along the walls, so consecutive bricks bound
  the gaps. Reconstructed layout (the figure is not available).'
label: dead_end
robot: {x: 0.0, y: 0.0, heading_deg: 0.0}
bricks:
  - {x: 0.4462, y: 0.6282, yaw_deg: -36.74747095286391, size: [0.24, 0.071, 0.115]}
  - {x: 0.725, y: 0.42, yaw_deg: -36.74747095286391, size: [0.24, 0.071, 0.115]}
  - {x: 1.0038, y: 0.2118, yaw_deg: -36.74747095286391, size: [0.24, 0.071, 0.115]}
  - {x: 1.0038, y: -0.2118, yaw_deg: 36.74747095286391, size: [0.24, 0.071, 0.115]}
  - {x: 0.725, y: -0.42, yaw_deg: 36.74747095286391, size: [0.24, 0.071, 0.115]}
  - {x: 0.4462, y: -0.6282, yaw_deg: 36.74747095286391, size: [0.24, 0.071, 0.115]}
