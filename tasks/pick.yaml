# pick: a 12-DOF mobile manipulator moves a cube from a table to an [x, y, z] goal (the seed paper's Fig. 6).
name: pick
description: An omnidirectional base with a Panda-like arm and a two-finger gripper moves a 5 cm cube from a table to a goal in the air.
notes: >
  All 12 DOF are sampled at once: base x, y, yaw and the 7 arm joints as velocity commands, the two fingers as
  forces [N]. There are no scripted approach or grasp phases and no attachment: the cube is held by contact and
  friction alone. Cost: the paper's C_pick (omega_t 8, omega_Op 4 where the paper has 2, omega_ee 1, omega_c 0.1
  on the table), a joint-limit term that keeps joint 4 away from -pi (XPBD wraps joint angles at +-pi), and two
  terms of ours: grasp_closure (weight 6, radius 0.03 m: closing the fingers costs away from the cube and pays
  within about 2.5 cm of it) and yaw_alignment (weight 1: the fingers square to the cube's faces; the 7.6 cm
  opening leaves 13 mm a side for the square 5 cm cube, 2.7 mm for its 7.07 cm diagonal at 45 deg). XPBD needs
  gravity compensation on the arm (its drives are soft) and the uncollapsed grasp frame for the end-effector
  point. Success: the cube's centre within 5 cm of the goal for 0.2 s (a thrown cube that passes through the goal
  does not count); the time to goal is when it arrived. Why the grip is built this way (CPU, one world,
  benchmarks/pick_physics.py; RESULTS.md, "pick: a grip that holds"): 16 randomized trials place the cube between
  the pads in the air, squeeze, hold, lift and carry it. Fingers pushed with 5 or 10 N: 12 and 7 of 16 at 8 XPBD
  iterations, 16 of 16 at 12 (20 N squeezes the cube out: 3 of 16). Velocity-driven fingers press with a force set
  by their mass and the iterations, not by their gain (measured before, with gains 100 and 1000), and before the
  coupling below they carried 0 of 8 where 10 N carried 6 of 8 (a throwaway script); with the coupling, velocity
  drives fight it. The fingers mimic each other, as the Panda's do: without the coupling two equal forces leave
  the fingers and the cube free to slide together along the finger axis, and a carried cube drifted until one
  finger met its limit. The base's speed limit is 0.15 m/s: at 0.3 m/s the planner's carries shook the cube loose.
  omega_Op 4: with 2 the planner held the cube for seconds but did not carry it towards the goal. Closed loop,
  the rollouts in Newton's order (every figure up to the Jacobi mode below), at the paper's K = 500: on an H100,
  59 of 60 seeds (0 to 59) succeeded, in 3.11 +- 2.45 s (seeds 0 to 19: 20 of 20, 3.55 +- 2.29 s); on the 2-core
  CPU (20 s limit) 19 of 20 (seeds 0 to 19) in 2.85 +- 1.23 s (the failure dropped
  the cube mid-carry). grasp_closure's radius 0.05 m instead of 0.03 gave 20 of 20 on the CPU but 56 of 60 on the
  H100 (RESULTS.md), so 0.03 stays. At K = 128, 10 of 12 (seeds 6 to 17) in 4.97 +- 1.63 s; on seeds 0 to 5 at K =
  128 (success at the first step within 5 cm) T = 10 succeeded in 5 of 6 where the paper's T = 6 succeeded in 2.
  The rollouts find contacts every substep: once per step (collide: step) the picks took twice as long
  (RESULTS.md). The rollouts' contact buffer: 48 per world (a traced K = 128 episode had at most 23.1 per world,
  the mean over the worlds at a horizon's last step, with the cube between the fingers, and 23 in the world;
  Newton's estimate is 210): 1.15x faster on the CPU, the same on the H100. The rollouts' XPBD runs in its Jacobi
  mode (jacobi_xpbd; the world keeps Newton's order): the contact, joint and mimic solves of an iteration read the
  same poses and run as parallel graph branches. On an H200, K = 1024, T = 6: 103 iterations/s against 64 in
  Newton's order; closed loop at K = 500, seeds 0 to 39: 40 of 40 in 3.49 +- 3.55 s (16 iterations in both the
  model and the world: 40 of 40 in 2.73 +- 2.20 s, at 83 iterations/s; RESULTS.md). Those figures applied the
  contacts' and then the joints' deltas in turn; since the seventh session the mode adds them and applies them
  once (FusedXPBD.summed_jacobi): the scripted grip carried 15 of 16 against 14 of 16, and on the CPU at K = 500,
  seeds 0 to 39, 40 of 40 in 3.28 +- 2.10 s (the H200 in turn: 40 of 40 in 3.49 +- 3.55 s); on an H200 it runs
  at 105 iterations/s against 104 in turn (eighth session). 10 iterations in the rollouts only
  (simulation.rollout_iterations: 10; the world keeps 12) ran at 120/s on the H200 but picked no better on the
  CPU at K = 500 (seeds 0 to 19: 19 of 20 in 3.54 +- 2.87 s), so the rollouts keep 12. On a CPU the mode in turn is no faster than Newton's order (264 ms per iteration either way at K = 128,
  T = 6) and the summed application takes 237 ms; at K = 128 the picks took longer in turn (seeds 6 to 17: 11 of
  12 in 9.57 +- 5.24 s; summed 11 of 12 in 5.69 +- 3.25 s); jacobi_xpbd: false gives Newton's order.
  Since the fourteenth session the rollouts take 2 substeps of 20 iterations (rollout_substeps,
  rollout_iterations; the world keeps 4 of 12): 240 solver iterations and 12 collisions a 6-step horizon
  instead of 288 and 24. The grip check in the rollouts' order (pick_physics.py grip --order jacobi, seeds
  1 to 32) carried 32 of 32, where 4 of 12 carried 30 (2 of 16: 24; 2 of 18: 28; 16 trials each: 4 of 8: 7,
  4 of 10: 14, 3 of 12: 7, 1 of 40: 2); closed loop on the CPU at K = 500, seeds 0 to 9: 10 of 10 in 2.80 +-
  0.33 s (seeds 10 to 13: 4 of 4); at K = 1024, T = 6 on an H100 142 iterations/s against 104 (with
  Simulator.concurrent_collision, now on), on the CPU at K = 128 273 ms an iteration against 402 to 427 ms.
  2 of 18 ran at 155/s on the H100 but its grip check carried 28 of 32 and its picks were slower (seeds 0 to 3:
  4.26 s on average against 2.75 s), so the rollouts keep 20 (RESULTS.md). The solver's launches take 160 threads
  a block (block_dim): at K = 1024, T = 6 on an H100 160 to 161 iterations/s against 144 with Warp's 256 (128:
  147 to 149, 192: 157, 64: 144, 96: 85), the same arithmetic (a CPU ignores it; RESULTS.md, sixteenth session).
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
  rollout_substeps: 2          # the rollouts only: 2 substeps of 20 iterations; the world keeps 4 of 12 (notes)
  xpbd:
    jacobi: true               # the rollouts only: 1.6x the iterations per second on an H200 (deltas in turn)
    rollout_iterations: 20
    block_dim: 160             # CUDA threads per block of the solver's launches: fastest at K = 1024 (notes)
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
