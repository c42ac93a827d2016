# Trap family `head_on` (formation_control.scenario.trap_families): two formations swap places head-on.
# Two formations, each with its own virtual leader, drive towards each other along
# the same line and meet halfway.
name: head_on_5
description: two quadrilaterals (0.80 m) of 5 robots swap places head-on over 6 m

robots:
  count: 10
  footprint: {type: rectangle, length: 0.30, width: 0.30}

# group 0: robots 0-4, from x = 0 to x = 6 m
formation: {type: quadrilateral, spacing: 0.80}
leader: {type: waypoints, waypoints: [[0.0, 0.0], [6.0, 0.0]], speed: 0.12, accel: 0.10}

groups:   # group 1: robots 5-9, the other way
  - count: 5
    formation: {type: quadrilateral, spacing: 0.80}
    leader: {type: waypoints, waypoints: [[6.0, 0.0], [0.0, 0.0]], speed: 0.12, accel: 0.10}

jitter: {start_xy: 0.03, start_deg: 3.0, obstacle_xy: 0.03, obstacle_deg: 3.0}
controller: {type: default}
noise: platform
duration: 80.0
seed: 0
