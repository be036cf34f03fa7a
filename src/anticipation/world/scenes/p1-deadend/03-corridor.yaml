name: p1-deadend-03-corridor
description: 'P1 Fig. 11, setup 3 (passage): the pocket without its end wall: a corridor; the robot
  at the entrance, heading 0 deg. Bricks are listed in order along the walls, so consecutive bricks
  bound the gaps. Reconstructed layout (the figure is not available).'
label: passage
robot: {x: 0.0, y: 0.0, heading_deg: 0.0}
bricks:
  - {x: 0.47, y: 0.4855, yaw_deg: 0.0, size: [0.24, 0.071, 0.115]}
  - {x: 0.725, y: 0.4855, yaw_deg: 0.0, size: [0.24, 0.071, 0.115]}
  - {x: 0.98, y: 0.4855, yaw_deg: 0.0, size: [0.24, 0.071, 0.115]}
  - {x: 0.98, y: -0.4855, yaw_deg: 0.0, size: [0.24, 0.071, 0.115]}
  - {x: 0.725, y: -0.4855, yaw_deg: 0.0, size: [0.24, 0.071, 0.115]}
  - {x: 0.47, y: -0.4855, yaw_deg: 0.0, size: [0.24, 0.071, 0.115]}
