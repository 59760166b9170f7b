<?xml version="1.0"?>
<!-- Omnidirectional mobile base: a 0.5 x 0.4 x 0.2 m, 30 kg body. The planar (x, y, yaw) joint that moves
     it is added by wmppi (base: omnidirectional), so the URDF holds the body alone. -->
<robot name="omni_base">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="30.0"/>
      <!-- solid box: I = m/12 (b^2 + c^2) -->
      <inertia ixx="0.5" iyy="0.725" izz="1.025" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual><geometry><box size="0.5 0.4 0.2"/></geometry></visual>
    <collision><geometry><box size="0.5 0.4 0.2"/></geometry></collision>
  </link>
</robot>
