# pick: a 12-DOF mobile manipulator moves a cube from a table to an [x, y, z] goal (the seed paper's Fig. 6).
name: pick
description: An omnidirectional base with a Panda-like arm and a two-finger gripper moves a 5 cm cube from a table to a goal in the air.
notes: >
  All 12 DOF (base x, y, yaw; 7 arm joints; 2 fingers) are sampled at once as velocity commands; there are no
  scripted approach or grasp phases and no attachment: the cube is held by contact and friction alone.
  Cost (paper eq. for C_pick): omega_t |p_EE - p_O| + omega_Op |p_G - p_O| + omega_ee |(roll, pitch)| of the
  gripper against pointing down + C_coll on the table (paper weights 8, 2, 1, 0.1), with a joint-limit term that
  keeps joint 4 away from -pi (XPBD wraps joint angles at +-pi; its margin applies to revolute joints only) and
  a grasp_closure term (our addition, weight 6, radius 0.03 m): closing the fingers costs away from the cube and
  pays within about 2.5 cm of it, counting only the less closed finger. Without it nothing in C_pick rewards
  closing: the fingers take 0.3 s to reach a 5 cm cube from 8 cm open, longer than the 0.24 s horizon, and a lift
  pays only after the grasp holds. XPBD needs gravity compensation on the arm (its drives are soft) and the
  uncollapsed grasp frame for the end-effector point. Success: the cube's centre within 5 cm of the goal.
  Grasp physics, measured in one world with the cube placed between the pads in the air and both fingers
  commanded shut: as first shipped (fingers 0.015 kg, 4 XPBD iterations, 0.05 m/s) each pad pressed 0.2 N,
  friction saturated (tangential = normal) and the cube fell; a blocked velocity-driven finger's force grows
  with its mass and with the iterations, not with the gain (gain 100 or 1000: the same). 0.3 kg fingers at 4
  iterations: 0.5 N per pad, the cube fell. 0.3 kg, 8 iterations, contact and joint relaxation 1.0: 1.8 N
  normal, 0.65 N tangential per pad, the cube held but slid 1.1 cm in 1.2 s (16 iterations: 4 mm); raising mu
  from 1 to 10 hardly changed the slide, so it is XPBD's convergence, not Coulomb's limit.
  rigid_contact_con_weighting false made the squeeze eject the cube. Hence 0.3 kg fingers (URDF), 8
  iterations, relaxations 1.0, the finger speed limit raised to 0.1 m/s (the URDF's is 0.2) and an initial
  opening of 0.038 m per finger (just inside the 0.04 limit, where the hold term has a slope; 7.6 cm takes the
  5 cm cube at up to about 40 deg of yaw). A closed-loop step at K = 128 on the 2-core CPU took 210 to 230 ms
  with 8 iterations against 152 ms with 4.
  Closed loop (K = 128, CPU, wmppi eval --runs 2, seeds 0 and 1): 0/2; final cube distances 1.023 m (the cube
  left the table and was dragged across the floor) and 0.435 m. A traced seed-0 episode (one world, same
  settings) grasped, lifted the cube 4 cm and carried it 0.2 m towards the goal (t = 14.0 to 14.8 s, the cube
  8 mm from the grasp point throughout), then lowered the hand and opened the fingers at 14.84 s: the cube
  fell to the floor. Open problems: the release (the hold part of grasp_closure pays for opening once the
  rollouts lose the cube); without that part the fingers shut before they straddle the cube; with a quarter
  of it one episode flung the cube off the table at 0.1 m/s closing speed (XPBD squeeze ejection).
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
      - {joint: base_x, mode: velocity, lower: -0.3, upper: 0.3, noise_sigma: 0.15}
      - {joint: base_y, mode: velocity, lower: -0.3, upper: 0.3, noise_sigma: 0.15}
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
  - {type: goal_distance, actor: cube, weight: 2.0}                                  # omega_Op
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
  horizon: 6
  n_knots: 3
  spline_degree: 2
  eta_lower: 5.0
  eta_upper: 10.0
  beta: 0.1
  beta_min: 1.0e-5
  beta_max: 1.0e4
success:
  actor: cube
  position_tolerance: 0.05
  max_time: 30.0
