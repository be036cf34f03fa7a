name: p1-deadend-06-v
description: 'P1 Fig. 11, setup 6 (dead end): a V of bricks on edge closing to a slot; the robot at
  the entrance, heading 20 deg. Bricks are listed in order along the walls, so consecutive bricks
  bound the gaps. Reconstructed layout (the figure is not available).'
label: dead_end
robot: {x: 0.0, y: 0.0, heading_deg: 20.0}
bricks:
  - {x: 0.4544, y: 0.7408, yaw_deg: -29.538782259558097, size: [0.24, 0.071, 0.115]}
  - {x: 0.7848, y: 0.5536, yaw_deg: -29.538782259558097, size: [0.24, 0.071, 0.115]}
  - {x: 1.1152, y: 0.3664, yaw_deg: -29.538782259558097, size: [0.24, 0.071, 0.115]}
  - {x: 1.4456, y: 0.1792, yaw_deg: -29.538782259558097, size: [0.24, 0.071, 0.115]}
  - {x: 1.4456, y: -0.1792, yaw_deg: 29.538782259558097, size: [0.24, 0.071, 0.115]}
  - {x: 1.1152, y: -0.3664, yaw_deg: 29.538782259558097, size: [0.24, 0.071, 0.115]}
  - {x: 0.7848, y: -0.5536, yaw_deg: 29.538782259558097, size: [0.24, 0.071, 0.115]}
  - {x: 0.4544, y: -0.7408, yaw_deg: 29.538782259558097, size: [0.24, 0.071, 0.115]}
