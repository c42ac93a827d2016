# Trap family `u_trap` (formation_control.scenario.trap_families): a U-shaped obstacle opening towards the formation.
# The path leads into the U (inside 1.9 m wide, 1.45 m deep) and on to a goal 4 m
# past its closed end: the formation has to back out and go round.
name: u_trap_3
description: 3 robots, triangle 0.50 m, into a U of walls open towards them; goal 4 m past it

robots:
  count: 3
  footprint: {type: rectangle, length: 0.30, width: 0.30}

formation: {type: triangle, side: 0.50}   # front pair at +-0.25 m, one robot behind

leader:
  type: waypoints
  waypoints: [[0.0, 0.0], [9.0, 0.0]]
  speed: 0.12
  accel: 0.10

obstacles:   # three 0.10 m walls meeting at the U's corners
  - {type: wall, a: [5.0, -1.0], b: [5.0, 1.0], thickness: 0.10}    # closed end
  - {type: wall, a: [3.5, 1.0], b: [5.0, 1.0], thickness: 0.10}     # left side
  - {type: wall, a: [3.5, -1.0], b: [5.0, -1.0], thickness: 0.10}   # right side

jitter: {start_xy: 0.03, start_deg: 3.0, obstacle_xy: 0.03, obstacle_deg: 3.0}
controller: {type: default}
noise: platform
duration: 110.0
seed: 0
