# Issue 14: the corner course of `corner` (2 m wide corridor, 90-degree left turn, thesis 7.2.2)
# walked at 0.8 m/s, with minimum-jerk start and stop (1 s each) and a hand drawn per seed (± 20 %),
# force limit 60 N. The partner turns the corner on a 0.6 m arc, as a person does (session 10; the
# thesis' `corner` keeps the sharp polyline, whose turn steps the hand's force by about 20 N in one
# control period). Default obstacle model (`field`) and safety layer (on).
description: "The corner course at 0.8 m/s, by a leader with a minimum-jerk gait (issue 14)."
duration_s: 40.0
robot:
  start_pose: [0.0, 0.0, 0.0]
world:
  obstacles:
    - {name: back_wall, shape: wall, from_m: [-1.55, -1.05], to_m: [-1.55, 1.05]}
    - {name: inner_wall_x, shape: wall, from_m: [-1.5, 1.05], to_m: [5.05, 1.05]}
    - {name: inner_wall_y, shape: wall, from_m: [4.95, 1.0], to_m: [4.95, 9.0]}
    - {name: outer_wall_x, shape: wall, from_m: [-1.5, -1.05], to_m: [7.05, -1.05]}
    - {name: outer_wall_y, shape: wall, from_m: [7.05, -1.1], to_m: [7.05, 9.0]}
human:
  model: leader
  speed_mps: 0.8
  stiffness_npm: 150.0
  damping_nspm: 20.0
  force_limit_n: 60.0
  lag_threshold_m: 0.5
  accel_time_s: 1.0
  stop_time_s: 1.0
  stiffness_spread: 0.2
  damping_spread: 0.2
  turn_radius_m: 0.6
  waypoints_m: [[6.7, -0.6], [6.7, 4.0], [6.0, 8.0]]
success:
  region: {x_m: [5.0, 7.0], y_m: [3.0, 9.0]}
