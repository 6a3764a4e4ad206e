<?xml version="1.0"?>
<!-- robot-can-imagine home-service robot: differential drive, two casters, a tray,
     a camera on a mast 0.9 m up, tilted 33 degrees down, and a low 2D lidar that cuts fruit on
     the floor. The camera sits above table height so that it sees fruit on a table, and its
     lower edge (65 degrees down) still holds a floor fruit with the lidar 0.4 m from it.
     Units: metres, kilograms, radians. Frames follow REP 103 (x forward, y left, z up). -->
<robot name="rci_robot">
  <material name="body"><color rgba="0.92 0.92 0.95 1"/></material>
  <material name="dark"><color rgba="0.12 0.12 0.14 1"/></material>
  <material name="accent"><color rgba="0.1 0.45 0.8 1"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.09"/>
      <mass value="6.0"/>
      <inertia ixx="0.05" iyy="0.05" izz="0.09" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1"/>
      <geometry><cylinder radius="0.18" length="0.1"/></geometry>
      <material name="body"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1"/>
      <geometry><cylinder radius="0.18" length="0.1"/></geometry>
    </collision>
  </link>

  <link name="left_wheel">
    <inertial><mass value="0.3"/><inertia ixx="0.0002" iyy="0.0003" izz="0.0002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.04" length="0.03"/></geometry><material name="dark"/></visual>
    <collision><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.04" length="0.03"/></geometry></collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/><child link="left_wheel"/>
    <origin xyz="0 0.16 0.04"/><axis xyz="0 1 0"/>
  </joint>

  <link name="right_wheel">
    <inertial><mass value="0.3"/><inertia ixx="0.0002" iyy="0.0003" izz="0.0002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.04" length="0.03"/></geometry><material name="dark"/></visual>
    <collision><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.04" length="0.03"/></geometry></collision>
  </link>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/><child link="right_wheel"/>
    <origin xyz="0 -0.16 0.04"/><axis xyz="0 1 0"/>
  </joint>

  <link name="front_caster">
    <contact><lateral_friction value="0.0"/><rolling_friction value="0.0"/><spinning_friction value="0.0"/></contact>
    <inertial><mass value="0.05"/><inertia ixx="0.00001" iyy="0.00001" izz="0.00001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><sphere radius="0.02"/></geometry><material name="dark"/></visual>
    <collision><geometry><sphere radius="0.02"/></geometry></collision>
  </link>
  <joint name="front_caster_joint" type="fixed">
    <parent link="base_link"/><child link="front_caster"/><origin xyz="0.13 0 0.02"/>
  </joint>

  <link name="rear_caster">
    <contact><lateral_friction value="0.0"/><rolling_friction value="0.0"/><spinning_friction value="0.0"/></contact>
    <inertial><mass value="0.05"/><inertia ixx="0.00001" iyy="0.00001" izz="0.00001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><sphere radius="0.02"/></geometry><material name="dark"/></visual>
    <collision><geometry><sphere radius="0.02"/></geometry></collision>
  </link>
  <joint name="rear_caster_joint" type="fixed">
    <parent link="base_link"/><child link="rear_caster"/><origin xyz="-0.13 0 0.02"/>
  </joint>

  <link name="tray">
    <inertial><mass value="0.2"/><inertia ixx="0.001" iyy="0.001" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="-0.04 0 0.0"/><geometry><box size="0.2 0.26 0.01"/></geometry><material name="accent"/></visual>
    <visual><origin xyz="-0.04 0.13 0.02"/><geometry><box size="0.2 0.01 0.04"/></geometry><material name="accent"/></visual>
    <visual><origin xyz="-0.04 -0.13 0.02"/><geometry><box size="0.2 0.01 0.04"/></geometry><material name="accent"/></visual>
  </link>
  <joint name="tray_joint" type="fixed">
    <parent link="base_link"/><child link="tray"/><origin xyz="0 0 0.155"/>
  </joint>

  <link name="mast">
    <inertial><mass value="0.3"/><inertia ixx="0.005" iyy="0.005" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><box size="0.03 0.03 0.75"/></geometry><material name="dark"/></visual>
  </link>
  <joint name="mast_joint" type="fixed">
    <parent link="base_link"/><child link="mast"/><origin xyz="0.11 0 0.525"/>
  </joint>

  <!-- Optical axis along +x, tilted 33 degrees down (positive pitch). -->
  <link name="camera_link">
    <inertial><mass value="0.05"/><inertia ixx="0.00001" iyy="0.00001" izz="0.00001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="-0.02 0 0"/><geometry><box size="0.03 0.08 0.03"/></geometry><material name="dark"/></visual>
  </link>
  <joint name="camera_joint" type="fixed">
    <parent link="base_link"/><child link="camera_link"/><origin xyz="0.13 0 0.9" rpy="0 0.5760 0"/>
  </joint>

  <!-- Lidar plane 2.5 cm above the floor, ahead of the wheels, so it cuts fruit on the floor. -->
  <link name="lidar_link">
    <inertial><mass value="0.05"/><inertia ixx="0.00001" iyy="0.00001" izz="0.00001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="-0.01 0 0.01"/><geometry><box size="0.02 0.05 0.02"/></geometry><material name="accent"/></visual>
  </link>
  <joint name="lidar_joint" type="fixed">
    <parent link="base_link"/><child link="lidar_link"/><origin xyz="0.17 0 0.025"/>
  </joint>
</robot>
