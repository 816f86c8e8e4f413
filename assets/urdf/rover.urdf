<?xml version="1.0"?>
<!--
  marsbullet differential-drive rover: two driven wheels and a rear ball caster.
  Primitive collision shapes only (box, cylinders, sphere: cheaper to collide than meshes).
  Base frame = wheel axle centre, 0.10 m above flat ground at rest.
  Wheel radius 0.10 m, track 0.45 m (between Sojourner and MER); mass 21.8 kg (the sum of the link masses).
  Inertias are solid-body formulas for the collision primitives:
    box  Ixx = m(b^2+c^2)/12 ...; cylinder about its axis m r^2/2, across m(3r^2+l^2)/12;
    sphere 2 m r^2 / 5.
  field_mill and antenna are sensor frames without collision: mill 0.80 m, antenna 0.50 m
  above flat ground (antenna height ~0.5 m).
  Joint and link names are the interface: the controller finds wheels by "left"/"right" and
  "wheel" in the joint name, sensors by the link names field_mill and antenna.
-->
<robot name="marsbullet_rover">
  <material name="body"><color rgba="0.85 0.85 0.80 1"/></material>
  <material name="tyre"><color rgba="0.15 0.15 0.15 1"/></material>
  <material name="mast"><color rgba="0.6 0.6 0.65 1"/></material>

  <link name="base_link">
    <!-- chassis 0.50 x 0.30 x 0.12 m, 18 kg, its box centred 8 cm behind the axle; its
         underside is level with the axle. The load (batteries) sits towards the caster: the
         chassis' centre of mass is 12 cm behind the axle, which puts the rover's centre of mass
         at the incentre of the wheel-wheel-caster support triangle, so it tips at ~35 deg in
         every direction (with the mass centred in the box it tipped nose-down at 26 deg;
         docs/physics.md, "Stability"). -->
    <inertial>
      <origin xyz="-0.1206 0 0.06"/>
      <mass value="18.0"/>
      <inertia ixx="0.1566" ixy="0" ixz="0" iyy="0.3966" iyz="0" izz="0.51"/>
    </inertial>
    <visual>
      <origin xyz="-0.08 0 0.06"/>
      <geometry><box size="0.50 0.30 0.12"/></geometry>
      <material name="body"/>
    </visual>
    <collision>
      <origin xyz="-0.08 0 0.06"/>
      <geometry><box size="0.50 0.30 0.12"/></geometry>
    </collision>
  </link>

  <link name="left_wheel">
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
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="left_wheel"/>
    <origin xyz="0 0.225 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="8.0" velocity="10.0"/>
  </joint>

  <link name="right_wheel">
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
  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="right_wheel"/>
    <origin xyz="0 -0.225 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="8.0" velocity="10.0"/>
  </joint>

  <!-- ball caster as a low-friction sphere: friction 0.10 stands in for a ball caster's
       rolling resistance (a frictionless one let the parked rover creep on the solver noise) -->
  <link name="caster">
    <contact><lateral_friction value="0.10"/><rolling_friction value="0.0"/></contact>
    <inertial>
      <mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
    <visual><geometry><sphere radius="0.05"/></geometry><material name="mast"/></visual>
    <collision><geometry><sphere radius="0.05"/></geometry></collision>
  </link>
  <joint name="caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="caster"/>
    <origin xyz="-0.28 0 -0.05"/>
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
