# push_sphere: the omnidirectional base rolls a ball to a goal between two walls (the seed paper's Fig. 4).
name: push_sphere
description: An omnidirectional base rolls a 0.3 m ball to a goal between two walls.
notes: >
  Same base, solver and contact settings as push_box (chosen there by measurement). The ball rolls, so the
  cost keeps the robot near it (omega_t) and behind it (omega_a) with a weak pull to the goal (omega_Op);
  the walls are penalised weakly (omega_c), as in the paper. Success: the ball's centre within 5 cm of the goal.
  Rolling resistance: with Newton's default (1e-4 m) a pushed ball rolls on for metres; over 20 runs at K = 300
  (CPU) 12 of 40 episodes failed with the ball 8.7 to 12.8 m away, having passed the goal at speed. 0.005 m on the
  ball then left pose 2 at 12/20: the ball rolled 2 to 9 cm past the goal, the robot stood on its far side, and
  getting behind the ball again lies beyond the 0.32 s horizon (traced: the robot stood still for 25 s). 0.02 m
  on the ball, which XPBD averages with the ground's 1e-4 m to 0.01 m (a rolling-resistance coefficient of 0.067
  at r = 0.15 m, a ball on carpet: rolling at 0.5 m/s it stops within 0.26 m and 1 s, against 1.04 m and 4 s
  with 0.005 m) gave pose 2 39/40 and pose 1 39/40 (CPU, K = 300, seeds 0 to 39; RESULTS.md), against 12/20
  and 20/20 with 0.005 m. Those failures were a ball at rest 5 to 9 cm from the goal with the robot behind it.
  The cause, traced in the model's own costs (pose 2 seed 36, RESULTS.md): the paper's alignment term, cos(theta)
  + 1 between ball->robot and ball->goal, turns fast as the ball nears the goal (1 cm off the line at 1 cm from it
  is 45 deg), so pushing from 6 cm to 1 cm cost 0.41 against 0.32 for standing still, while the goal term had only
  0.1 x 6 cm left to gain. Two changes: the alignment term fades out within 6 cm of the goal (radius 0.06:
  times min(1, (r / 0.06 m)^2)), and the robot term measures from the centre of the base's front face (offset
  0.25 m) rather than from the base's centre, so the base pushes with one face, turned square to the ball (from
  the centre the distance in contact runs from 0.35 to 0.47 m with the face and the yaw). On the stalled seeds
  (CPU, K = 300):
  both changes 4 of 4, the fade alone 3 of 4, the front face alone 2 of 4, a 12-step horizon 0 of 2. Both, CPU, K
  = 300, seeds 0 to 39: pose 1 40/40 (4.36 +- 0.13 s, 4.28 +- 0.07 s over seeds 0-19 and 20-39), pose 2 40/40
  (4.29 +- 0.23 s, 4.17 +- 0.11 s), against 39/40 and 39/40 before. On an H200 (K = 300, seeds 0 to 19): 20/20
  on both poses, each episode's time to goal the CPU's.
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
