# Trap family `narrow_door` (formation_control.scenario.trap_families): a short wall with a door narrower than the formation; its ends are reachable.
# The door is 0.60 m between the walls' surfaces; each wall is 0.75 m long, so the
# wall ends (y = +-1.10) lie 0.30 m beyond the outer slots (y = +-0.80): driving round
# a wall end is possible. The formation is 1.6 m wide slot to slot.
name: narrow_door_3
description: 3 robots, abreast 1.6 m wide, through a 0.60 m door in a 2.8 m wall across the path

robots:
  count: 3
  footprint: {type: rectangle, length: 0.30, width: 0.30}

formation: {type: line, spacing: 0.80}   # abreast, 1.6 m from the left to the right slot

leader:
  type: waypoints
  waypoints: [[0.0, 0.0], [8.0, 0.0]]
  speed: 0.12
  accel: 0.10

obstacles:   # 0.10 m walls; their round ends at y = +-0.35 leave 0.60 m
  - {type: wall, a: [4.0, 0.35], b: [4.0, 1.10], thickness: 0.10}
  - {type: wall, a: [4.0, -0.35], b: [4.0, -1.10], thickness: 0.10}

jitter: {start_xy: 0.03, start_deg: 3.0, obstacle_xy: 0.03, obstacle_deg: 3.0}
controller: {type: default}
noise: platform
duration: 100.0
seed: 0
