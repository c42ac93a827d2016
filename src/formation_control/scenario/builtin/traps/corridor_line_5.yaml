# Trap family `corridor` (formation_control.scenario.trap_families): a corridor narrower than the formation, entered through a wall across the path.
# The corridor is 1.20 m between its walls' surfaces and 6 m long; walls across the
# path flank its mouth, so the outer robots cannot drive round: the formation files
# into the corridor, runs along its walls and re-forms 2.5 m past its end.
name: corridor_line_5
description: 5 robots abreast, a 1.6 m line through a 1.2 m wide, 6 m long corridor behind a wall across the path

robots:
  count: 5
  footprint: {type: rectangle, length: 0.30, width: 0.30}

formation: {type: line, spacing: 0.40}       # 1.6 m abreast, slot to slot

leader:
  type: waypoints
  waypoints: [[0.0, 0.0], [11.0, 0.0]]
  speed: 0.12
  accel: 0.10

obstacles:   # 0.10 m walls: the corridor's sides at y = +-0.65 (surfaces +-0.60), x 2.5-8.5
  - {type: wall, a: [2.5, 0.65], b: [8.5, 0.65], thickness: 0.10}
  - {type: wall, a: [2.5, -0.65], b: [8.5, -0.65], thickness: 0.10}
  - {type: wall, a: [2.5, 0.65], b: [2.5, 3.0], thickness: 0.10}
  - {type: wall, a: [2.5, -0.65], b: [2.5, -3.0], thickness: 0.10}

jitter: {start_xy: 0.03, start_deg: 3.0, obstacle_xy: 0.03, obstacle_deg: 3.0}
controller: {type: default}
noise: platform
duration: 120.0
seed: 0
