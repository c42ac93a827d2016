# Trap family `gnron` (formation_control.scenario.trap_families): the goal is right next to an obstacle.
# The leader stops at (5, 0); the left front slot then lies at (5.1443, 0.25), 0.23 m from
# the disc's surface (a robot on it, facing +x, is 0.08 m from the disc: inside eq. 3's
# influence). Every slot is reachable at any heading (half-diagonal 0.212 m < 0.23 m).
name: gnron_3
description: 3 robots, triangle 0.50 m; at the goal a front slot is 0.23 m from a disc

robots:
  count: 3
  footprint: {type: rectangle, length: 0.30, width: 0.30}

formation: {type: triangle, side: 0.50}   # front pair at +-0.25 m, one robot behind

leader:
  type: waypoints
  waypoints: [[0.0, 0.0], [5.0, 0.0]]
  speed: 0.12
  accel: 0.10

obstacles:
  - {type: circle, center: [5.6743, 0.25], radius: 0.30}

jitter: {start_xy: 0.03, start_deg: 3.0, obstacle_xy: 0.03, obstacle_deg: 3.0}
controller: {type: default}
noise: platform
duration: 70.0
seed: 0
