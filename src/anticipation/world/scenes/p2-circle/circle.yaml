name: p2-circle
description: 'P2 Fig. 1 and §2.2: 15 red bricks in a circle of inner diameter 1.80 m (the nearest
  point of every brick is 0.90 m from the centre), every 24 deg, standing on end with a 0.115 m face
  towards the centre (P2 does not say how they stand; chosen upright so that they are seen as obstacles
  from everywhere inside). The robot''s rotation axis at the centre.'
label: center
robot: {x: 0.0, y: 0.0, heading_deg: 0.0}
bricks:
  - {x: 0.9355, y: 0.0, yaw_deg: 90.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.8546, y: 0.3805, yaw_deg: 114.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.626, y: 0.6952, yaw_deg: 138.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.2891, y: 0.8897, yaw_deg: 162.0, size: [0.115, 0.071, 0.24]}
  - {x: -0.0978, y: 0.9304, yaw_deg: 186.0, size: [0.115, 0.071, 0.24]}
  - {x: -0.4677, y: 0.8102, yaw_deg: 210.0, size: [0.115, 0.071, 0.24]}
  - {x: -0.7568, y: 0.5499, yaw_deg: 234.0, size: [0.115, 0.071, 0.24]}
  - {x: -0.9151, y: 0.1945, yaw_deg: 258.0, size: [0.115, 0.071, 0.24]}
  - {x: -0.9151, y: -0.1945, yaw_deg: 282.0, size: [0.115, 0.071, 0.24]}
  - {x: -0.7568, y: -0.5499, yaw_deg: 306.0, size: [0.115, 0.071, 0.24]}
  - {x: -0.4678, y: -0.8102, yaw_deg: 330.0, size: [0.115, 0.071, 0.24]}
  - {x: -0.0978, y: -0.9304, yaw_deg: 354.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.2891, y: -0.8897, yaw_deg: 378.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.626, y: -0.6952, yaw_deg: 402.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.8546, y: -0.3805, yaw_deg: 426.0, size: [0.115, 0.071, 0.24]}
