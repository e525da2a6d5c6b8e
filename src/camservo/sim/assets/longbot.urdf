<?xml version="1.0"?>
<!-- A long, car-like differential robot from primitives, 0.50 x 0.25 m: its two drive
     wheels sit under the rear, a caster under the front, so it turns on the spot about
     its rear axle (RobotSpec.pivot_x_m), 0.17 m behind the middle of its body. An orange
     bumper and a lidar at the front, a red tail panel at the back. Forward is +x.
     Origin on the ground, at the middle of the body. -->
<robot name="longbot">
  <material name="body"><color rgba="0.18 0.30 0.52 1"/></material>
  <material name="black"><color rgba="0.04 0.04 0.04 1"/></material>
  <material name="orange"><color rgba="0.95 0.50 0.08 1"/></material>
  <material name="red"><color rgba="0.70 0.08 0.08 1"/></material>
  <material name="dark"><color rgba="0.12 0.12 0.13 1"/></material>
  <link name="base_link">
    <inertial><origin xyz="0 0 0.08"/><mass value="8.0"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/></inertial>
    <visual name="chassis"><origin xyz="0 0 0.09"/><geometry><box size="0.46 0.25 0.10"/></geometry><material name="body"/></visual>
    <visual name="bumper"><origin xyz="0.24 0 0.075"/><geometry><box size="0.03 0.25 0.07"/></geometry><material name="orange"/></visual>
    <visual name="tail"><origin xyz="-0.235 0 0.10"/><geometry><box size="0.01 0.20 0.05"/></geometry><material name="red"/></visual>
    <visual name="deck"><origin xyz="-0.06 0 0.145"/><geometry><box size="0.26 0.21 0.01"/></geometry><material name="dark"/></visual>
    <visual name="lidar_stand"><origin xyz="0.15 0 0.155"/><geometry><cylinder radius="0.03" length="0.03"/></geometry><material name="dark"/></visual>
    <visual name="lidar"><origin xyz="0.15 0 0.19"/><geometry><cylinder radius="0.045" length="0.04"/></geometry><material name="black"/></visual>
    <visual name="wheel_left"><origin xyz="-0.17 0.145 0.05" rpy="1.5708 0 0"/><geometry><cylinder radius="0.05" length="0.04"/></geometry><material name="black"/></visual>
    <visual name="wheel_right"><origin xyz="-0.17 -0.145 0.05" rpy="1.5708 0 0"/><geometry><cylinder radius="0.05" length="0.04"/></geometry><material name="black"/></visual>
    <visual name="caster"><origin xyz="0.17 0 0.02"/><geometry><sphere radius="0.02"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0.10"/><geometry><box size="0.50 0.25 0.20"/></geometry></collision>
  </link>
</robot>
