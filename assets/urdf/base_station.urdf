<?xml version="1.0"?>
<!--
  marsbullet base station (lander): a fixed 1.0 x 1.0 x 0.4 m box with an antenna mast.
  Load with useFixedBase. Antenna 1.0 m above the ground it stands on.
-->
<robot name="marsbullet_base_station">
  <material name="body"><color rgba="0.9 0.75 0.3 1"/></material>
  <material name="mast"><color rgba="0.6 0.6 0.65 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.2"/>
      <mass value="200.0"/>
      <inertia ixx="19.33" ixy="0" ixz="0" iyy="19.33" iyz="0" izz="33.33"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2"/>
      <geometry><box size="1.0 1.0 0.4"/></geometry>
      <material name="body"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.2"/>
      <geometry><box size="1.0 1.0 0.4"/></geometry>
    </collision>
  </link>
  <link name="antenna">
    <inertial>
      <origin xyz="0 0 -0.3"/>
      <mass value="0.5"/>
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.3"/>
      <geometry><cylinder radius="0.015" length="0.6"/></geometry>
      <material name="mast"/>
    </visual>
  </link>
  <joint name="antenna_joint" type="fixed">
    <parent link="base_link"/>
    <child link="antenna"/>
    <origin xyz="0.3 0.3 1.0"/>
  </joint>
</robot>
