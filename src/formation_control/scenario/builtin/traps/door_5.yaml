# Trap family `door` (formation_control.scenario.trap_families): a wall with a door wider than a robot, narrower than the formation.
# The door is 0.60 m between the walls' surfaces (a robot is 0.30 m wide, 0.42 m
# across the diagonal); the formation is 1.0 m wide slot to slot: it squeezes through
# in file and re-forms on the other side.
name: door_5
description: 5 robots, 1.0 m quadrilateral, through a 0.60 m door in a wall across the path

robots:
  count: 5
  footprint: {type: rectangle, length: 0.30, width: 0.30}

formation: {type: quadrilateral, spacing: 1.00}   # 1.0 m square and its centre

leader:
  type: waypoints
  waypoints: [[0.0, 0.0], [8.0, 0.0]]
  speed: 0.12
  accel: 0.10

obstacles:   # 0.10 m walls; their round ends at y = +-0.35 leave 0.60 m
  - {type: wall, a: [4.0, 0.35], b: [4.0, 3.0], thickness: 0.10}
  - {type: wall, a: [4.0, -0.35], b: [4.0, -3.0], thickness: 0.10}

jitter: {start_xy: 0.03, start_deg: 3.0, obstacle_xy: 0.03, obstacle_deg: 3.0}
controller: {type: default}
noise: platform
duration: 100.0
seed: 0
