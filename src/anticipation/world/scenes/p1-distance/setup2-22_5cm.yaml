name: p1-distance-setup2-22.5cm
description: 'P1 Fig. 8, setup 2: a lying brick straight ahead, 22.5 cm from the robot''s front bumper
  to its near face; two standing bricks at (0.70, +-0.50) m only distract (P1 §4.1).'
label: none
distance_m: 0.225
robot: {x: 0.0, y: 0.0, heading_deg: 0.0}
bricks:
  - {x: 0.5955, y: 0.0, yaw_deg: 90.0, size: [0.24, 0.115, 0.071]}
  - {x: 0.7, y: 0.5, yaw_deg: 90.0, size: [0.115, 0.071, 0.24]}
  - {x: 0.7, y: -0.5, yaw_deg: 90.0, size: [0.115, 0.071, 0.24]}
