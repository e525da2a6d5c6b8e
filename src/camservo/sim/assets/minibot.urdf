<?xml version="1.0"?>
<!-- A small round robot from primitives, 0.18 m across (about half the turtlebot2), a
     light body with a dark top, a red sensor at the front and a thin mast at the back.
     It turns about its middle. Forward is +x. Origin on the ground, at the centre. -->
<robot name="minibot">
  <material name="body"><color rgba="0.78 0.78 0.74 1"/></material>
  <material name="black"><color rgba="0.04 0.04 0.04 1"/></material>
  <material name="top"><color rgba="0.15 0.16 0.18 1"/></material>
  <material name="red"><color rgba="0.80 0.10 0.10 1"/></material>
  <material name="steel"><color rgba="0.40 0.40 0.42 1"/></material>
  <link name="base_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="1.2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual name="body"><origin xyz="0 0 0.04"/><geometry><cylinder radius="0.09" length="0.06"/></geometry><material name="body"/></visual>
    <visual name="top"><origin xyz="0 0 0.074"/><geometry><cylinder radius="0.085" length="0.008"/></geometry><material name="top"/></visual>
    <visual name="sensor"><origin xyz="0.06 0 0.092"/><geometry><box size="0.035 0.09 0.03"/></geometry><material name="red"/></visual>
    <visual name="mast"><origin xyz="-0.06 0 0.115"/><geometry><cylinder radius="0.006" length="0.075"/></geometry><material name="steel"/></visual>
    <visual name="mast_cap"><origin xyz="-0.06 0 0.155"/><geometry><sphere radius="0.012"/></geometry><material name="steel"/></visual>
    <visual name="wheel_left"><origin xyz="0 0.08 0.02" rpy="1.5708 0 0"/><geometry><cylinder radius="0.02" length="0.015"/></geometry><material name="black"/></visual>
    <visual name="wheel_right"><origin xyz="0 -0.08 0.02" rpy="1.5708 0 0"/><geometry><cylinder radius="0.02" length="0.015"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0.08"/><geometry><cylinder radius="0.09" length="0.16"/></geometry></collision>
  </link>
</robot>
