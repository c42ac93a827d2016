# Trap family `narrow_door` (formation_control.scenario.trap_families): a short wall with a door narrower than the formation; its ends are reachable.
# The door is 0.60 m between the walls' surfaces; each wall is 0.90 m long, so the
# wall ends (y = +-1.25) lie 0.35 m beyond the outer slots (y = +-0.90): driving round
# a wall end is possible. The formation is 1.8 m wide slot to slot.
name: narrow_door_5
description: 5 robots, abreast 1.8 m wide, through a 0.60 m door in a 3.1 m wall across the path

robots:
  count: 5
  footprint: {type: rectangle, length: 0.30, width: 0.30}

formation: {type: line, spacing: 0.45}   # abreast, 1.8 m from the left to the right slot

leader:
  type: waypoints
  waypoints: [[0.0, 0.0], [8.0, 0.0]]
  speed: 0.12
  accel: 0.10

obstacles:   # 0.10 m walls; their round ends at y = +-0.35 leave 0.60 m
  - {type: wall, a: [4.0, 0.35], b: [4.0, 1.25], thickness: 0.10}
  - {type: wall, a: [4.0, -0.35], b: [4.0, -1.25], thickness: 0.10}

jitter: {start_xy: 0.03, start_deg: 3.0, obstacle_xy: 0.03, obstacle_deg: 3.0}
controller: {type: default}
noise: platform
duration: 100.0
seed: 0
