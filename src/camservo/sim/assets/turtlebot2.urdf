<?xml version="1.0"?>
<!-- A Turtlebot-2-like robot from primitives: Kobuki-like round base, three stacked
     plates on standoffs, a sensor box at the front of the top plate; dark on purpose so
     that its heading is hard to see. Forward is +x. Origin on the ground, at the centre. -->
<robot name="turtlebot2">
  <material name="base"><color rgba="0.14 0.14 0.15 1"/></material>
  <material name="black"><color rgba="0.04 0.04 0.04 1"/></material>
  <material name="plate"><color rgba="0.20 0.20 0.21 1"/></material>
  <material name="steel"><color rgba="0.35 0.35 0.36 1"/></material>
  <material name="dark"><color rgba="0.10 0.10 0.11 1"/></material>
  <link name="base_link">
    <inertial><origin xyz="0 0 0.1"/><mass value="6.3"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
    <visual name="kobuki_body"><origin xyz="0 0 0.055"/><geometry><cylinder radius="0.175" length="0.09"/></geometry><material name="base"/></visual>
    <visual name="bumper"><origin xyz="0 0 0.035"/><geometry><cylinder radius="0.178" length="0.03"/></geometry><material name="black"/></visual>
    <visual name="wheel_left"><origin xyz="0 0.12 0.035"/><geometry><box size="0.07 0.025 0.07"/></geometry><material name="black"/></visual>
    <visual name="wheel_right"><origin xyz="0 -0.12 0.035"/><geometry><box size="0.07 0.025 0.07"/></geometry><material name="black"/></visual>
    <visual name="plate_0"><origin xyz="0 0 0.13"/><geometry><cylinder radius="0.165" length="0.008"/></geometry><material name="plate"/></visual>
    <visual name="plate_1"><origin xyz="0 0 0.26"/><geometry><cylinder radius="0.165" length="0.008"/></geometry><material name="plate"/></visual>
    <visual name="plate_2"><origin xyz="0 0 0.4"/><geometry><cylinder radius="0.165" length="0.008"/></geometry><material name="plate"/></visual>
    <visual name="standoff_low_0"><origin xyz="0.1126 0.0650 0.115"/><geometry><cylinder radius="0.006" length="0.03"/></geometry><material name="steel"/></visual>
    <visual name="standoff_mid_0"><origin xyz="0.1126 0.0650 0.195"/><geometry><cylinder radius="0.006" length="0.13"/></geometry><material name="steel"/></visual>
    <visual name="standoff_top_0"><origin xyz="0.1126 0.0650 0.33"/><geometry><cylinder radius="0.006" length="0.14"/></geometry><material name="steel"/></visual>
    <visual name="standoff_low_1"><origin xyz="0.0000 0.1300 0.115"/><geometry><cylinder radius="0.006" length="0.03"/></geometry><material name="steel"/></visual>
    <visual name="standoff_mid_1"><origin xyz="0.0000 0.1300 0.195"/><geometry><cylinder radius="0.006" length="0.13"/></geometry><material name="steel"/></visual>
    <visual name="standoff_top_1"><origin xyz="0.0000 0.1300 0.33"/><geometry><cylinder radius="0.006" length="0.14"/></geometry><material name="steel"/></visual>
    <visual name="standoff_low_2"><origin xyz="-0.1126 0.0650 0.115"/><geometry><cylinder radius="0.006" length="0.03"/></geometry><material name="steel"/></visual>
    <visual name="standoff_mid_2"><origin xyz="-0.1126 0.0650 0.195"/><geometry><cylinder radius="0.006" length="0.13"/></geometry><material name="steel"/></visual>
    <visual name="standoff_top_2"><origin xyz="-0.1126 0.0650 0.33"/><geometry><cylinder radius="0.006" length="0.14"/></geometry><material name="steel"/></visual>
    <visual name="standoff_low_3"><origin xyz="-0.1126 -0.0650 0.115"/><geometry><cylinder radius="0.006" length="0.03"/></geometry><material name="steel"/></visual>
    <visual name="standoff_mid_3"><origin xyz="-0.1126 -0.0650 0.195"/><geometry><cylinder radius="0.006" length="0.13"/></geometry><material name="steel"/></visual>
    <visual name="standoff_top_3"><origin xyz="-0.1126 -0.0650 0.33"/><geometry><cylinder radius="0.006" length="0.14"/></geometry><material name="steel"/></visual>
    <visual name="standoff_low_4"><origin xyz="-0.0000 -0.1300 0.115"/><geometry><cylinder radius="0.006" length="0.03"/></geometry><material name="steel"/></visual>
    <visual name="standoff_mid_4"><origin xyz="-0.0000 -0.1300 0.195"/><geometry><cylinder radius="0.006" length="0.13"/></geometry><material name="steel"/></visual>
    <visual name="standoff_top_4"><origin xyz="-0.0000 -0.1300 0.33"/><geometry><cylinder radius="0.006" length="0.14"/></geometry><material name="steel"/></visual>
    <visual name="standoff_low_5"><origin xyz="0.1126 -0.0650 0.115"/><geometry><cylinder radius="0.006" length="0.03"/></geometry><material name="steel"/></visual>
    <visual name="standoff_mid_5"><origin xyz="0.1126 -0.0650 0.195"/><geometry><cylinder radius="0.006" length="0.13"/></geometry><material name="steel"/></visual>
    <visual name="standoff_top_5"><origin xyz="0.1126 -0.0650 0.33"/><geometry><cylinder radius="0.006" length="0.14"/></geometry><material name="steel"/></visual>
    <visual name="sensor_box"><origin xyz="0.07 0 0.44"/><geometry><box size="0.06 0.27 0.06"/></geometry><material name="dark"/></visual>
    <visual name="sensor_stand"><origin xyz="0.07 0 0.407"/><geometry><box size="0.03 0.05 0.007"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.235"/><geometry><cylinder radius="0.178" length="0.45"/></geometry></collision>
  </link>
</robot>
