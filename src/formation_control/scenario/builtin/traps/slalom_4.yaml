# Trap family `slalom` (formation_control.scenario.trap_families): a trail round four posts, a U-turn at each.
# The leader weaves up and down 1.8 m legs 1.2 m apart; each U-turn is a half circle of
# radius 0.6 m round a post of radius 0.2 m at its centre (0.25 m of clearance from a
# robot on the path); the trail (2.4 m long) spans two U-turns at a time and its rear
# robots end in the last one. A trail follows the path the leader drove; the slots of a
# column rigid in the leader's frame would swing 1.2 m outside the path in each U-turn.
name: slalom_4
description: 4 robots in a trail 0.6 m apart, round four posts with a U-turn at each

robots:
  count: 4
  footprint: {type: rectangle, length: 0.30, width: 0.30}

formation: {type: trail, spacing: 0.60}   # robot k at k * 0.6 m back along the path

leader:
  type: waypoints
  waypoints: [[0.0, 0.0], [0.0, 1.8], [1.2, 1.8], [1.2, 0.0], [2.4, 0.0], [2.4, 1.8],
              [3.6, 1.8], [3.6, 0.0], [4.8, 0.0], [4.8, 1.8]]
  speed: 0.12
  accel: 0.10
  turn_radius: 0.60

obstacles:   # one post at the centre of each U-turn
  - {type: circle, center: [0.6, 1.2], radius: 0.20}
  - {type: circle, center: [1.8, 0.6], radius: 0.20}
  - {type: circle, center: [3.0, 1.2], radius: 0.20}
  - {type: circle, center: [4.2, 0.6], radius: 0.20}

jitter: {start_xy: 0.03, start_deg: 3.0, obstacle_xy: 0.03, obstacle_deg: 3.0}
controller: {type: default}
noise: platform
duration: 110.0
seed: 0
