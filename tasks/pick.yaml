# pick: a 12-DOF mobile manipulator moves a cube from a table to an [x, y, z] goal (the paper's Fig. 6).
name: pick
description: An omnidirectional base with a Panda-like arm and a two-finger gripper moves a 5 cm cube from a table to a goal in the air.
notes: >
  All 12 DOF sampled at once, the fingers as forces; no scripted phases, no attachment. The paper's C_pick with
  omega_Op 4 (paper 2), T = 10 (paper 6) and terms of ours (grasp_closure, yaw_alignment, joint_limits). The
  rollouts' model (Jacobi order, 2 substeps of 20 iterations) differs from the world's (Newton's order, 4 of 12).
  Why, with the measurements: docs/tasks.md; figures: benchmarks/RESULTS.md.
simulation:
  solver: xpbd
  dt: 0.04
  substeps: 4
  solver_options: {iterations: 12, rigid_contact_relaxation: 1.0, joint_linear_relaxation: 1.0}
  contact_ke: 5000.0
  contact_kd: 30.0
  contact_kf: 100.0
  contact_gap: 0.01
  ground_friction: 0.5
  contacts_per_world: 48       # measured at most 23.1 (mean over 128 worlds, carrying the cube) and 23 in the world
  rollout_substeps: 2          # the rollouts only: 2 substeps of 20 iterations; the world keeps 4 of 12 (docs/tasks.md)
  xpbd:
    jacobi: true               # the rollouts only: the three solves side by side (docs/performance.md)
    rollout_iterations: 20
    block_dim: 160             # CUDA threads per block of the solver's launches (docs/performance.md)
robots:
  - name: robot
    urdf: mobile_manipulator.urdf
    base: omnidirectional
    base_height: 0.155
    base_gain: 5000.0
    yaw_gain_scale: 0.05
    friction: 1.0
    collapse_fixed_joints: false
    gravity_compensation: true
    initial_joints: {panda_joint2: -0.785, panda_joint4: -2.356, panda_joint6: 1.571, panda_joint7: 0.785,
                     panda_finger_joint1: 0.038, panda_finger_joint2: 0.038}
    controls:
      - {joint: base_x, mode: velocity, lower: -0.15, upper: 0.15, noise_sigma: 0.08}
      - {joint: base_y, mode: velocity, lower: -0.15, upper: 0.15, noise_sigma: 0.08}
      - {joint: base_yaw, mode: velocity, lower: -0.5, upper: 0.5, noise_sigma: 0.2}
      - {joint: panda_joint1, mode: velocity, lower: -1.0, upper: 1.0, noise_sigma: 0.5, gain: 100.0}
      - {joint: panda_joint2, mode: velocity, lower: -1.0, upper: 1.0, noise_sigma: 0.5, gain: 100.0}
      - {joint: panda_joint3, mode: velocity, lower: -1.0, upper: 1.0, noise_sigma: 0.5, gain: 100.0}
      - {joint: panda_joint4, mode: velocity, lower: -1.0, upper: 1.0, noise_sigma: 0.5, gain: 100.0}
      - {joint: panda_joint5, mode: velocity, lower: -1.0, upper: 1.0, noise_sigma: 0.5, gain: 100.0}
      - {joint: panda_joint6, mode: velocity, lower: -1.0, upper: 1.0, noise_sigma: 0.5, gain: 100.0}
      - {joint: panda_joint7, mode: velocity, lower: -1.0, upper: 1.0, noise_sigma: 0.5, gain: 100.0}
      - {joint: panda_finger_joint1, mode: effort, lower: -10.0, upper: 10.0, noise_sigma: 5.0}
      - {joint: panda_finger_joint2, mode: effort, lower: -10.0, upper: 10.0, noise_sigma: 5.0}
objects:
  - name: cube
    shape: box
    size: [0.05, 0.05, 0.05]
    mass: 0.1
    friction: 1.0
    color: [0.9, 0.2, 0.2]
    randomize: {mass: 0.3, friction: 0.3, size_sigma: 0.001}
  - {name: table, shape: box, size: [0.6, 0.8, 0.4], fixed: true, friction: 0.5, color: [0.6, 0.45, 0.3]}
  - {name: goal, shape: sphere, size: [0.02], goal_marker: true, color: [0.2, 0.8, 0.2]}
poses:
  "1":
    actors:
      robot: [0.0, 0.0, 0.0]
      table: [1.0, 0.0, 0.0]
      cube: [0.8, 0.0, 0.0]
    heights: {cube: 0.4}
    goal: [0.6, 0.3, 0.0]
    goal_height: 0.7
default_pose: "1"
objective:
  - {type: body_distance, actor: robot/panda_grasp, target: cube, weight: 8.0}       # omega_t
  - {type: goal_distance, actor: cube, weight: 4.0}                                  # omega_Op (paper 2)
  - {type: roll_pitch, actor: robot/panda_grasp, reference_rpy: [3.14159265, 0.0, 0.0], weight: 1.0}  # omega_ee
  - {type: yaw_alignment, actor: robot/panda_grasp, target: cube, yaw_symmetry: 4, weight: 1.0}  # our addition
  - {type: contact, actors: [table], weight: 0.1}                                    # omega_c
  - {type: joint_limits, margin: 0.1, weight: 10.0}
  - {type: grasp_closure, actor: robot/panda_grasp, target: cube, joints: [panda_finger_joint1, panda_finger_joint2], radius: 0.03, weight: 6.0}
discount: 1.0
refine:           # off (steps 0); what gradient refinement uses when it is turned on (Planner(refine={"steps": 2}))
  steps: 0
  # Featherstone integrates the drives' damping explicitly: kd 100 on panda_joint7 (joint-space inertia about
  # 0.1 kg m^2) at 10 ms substeps grows every substep (|1 - kd dt / I| > 1), and the refinement rollout was NaN by
  # its second control step, so no step was ever accepted. 0.5 kg m^2 of armature keeps kd dt / I < 2.
  armature: 0.5
mppi:
  samples: 500
  horizon: 10        # the paper has 6; 10 (0.4 s) lets the rollouts see a lift pay (RESULTS: 5/6 against 2/6 on the CPU)
  n_knots: 3
  spline_degree: 2
  eta_lower: 5.0
  eta_upper: 10.0
  beta: 0.1
  beta_min: 1.0e-5
  beta_max: 1.0e4
success:           # the cube's centre within 5 cm of the goal for 0.2 s: a cube thrown through the goal fails
  actor: cube
  position_tolerance: 0.05
  hold_time: 0.2
  max_time: 30.0
