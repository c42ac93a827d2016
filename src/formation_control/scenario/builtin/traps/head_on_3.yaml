# Trap family `head_on` (formation_control.scenario.trap_families): two formations swap places head-on.
# Two formations, each with its own virtual leader, drive towards each other along
# the same line and meet halfway.
name: head_on_3
description: two triangles (side 0.50 m) of 3 robots swap places head-on over 6 m

robots:
  count: 6
  footprint: {type: rectangle, length: 0.30, width: 0.30}

# group 0: robots 0-2, from x = 0 to x = 6 m
formation: {type: triangle, side: 0.50}
leader: {type: waypoints, waypoints: [[0.0, 0.0], [6.0, 0.0]], speed: 0.12, accel: 0.10}

groups:   # group 1: robots 3-5, the other way
  - count: 3
    formation: {type: triangle, side: 0.50}
    leader: {type: waypoints, waypoints: [[6.0, 0.0], [0.0, 0.0]], speed: 0.12, accel: 0.10}

jitter: {start_xy: 0.03, start_deg: 3.0, obstacle_xy: 0.03, obstacle_deg: 3.0}
controller: {type: default}
noise: platform
duration: 80.0
seed: 0
