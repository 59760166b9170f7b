# push_box: an omnidirectional base pushes a box to a goal pose (the paper's Fig. 3).
name: push_box
description: An omnidirectional base pushes a 0.3 m box to a goal pose without touching two obstacles.
notes: >
  The paper's C_push with omega_Op 4 and omega_a 3 (paper 2 and 0.6), the alignment term faded out and the yaw
  term faded in near the goal, and two clearance terms of ours that keep the box off obstacle_1's corner; XPBD
  with 3 iterations, the fewest that keeps pose 2. Why, with the measurements: docs/tasks.md; figures:
  benchmarks/RESULTS.md.
simulation:
  solver: xpbd
  dt: 0.04
  substeps: 4
  solver_options: {iterations: 3}
  collide: step               # contacts found once per control period, reused by its 4 substeps
  contacts_per_world: 16       # measured at most 7.75 (mean over 64 worlds) and 9 in the world
  contact_ke: 5000.0
  contact_kd: 30.0
  contact_kf: 100.0
  contact_gap: 0.02
  ground_friction: 0.5
robots:
  - name: robot
    urdf: omni_base.urdf
    base: omnidirectional
    base_height: 0.105          # 5 mm above the ground; the planar joint holds it
    base_gain: 3000.0           # [N s/m]; yaw 60 N m s/rad
    yaw_gain_scale: 0.02
    friction: 0.5
    controls:
      - {joint: base_x, mode: velocity, lower: -0.5, upper: 0.5, noise_sigma: 0.4}
      - {joint: base_y, mode: velocity, lower: -0.5, upper: 0.5, noise_sigma: 0.4}
      - {joint: base_yaw, mode: velocity, lower: -1.0, upper: 1.0, noise_sigma: 0.6}
    randomize: {mass: 0.0, friction: 0.3}
objects:
  - name: box
    shape: box
    size: [0.3, 0.3, 0.3]
    mass: 5.0
    friction: 0.5
    color: [0.8, 0.5, 0.2]
    randomize: {mass: 0.3, friction: 0.3, size_sigma: 0.005}
  - {name: obstacle_1, shape: box, size: [0.3, 0.3, 0.5], fixed: true, color: [0.5, 0.5, 0.5]}
  - {name: obstacle_2, shape: box, size: [0.3, 0.3, 0.5], fixed: true, color: [0.5, 0.5, 0.5]}
  - {name: goal, shape: box, size: [0.3, 0.3, 0.01], goal_marker: true, color: [0.2, 0.8, 0.2]}
poses:
  "1":   # push straight ahead and to the side, past two obstacles
    actors:
      robot: [0.0, 0.0, 0.0]
      box: [0.6, 0.0, 0.0]
      obstacle_1: [1.4, 0.8, 0.0]
      obstacle_2: [1.4, -0.8, 0.0]
    goal: [2.0, 0.3, 0.0]
  "2":   # turn the box on the way
    actors:
      robot: [0.0, 0.0, 0.0]
      box: [0.6, 0.0, 0.0]
      obstacle_1: [1.2, 0.9, 0.0]
      obstacle_2: [2.0, -0.9, 0.0]
    goal: [1.8, 0.4, 0.5]
default_pose: "1"
# C_push = C_dist + C_align + C_coll (paper eq. 1 and Fig. 3; two weights, two fades and the clearance differ: docs/tasks.md)
objective:
  - {type: body_distance, actor: robot, target: box, planar: true, weight: 0.2}     # omega_t
  - {type: goal_distance, actor: box, planar: true, weight: 4.0}                    # omega_Op (paper 2; docs/tasks.md)
  - {type: goal_yaw, actor: box, yaw_symmetry: 4, weight: 3.0, radius: 0.3}         # omega_Or, faded in
  - {type: push_alignment, actor: box, target: robot, weight: 3.0, radius: 0.2}     # omega_a (paper 0.6), faded
  - {type: contact, actors: [obstacle_1, obstacle_2], weight: 10.0}                 # omega_c
  - {type: clearance, actor: box, target: obstacle_1, planar: true, radius: 0.55, weight: 5.0}   # ours (docs/tasks.md)
  - {type: clearance, actor: box, target: obstacle_2, planar: true, radius: 0.55, weight: 5.0}
discount: 1.0
mppi:
  samples: 300
  horizon: 8
  n_knots: 4
  spline_degree: 2
  eta_lower: 5.0
  eta_upper: 10.0
  beta: 0.1
  beta_min: 1.0e-4
  beta_max: 1.0e4
success:
  actor: box
  position_tolerance: 0.05
  yaw_tolerance: 0.17
  yaw_symmetry: 4
  forbidden_contacts: [obstacle_1, obstacle_2]
  max_time: 30.0
# Random layouts (wmppi eval --pose random:N, wmppi tune --poses random:N): the box ahead of the robot, an
# obstacle above and one below the way, the goal beyond them; centres at least 0.45 m apart (two 0.3 m boxes
# touch corner to corner at 0.42 m).
layouts:
  base_pose: "1"
  clearance: 0.45
  actors:
    box: {x: [0.5, 0.7], y: [-0.2, 0.2], yaw: [-0.4, 0.4]}
    obstacle_1: {x: [1.1, 1.6], y: [0.7, 1.0]}
    obstacle_2: {x: [1.3, 2.1], y: [-1.0, -0.7]}
  goal: {x: [1.7, 2.1], y: [-0.4, 0.5], yaw: [-0.8, 0.8]}
