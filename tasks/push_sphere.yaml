# push_sphere: the omnidirectional base rolls a ball to a goal between two walls (the paper's Fig. 4).
name: push_sphere
description: An omnidirectional base rolls a 0.3 m ball to a goal between two walls.
notes: >
  Same base, solver and contact settings as push_box. The ball's rolling friction is 0.02 m (Newton's default lets
  a pushed ball roll on for metres); the alignment term fades out within 6 cm of the goal and the robot term
  measures from the base's front face, which ended the stalls just short of the goal. Why, with the
  measurements: docs/tasks.md; figures: benchmarks/RESULTS.md.
simulation:
  solver: xpbd
  dt: 0.04
  substeps: 4
  solver_options: {iterations: 2}
  collide: step               # contacts found once per control period, reused by its 4 substeps
  contacts_per_world: 16       # measured at most 1.8 (mean over 64 worlds) and 2 in the world
  contact_ke: 5000.0
  contact_kd: 30.0
  contact_kf: 100.0
  contact_gap: 0.02
  ground_friction: 0.5
robots:
  - name: robot
    urdf: omni_base.urdf
    base: omnidirectional
    base_height: 0.105
    base_gain: 3000.0
    yaw_gain_scale: 0.02
    friction: 0.5
    controls:
      - {joint: base_x, mode: velocity, lower: -0.5, upper: 0.5, noise_sigma: 0.4}
      - {joint: base_y, mode: velocity, lower: -0.5, upper: 0.5, noise_sigma: 0.4}
      - {joint: base_yaw, mode: velocity, lower: -1.0, upper: 1.0, noise_sigma: 0.6}
    randomize: {mass: 0.0, friction: 0.3}
objects:
  - name: ball
    shape: sphere
    size: [0.15]
    mass: 1.0
    friction: 0.5
    rolling_friction: 0.02       # [m]; XPBD averages it with the ground's 1e-4: 0.01 m, c_rr 0.067 at r 0.15 m
    color: [0.9, 0.2, 0.2]
    randomize: {mass: 0.3, friction: 0.3, size_sigma: 0.005}
  - {name: wall_1, shape: box, size: [2.0, 0.1, 0.4], fixed: true, color: [0.5, 0.5, 0.5]}
  - {name: wall_2, shape: box, size: [2.0, 0.1, 0.4], fixed: true, color: [0.5, 0.5, 0.5]}
  - {name: goal, shape: sphere, size: [0.05], goal_marker: true, color: [0.2, 0.8, 0.2]}
poses:
  "1":   # straight down the corridor
    actors:
      robot: [0.0, 0.0, 0.0]
      ball: [0.6, 0.0, 0.0]
      wall_1: [2.0, 0.7, 0.0]
      wall_2: [2.0, -0.7, 0.0]
    goal: [2.5, 0.0, 0.0]
  "2":   # into the corridor from the side
    actors:
      robot: [0.0, 0.0, 0.0]
      ball: [0.6, -0.3, 0.0]
      wall_1: [2.2, 0.5, 0.0]
      wall_2: [2.2, -0.9, 0.0]
    goal: [2.4, -0.2, 0.0]
default_pose: "1"
objective:
  - {type: body_distance, actor: robot, target: ball, planar: true, weight: 0.2,
     offset: [0.25, 0.0, 0.0]}                                                        # omega_t, from the front face
  - {type: goal_distance, actor: ball, planar: true, weight: 0.1}                   # omega_Op
  - {type: push_alignment, actor: ball, target: robot, weight: 0.1, radius: 0.06}   # omega_a (omega_Or = 0), faded
  - {type: contact, actors: [wall_1, wall_2], weight: 0.001}                        # omega_c
discount: 1.0
mppi:
  samples: 300
  horizon: 8
  n_knots: 4
  spline_degree: 2
  eta_lower: 5.0
  eta_upper: 10.0
  beta: 0.1
  beta_min: 1.0e-5
  beta_max: 1.0e4
success:
  actor: ball
  position_tolerance: 0.05
  max_time: 30.0
