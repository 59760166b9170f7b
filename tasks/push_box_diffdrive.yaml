# push_box_diffdrive: a differential-drive base pushes the box (the paper's Fig. 5).
name: push_box_diffdrive
description: A differential-drive base (Boxer-like) pushes a 0.3 m box to a goal pose without touching two obstacles.
notes: >
  The box, obstacles, poses, solver and contact settings of push_box; the robot is commanded by (v, omega), turned
  into wheel speeds from wheel radius and track. T = 12, K = 400 and omega_t, omega_Op, omega_c are the paper's;
  omega_Or is 2.5 (paper 3) and omega_a 3 (paper 0.6), without which the robot parks beside obstacle_2; the
  contact term has a 1 cm margin. Why, and the wheel model: docs/tasks.md; figures: benchmarks/RESULTS.md.
simulation:
  solver: xpbd
  dt: 0.04
  substeps: 4
  solver_options: {iterations: 2}
  collide: step               # as push_box: contacts once per control period
  contacts_per_world: 32       # measured at most 19.7 (mean over 64 worlds) and 20 in the world
  contact_ke: 5000.0
  contact_kd: 30.0
  contact_kf: 100.0
  contact_gap: 0.02
  ground_friction: 0.8
robots:
  - name: robot
    urdf: diffdrive_base.urdf
    base: differential
    base_height: 0.14
    friction: 0.8
    link_friction: {front_caster: 0.0, rear_caster: 0.0}
    collapse_fixed_joints: false
    controls:
      - {joint: v, mode: velocity, lower: -0.5, upper: 0.5, noise_sigma: 0.4}
      - {joint: omega, mode: velocity, lower: -1.5, upper: 1.5, noise_sigma: 1.0}
    differential: {left_wheel: left_wheel_joint, right_wheel: right_wheel_joint, wheel_radius: 0.08, track: 0.5,
                   gain: 20.0, casters: [front_caster, rear_caster]}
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
      box: [0.8, 0.0, 0.0]
      obstacle_1: [1.4, 0.8, 0.0]
      obstacle_2: [1.4, -0.8, 0.0]
    goal: [2.0, 0.3, 0.0]
  "2":   # turn the box on the way
    actors:
      robot: [0.0, 0.0, 0.0]
      box: [0.8, 0.0, 0.0]
      obstacle_1: [1.2, 0.9, 0.0]
      obstacle_2: [2.0, -0.9, 0.0]
    goal: [1.8, 0.4, 0.5]
default_pose: "1"
objective:
  - {type: body_distance, actor: robot, target: box, planar: true, weight: 0.1}     # omega_t
  - {type: goal_distance, actor: box, planar: true, weight: 2.0}                    # omega_Op
  - {type: goal_yaw, actor: box, yaw_symmetry: 4, weight: 2.5}                      # omega_Or (paper 3, docs/tasks.md)
  - {type: push_alignment, actor: box, target: robot, weight: 3.0}                  # omega_a (paper 0.6, docs/tasks.md)
  - {type: contact, actors: [obstacle_1, obstacle_2], margin: 0.01, weight: 100.0} # omega_c
discount: 1.0
mppi:
  samples: 400
  horizon: 12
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
  max_time: 40.0
