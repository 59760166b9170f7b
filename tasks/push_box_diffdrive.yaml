# push_box_diffdrive: a differential-drive base pushes the box (the seed paper's Fig. 5).
name: push_box_diffdrive
description: A differential-drive base (Boxer-like) pushes a 0.3 m box to a goal pose without touching two obstacles.
notes: >
  The box, obstacles, poses, solver and contact settings of push_box; the robot is commanded by (v, omega),
  turned into wheel speeds from wheel radius and track. T = 12, K = 400 and omega_t, omega_Op, omega_c are the
  paper's; omega_Or is 2.5 (paper 3) and omega_a 3 (paper 0.6), for the reason at the end.
  Wheel model (measured open loop, XPBD, 1 world, CPU: 3 s at v = 0.3 m/s, then 2 s at omega = 1 rad/s):
  the simulator turns the wheel joints' frames so that the wheel axis is the frame's X (XPBD's twist; about Y it
  is a swing whose Jacobian vanishes at pi and the wheel stalled at odd multiples of pi), and puts the casters
  on free ball joints (differential.casters), because a zero-friction caster still drags: XPBD takes the mean
  of the two shapes' friction against the ground (0.4 here), MuJoCo the max. Before: 0.60 m and a 0.36 rad
  turn, the right wheel stalled near 3 pi; wheel axis only: 0.65 m and 0.98 rad; both: 0.90 m and 1.38 rad.
  Closed loop (K = 128, CPU, pose 1, 2 runs each): with the contact term's margin at 0 both runs ended on an
  obstacle contact (the episode's check counts a gap under 1 mm; the rollouts' cost saw no force), the box 0.32
  and 0.35 m from the goal. With margin 0.01 m (the cost sees gaps under 1 cm) and the speed settings of
  push_box, neither run touched an obstacle, but both ran out of time (40 s) with the box 0.36 m from the goal,
  its yaw right: pushed straight ahead, it is not brought across to the goal's y; pushing along an arc
  would turn it, which the yaw term (weight 3) resists within the 0.48 s horizon. Traced (K = 128, seed 0): the
  box reached (1.79, 0.02) at 4 s; the robot backed off, turned, and from 8 s on sat at (0.95, -0.75) facing
  +y beside obstacle_2, the push-alignment term satisfied (it is on the goal-box line) and every turn towards
  the box sweeping a corner into the obstacle's 1 cm margin. With the paper's weights the planner pushes straight
  on: a differential drive in face contact moves the box sideways only by steering it, and any turn costs yaw
  error at once while the gain towards the goal's y comes later than the horizon sees. From x = 1.8 to 2.0 the
  only push towards the goal is from below-left, where the robot's rear corner meets obstacle_2: the trap.
  omega_a 3 pulls the robot onto the goal-box line early, so it curves the box from x = 1.5 to 1.6, before the
  obstacles; omega_Or 2.5 accepts the temporary yaw error (about 0.22 rad) and still straightens the box before
  it arrives. Measured (CPU, pose 1): the paper's weights 0/2 at K = 200 and 0/2 at K = 400 (box 0.22 to 0.32 m
  short); 2.5 and 3: 4/4 at K = 400 (seeds 0 to 3, 15.83 +- 0.39 s) and 2/2 at K = 200; pose 2 2/2. The window is
  narrow: 3 and 3, the robot does not turn (0.45 m short); 1.5 and 3, 2 and 5, 1 and 3, the box arrives turned
  0.43 to 0.63 rad; 2 and 3 succeeded 5/5 at K = 400 (12.1 s) but lost a pose 2 run at K = 200; a horizon of
  24 alone changed nothing. On an H100, 20 runs of pose 1 at K = 400: 20/20 in 14.85 +- 1.86 s (paper 18.31 s).
simulation:
  solver: xpbd
  dt: 0.04
  substeps: 4
  solver_options: {iterations: 2}
  collide: step               # as push_box (issue 6)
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
  - {type: goal_yaw, actor: box, yaw_symmetry: 4, weight: 2.5}                      # omega_Or (paper 3, see notes)
  - {type: push_alignment, actor: box, target: robot, weight: 3.0}                  # omega_a (paper 0.6, see notes)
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
