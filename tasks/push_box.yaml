# push_box: an omnidirectional base pushes a box to a goal pose (the seed paper's Fig. 3).
name: push_box
description: An omnidirectional base pushes a 0.3 m box to a goal pose without touching two obstacles.
notes: >
  Solver chosen by measurement (benchmarks/compare_solvers.py, table in benchmarks/RESULTS.md): closed loop on
  pose 1, K=64, 2 runs on the 2-core CPU. XPBD (4 iterations, 4 substeps of 10 ms) succeeded 2/2 in 11.0 s
  mean at 16.7 ms per planning step; SemiImplicit succeeded 1/2 (20.2 s) at 4.7 ms; Featherstone 0/2 at 9.7 ms;
  MuJoCo-Warp 1/2 (10.6 s) at 66 ms.
  The penalty solvers need soft contacts (ke 5e3) to stay stable at 10 ms substeps with a 5 kg box, so the box
  sinks 4 mm and the SemiImplicit base sags 3 cm on its penalty joint; XPBD holds both within 2 mm and tracks
  the velocity command within 2%. XPBD wins on success; on the GPU its rollout is ~2x SemiImplicit's, well
  inside the planning budget. contact_ke/kd/kf are the penalty solvers' parameters (XPBD ignores them);
  contact_ke also converts penetration into the contact-force estimate of the contact cost [N].
  Speed settings (issue 6): contacts once per control period (reused by the 4 substeps) and a contact buffer of
  16 per world; with the fused cost kernels they cut the launches of an iteration from 1751 to 1271, and the
  fused XPBD step (simulation.fused_xpbd, the default) to 849 with the same physics. Two XPBD
  iterations instead of 4 would cut them to 791 (CPU, K = 128: 113 instead of 61 iterations/s; 49 before
  the speed work) but cost pose 2 its few successes: K = 300 on the CPU, 3/16 with 4 iterations (seeds 5 to 20)
  against 0/15 with 2 (seeds 5 to 19; pose 1: 20/20 with 2). Success first: 4 iterations. (Measured while the
  simulated world shared these settings; it now always collides every substep.)
simulation:
  solver: xpbd
  dt: 0.04
  substeps: 4
  solver_options: {iterations: 4}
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
# C_push = C_dist + C_align + C_coll (paper eq. 1 and Fig. 3)
objective:
  - {type: body_distance, actor: robot, target: box, planar: true, weight: 0.2}     # omega_t
  - {type: goal_distance, actor: box, planar: true, weight: 2.0}                    # omega_Op
  - {type: goal_yaw, actor: box, yaw_symmetry: 4, weight: 3.0}                      # omega_Or
  - {type: push_alignment, actor: box, target: robot, weight: 0.6}                  # omega_a
  - {type: contact, actors: [obstacle_1, obstacle_2], weight: 10.0}                 # omega_c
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
