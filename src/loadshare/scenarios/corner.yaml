# Thesis 7.2.2: a 2 m wide corridor with a 90 degree left turn, the human leading. Corridor centre line
# y = 0 up to the corner at x = 6, then x = 6 going up; walls 0.1 m thick and 1.2 m tall. The human
# walks wide through the turn along the outer wall, as a person carrying a long object does: the
# robot trails about 2.3 m behind their hand and cuts the corner like a trailer, and the thesis'
# obstacle force only knows the inscribed circle of the footprint, not its corners (docs/spec.md §8).
description: "Carried through a 2 m wide corridor with a 90-degree left turn by a walking leader (thesis 7.2.2)."
duration_s: 55.0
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
  speed_mps: 0.3
  stiffness_npm: 60.0
  damping_nspm: 10.0
  force_limit_n: 10.0
  lag_threshold_m: 0.3
  waypoints_m: [[6.7, -0.6], [6.7, 4.0], [6.0, 8.0]]
success:
  region: {x_m: [5.0, 7.0], y_m: [3.0, 9.0]}
# The hard safety layer is off here: this scenario reproduces the thesis' controller (or compares the
# obstacle models themselves), which had none. A copy without this line runs it with the layer on.
# A thesis experiment: the thesis' obstacle model (the default is `field`); `loadshare compare`
# replaces it with each compared model.
controller:
  obstacle: {model: thesis}
  safety: {enabled: false}
  # issue 14: the thesis' constant gains, also when `loadshare compare` swaps the model
  admittance: {variable: {enabled: false}}
