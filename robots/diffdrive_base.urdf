<?xml version="1.0"?>
<!-- Differential-drive base in the spirit of a Clearpath Boxer: a 0.74 x 0.56 x 0.2 m body, two driven
     wheels of radius 0.08 m on a 0.5 m track, and two passive caster spheres (give them zero friction: they
     stand for free-rolling casters). Wheels and casters reach 0.14 m below the base frame. Inertias are
     those of the solid primitives. -->
<robot name="diffdrive_base">
  <link name="base">
    <inertial><origin xyz="0 0 0"/><mass value="40.0"/>
      <inertia ixx="1.18" iyy="1.96" izz="2.87" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><box size="0.74 0.56 0.2"/></geometry></visual>
    <collision><geometry><box size="0.74 0.56 0.2"/></geometry></collision>
  </link>
  <link name="left_wheel">
    <inertial><mass value="2.0"/><inertia ixx="0.0036" iyy="0.0064" izz="0.0036" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.08" length="0.05"/></geometry></collision>
  </link>
  <link name="right_wheel">
    <inertial><mass value="2.0"/><inertia ixx="0.0036" iyy="0.0064" izz="0.0036" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.08" length="0.05"/></geometry></collision>
  </link>
  <link name="front_caster">
    <inertial><mass value="0.5"/><inertia ixx="0.00032" iyy="0.00032" izz="0.00032" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><sphere radius="0.04"/></geometry></collision>
  </link>
  <link name="rear_caster">
    <inertial><mass value="0.5"/><inertia ixx="0.00032" iyy="0.00032" izz="0.00032" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><sphere radius="0.04"/></geometry></collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base"/><child link="left_wheel"/><origin xyz="0 0.25 -0.06"/><axis xyz="0 1 0"/>
  </joint>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="base"/><child link="right_wheel"/><origin xyz="0 -0.25 -0.06"/><axis xyz="0 1 0"/>
  </joint>
  <joint name="front_caster_joint" type="fixed">
    <parent link="base"/><child link="front_caster"/><origin xyz="0.3 0 -0.1"/>
  </joint>
  <joint name="rear_caster_joint" type="fixed">
    <parent link="base"/><child link="rear_caster"/><origin xyz="-0.3 0 -0.1"/>
  </joint>
</robot>
