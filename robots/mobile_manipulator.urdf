<?xml version="1.0"?>
<!-- Mobile manipulator for pick tasks: a Franka Emika Panda (7 revolute joints) with its two-finger hand
     (2 prismatic joints) on an omnidirectional base. 9 joints here; the planar (x, y, yaw) joint of the base
     is added by wmppi (base: omnidirectional), so the URDF root is the base link: 12 DOF in all.
     Primitive collision geometry only (no meshes). Inertias are those of the collision primitives, of uniform
     density per link, raised to at least 1e-3 kg m^2 (1e-4 on the fingers); arm links 1-7 also carry 0.1 kg m^2
     (times the identity) of motor reflected inertia, the armature=0.1 of MuJoCo Menagerie's Panda, which a URDF
     cannot state and XPBD does not support: without it SolverXPBD (4 iterations, dt 0.01) diverges under gravity.
     SI units. -->
<robot name="mobile_manipulator">
  <!-- Omnidirectional base: a 0.6 x 0.5 x 0.3 m, 50 kg box; the frame is at its centre (top face at z =
       0.15). -->
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="50"/>
      <inertia ixx="1.41667" ixy="0" ixz="0" iyy="1.875" iyz="0" izz="2.54167"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.6 0.5 0.3"/></geometry>
    </collision>
  </link>
  <!-- Panda arm. Link frames, joint origins and limits as the published franka_description panda_arm.urdf;
       link masses from Franka's published dynamic parameters; collision primitives sized to the real links. -->
  <link name="panda_link0">
    <inertial>
      <origin xyz="-0.0286129 0 0.0628468" rpy="0 0 0"/>
      <mass value="2.9"/>
      <inertia ixx="0.0077" ixy="0" ixz="-0.001066" iyy="0.011584" iyz="0" izz="0.010937"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.14"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.08 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.1 0.12 0.1"/></geometry>
    </collision>
  </link>
  <link name="panda_link1">
    <inertial>
      <origin xyz="0 0 -0.0628571" rpy="0 0 0"/>
      <mass value="4.970684"/>
      <inertia ixx="0.127819" ixy="0" ixz="0" iyy="0.12718" iyz="0" izz="0.109586"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.11" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.16"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="panda_link2">
    <inertial>
      <origin xyz="0 -0.0674138 0" rpy="0 0 0"/>
      <mass value="0.646926"/>
      <inertia ixx="0.103892" ixy="0" ixz="0" iyy="0.101245" iyz="0" izz="0.103812"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.115 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.17"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="panda_link3">
    <inertial>
      <origin xyz="0.0302084 0 -0.050707" rpy="0 0 0"/>
      <mass value="3.228604"/>
      <inertia ixx="0.113089" ixy="0" ixz="-0.004946" iyy="0.117891" iyz="0" izz="0.11087"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.16"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.11"/></geometry>
    </collision>
  </link>
  <link name="panda_link4">
    <inertial>
      <origin xyz="-0.0462 0.0392 0" rpy="0 0 0"/>
      <mass value="3.587895"/>
      <inertia ixx="0.111919" ixy="0.005105" ixz="0" iyy="0.111842" iyz="0" izz="0.117538"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.11"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.0825 0.07 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.14"/></geometry>
    </collision>
  </link>
  <link name="panda_link5">
    <inertial>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <mass value="1.225946"/>
      <inertia ixx="0.105711" ixy="0" ixz="0" iyy="0.105711" iyz="0" izz="0.101532"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.22"/></geometry>
    </collision>
  </link>
  <link name="panda_link6">
    <inertial>
      <origin xyz="0.0128493 0 0" rpy="0 0 0"/>
      <mass value="1.666555"/>
      <inertia ixx="0.102479" ixy="0" ixz="0" iyy="0.103262" iyz="0" izz="0.102964"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.11"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.044 0 0" rpy="0 0 0"/>
      <geometry><box size="0.088 0.07 0.07"/></geometry>
    </collision>
  </link>
  <link name="panda_link7">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="0.735522"/>
      <inertia ixx="0.101114" ixy="0" ixz="0" iyy="0.101114" iyz="0" izz="0.101"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.11"/></geometry>
    </collision>
  </link>
  <!-- Panda hand: the flange frame rotated -45 deg about z, as the real hand; fingers slide along its y. -->
  <link name="panda_hand">
    <inertial>
      <origin xyz="0 0 0.028" rpy="0 0 0"/>
      <mass value="0.73"/>
      <inertia ixx="0.002624" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.002652"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.028" rpy="0 0 0"/>
      <geometry><box size="0.06 0.2 0.056"/></geometry>
    </collision>
  </link>
  <!-- Fingers: a body and a flat 20 x 20 mm pad whose inner face is the finger frame's y = 0 plane (the
       fingers touch at q = 0). Box-on-box pads give flat contact patches for grasping. Each finger weighs
       0.3 kg instead of Franka's 0.015 kg: the reflected mass of the gripper's drive (as the armature of the
       arm links), which a URDF cannot state. Under XPBD a blocked velocity-driven finger squeezes with a
       force that grows with its mass (and the solver's iterations), not with the drive gain: at 0.015 kg it
       pressed 0.2 N on a cube and let a 0.1 kg cube fall (measurements in tasks/pick.yaml). -->
  <link name="panda_leftfinger">
    <inertial>
      <origin xyz="0 0.0111525 0.0284407" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
    <collision>
      <origin xyz="0 0.012 0.027" rpy="0 0 0"/>
      <geometry><box size="0.02 0.016 0.054"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0.002 0.044" rpy="0 0 0"/>
      <geometry><box size="0.02 0.004 0.02"/></geometry>
    </collision>
  </link>
  <link name="panda_rightfinger">
    <inertial>
      <origin xyz="0 -0.0111525 0.0284407" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.012 0.027" rpy="0 0 0"/>
      <geometry><box size="0.02 0.016 0.054"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.002 0.044" rpy="0 0 0"/>
      <geometry><box size="0.02 0.004 0.02"/></geometry>
    </collision>
  </link>
  <!-- End-effector frame for costs: between the finger pads, 0.1034 m from the flange (Franka's TCP). A
       small mass and inertia: Newton gives a massless link zero inverse mass, which XPBD's joints handle
       badly. -->
  <link name="panda_grasp">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <!-- The arm stands on the base's top face, 0.2 m forward of its centre. -->
  <joint name="panda_mount" type="fixed">
    <parent link="base"/>
    <child link="panda_link0"/>
    <origin xyz="0.2 0 0.15" rpy="0 0 0"/>
  </joint>
  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/>
  </joint>
  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <!-- The flange (panda_link8 of the published URDF, 0.107 m along joint 7) carries the hand. -->
  <joint name="panda_hand_joint" type="fixed">
    <parent link="panda_link7"/>
    <child link="panda_hand"/>
    <origin xyz="0 0 0.107" rpy="0 0 -0.7853981633974483"/>
  </joint>
  <joint name="panda_finger_joint1" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_leftfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>
  <!-- Coupled to finger 1, as the Panda's gripper: without the coupling two equal squeezing forces leave the
       fingers and a held cube free to slide together along the finger axis, and a carried cube drifted until one
       finger met its limit and the cube fell. -->
  <joint name="panda_finger_joint2" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_rightfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.04" effort="20" velocity="0.2"/>
    <mimic joint="panda_finger_joint1" multiplier="1" offset="0"/>
  </joint>
  <joint name="panda_grasp_joint" type="fixed">
    <parent link="panda_hand"/>
    <child link="panda_grasp"/>
    <origin xyz="0 0 0.1034" rpy="0 0 0"/>
  </joint>
</robot>
