# Trap family `collinear` (formation_control.scenario.trap_families): an obstacle centred on the formation's path.
# Robot, obstacle and goal in line: the textbook local minimum of potential fields.
name: collinear_5
description: 5 robots, 0.80 m quadrilateral, a 0.30 m disc centred on the straight path

robots:
  count: 5
  footprint: {type: rectangle, length: 0.30, width: 0.30}

formation: {type: quadrilateral, spacing: 0.80}   # 0.80 m square and its centre

leader:
  type: waypoints
  waypoints: [[0.0, 0.0], [8.0, 0.0]]
  speed: 0.12
  accel: 0.10

obstacles:
  - {type: circle, center: [4.0, 0.0], radius: 0.30}

jitter: {start_xy: 0.03, start_deg: 3.0, obstacle_xy: 0.03, obstacle_deg: 3.0}
controller: {type: default}
noise: platform
duration: 90.0
seed: 0
