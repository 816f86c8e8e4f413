<?xml version="1.0"?>
<!--
  marsbullet 4-wheel skid-steer rover (variant of rover.urdf, same controller interface).
  Primitive collision shapes only; base frame = axle plane centre, 0.10 m above flat ground.
  Wheel radius 0.10 m, track 0.45 m, wheelbase 0.35 m; mass 24.3 kg. Skid steering turns by
  scrubbing the tyres sideways, so it needs more torque to turn than rover.urdf and its
  effective track is wider than the geometric one (the waypoint follower closes the loop).
  Sensor frames as in rover.urdf: field_mill 0.80 m, antenna 0.50 m above flat ground.
-->
<robot name="marsbullet_rover4">
  <material name="body"><color rgba="0.85 0.80 0.70 1"/></material>
  <material name="tyre"><color rgba="0.15 0.15 0.15 1"/></material>
  <material name="mast"><color rgba="0.6 0.6 0.65 1"/></material>

  <link name="base_link">
    <!-- chassis 0.50 x 0.30 x 0.12 m, 18 kg, centred over the axles -->
    <inertial>
      <origin xyz="0 0 0.06"/>
      <mass value="18.0"/>
      <inertia ixx="0.1566" ixy="0" ixz="0" iyy="0.3966" iyz="0" izz="0.51"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06"/>
      <geometry><box size="0.50 0.30 0.12"/></geometry>
      <material name="body"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.06"/>
      <geometry><box size="0.50 0.30 0.12"/></geometry>
    </collision>
  </link>

  <link name="front_left_wheel">
    <contact><lateral_friction value="0.7"/></contact>
    <inertial>
      <mass value="1.5"/>
      <inertia ixx="0.0042" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0042"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.10" length="0.06"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.10" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="front_left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="front_left_wheel"/>
    <origin xyz="0.175 0.225 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="8.0" velocity="10.0"/>
  </joint>

  <link name="rear_left_wheel">
    <contact><lateral_friction value="0.7"/></contact>
    <inertial>
      <mass value="1.5"/>
      <inertia ixx="0.0042" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0042"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.10" length="0.06"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.10" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="rear_left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="rear_left_wheel"/>
    <origin xyz="-0.175 0.225 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="8.0" velocity="10.0"/>
  </joint>

  <link name="front_right_wheel">
    <contact><lateral_friction value="0.7"/></contact>
    <inertial>
      <mass value="1.5"/>
      <inertia ixx="0.0042" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0042"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.10" length="0.06"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.10" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="front_right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="front_right_wheel"/>
    <origin xyz="0.175 -0.225 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="8.0" velocity="10.0"/>
  </joint>

  <link name="rear_right_wheel">
    <contact><lateral_friction value="0.7"/></contact>
    <inertial>
      <mass value="1.5"/>
      <inertia ixx="0.0042" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0042"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.10" length="0.06"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.10" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="rear_right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="rear_right_wheel"/>
    <origin xyz="-0.175 -0.225 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="8.0" velocity="10.0"/>
  </joint>

  <!-- sensor mast: visual only, so it adds no contacts -->
  <link name="field_mill">
    <inertial>
      <origin xyz="0 0 -0.29"/>
      <mass value="0.2"/>
      <inertia ixx="0.0056" ixy="0" ixz="0" iyy="0.0056" iyz="0" izz="0.00001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.29"/>
      <geometry><cylinder radius="0.01" length="0.58"/></geometry>
      <material name="mast"/>
    </visual>
    <visual>
      <geometry><cylinder radius="0.04" length="0.03"/></geometry>
      <material name="body"/>
    </visual>
  </link>
  <joint name="field_mill_joint" type="fixed">
    <parent link="base_link"/>
    <child link="field_mill"/>
    <origin xyz="-0.25 0 0.70"/>
  </joint>

  <link name="antenna">
    <inertial>
      <origin xyz="0 0 -0.14"/>
      <mass value="0.1"/>
      <inertia ixx="0.0007" ixy="0" ixz="0" iyy="0.0007" iyz="0" izz="0.00001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.14"/>
      <geometry><cylinder radius="0.006" length="0.28"/></geometry>
      <material name="tyre"/>
    </visual>
  </link>
  <joint name="antenna_joint" type="fixed">
    <parent link="base_link"/>
    <child link="antenna"/>
    <origin xyz="0.05 0.10 0.40"/>
  </joint>
</robot>
