# Trap family `gnron` (formation_control.scenario.trap_families): the goal is right next to an obstacle.
# The leader stops at (5, 0); both front slots then lie at x = 5.40 m, 0.23 m from the
# wall's surface at x = 5.63 m (robots on them, facing +x, are 0.08 m from it: inside
# eq. 3's influence). Every slot is reachable at any heading (half-diagonal 0.212 m).
name: gnron_5
description: 5 robots, 0.80 m quadrilateral; at the goal two slots are 0.23 m from a wall

robots:
  count: 5
  footprint: {type: rectangle, length: 0.30, width: 0.30}

formation: {type: quadrilateral, spacing: 0.80}   # 0.80 m square and its centre

leader:
  type: waypoints
  waypoints: [[0.0, 0.0], [5.0, 0.0]]
  speed: 0.12
  accel: 0.10

obstacles:
  - {type: wall, a: [5.68, -1.2], b: [5.68, 1.2], thickness: 0.10}

jitter: {start_xy: 0.03, start_deg: 3.0, obstacle_xy: 0.03, obstacle_deg: 3.0}
controller: {type: default}
noise: platform
duration: 70.0
seed: 0
