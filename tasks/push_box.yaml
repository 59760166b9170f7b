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
  fused XPBD step (simulation.fused_xpbd, the default) to 689 with the same physics (4 iterations; 553 with 3).
  Weights and iterations, by 20-run evaluations on an H100 (K = 300, benchmarks/RESULTS.md): the paper's
  weights gave pose 2 3/20 (13 of 17 failures with the box pushed into the corner below obstacle_1). omega_Op 4
  and omega_a 3 push the box along the line to the goal instead (CPU 15/20), but then the alignment term, whose
  slope grows like 1/r near the goal, balanced the goal term about 5 cm out (a stall at K = 64). Its fade
  (radius 0.2 m: the term times min(1, (r / 0.2)^2)) removes the stall: pose 1 20/20 at K = 300 and 5/5 at
  K = 64 on the CPU. With that objective, 4 XPBD iterations: pose 1 20/20 in 4.83 +- 0.68 s, pose 2 17/20;
  3 iterations: pose 1 20/20 in 4.53 s, pose 2 15/20 in 4.29 s, and 275 instead of 218 planning iterations/s
  at K = 1024. 17/20 against 15/20 is within chance (Fisher p = 0.7); 2 iterations had lost pose 2 clearly
  (0/15 against 3/16), so 3 is the fewest that keeps it. Shipped: 3 iterations. Pose 2 then failed 6 of 20 on
  an H100 and 11 of the next 20 seeds: the box was turned early, pushed above the line to the goal, and stopped
  below obstacle_1, where every push towards the goal brings box or robot against the obstacle. The clearance
  terms (ours: 5 per metre that the box's centre comes within 0.55 m of an obstacle's, in x-y; the straight
  lines to the goals pass 0.62 m and more from them) keep the box off that corner before the contact term can
  see it: pose 2 38/40 against 25/40 (CPU, K = 300, seeds 0 to 39), pose 1 20/20 (seeds 0 to 19; RESULTS.md).
  The failures left then turned the box to the goal's yaw early and pushed it a little above the line. The yaw
  term is faded in towards the goal (times min(1, (0.3 m / r)^2), r the box's distance to the goal): with the
  clearance terms pose 2 30/30 in 3.04 s and pose 1 20/20 in 4.07 s (CPU, K = 300; RESULTS.md); a weaker yaw
  weight everywhere (1 instead of 3) gave pose 2 60/60 but pose 1 10/20, the box left unturned at the goal.
  On an H200 (K = 300, seeds 0 to 19): pose 1 20/20 in 4.20 +- 0.52 s, pose 2 20/20 in 3.06 +- 0.43 s.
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
# C_push = C_dist + C_align + C_coll (paper eq. 1 and Fig. 3; two weights, two fades and the clearance differ: notes)
objective:
  - {type: body_distance, actor: robot, target: box, planar: true, weight: 0.2}     # omega_t
  - {type: goal_distance, actor: box, planar: true, weight: 4.0}                    # omega_Op (paper 2; notes)
  - {type: goal_yaw, actor: box, yaw_symmetry: 4, weight: 3.0, radius: 0.3}         # omega_Or, faded in
  - {type: push_alignment, actor: box, target: robot, weight: 3.0, radius: 0.2}     # omega_a (paper 0.6), faded
  - {type: contact, actors: [obstacle_1, obstacle_2], weight: 10.0}                 # omega_c
  - {type: clearance, actor: box, target: obstacle_1, planar: true, radius: 0.55, weight: 5.0}   # ours (notes)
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
