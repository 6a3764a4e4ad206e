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
  <!-- The arm: a yaw joint on the mast, shoulder, elbow and wrist pitch joints, and a suction
       cup whose face is the link suction_tip. Every link points along its x at zero angle;
       positive pitch turns x down. Stowed, it folds back over the tray, behind and below the
       camera's view and inside the base's footprint. -->
  <link name="arm_yaw_link">
    <inertial><mass value="0.15"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><cylinder radius="0.03" length="0.05"/></geometry><material name="dark"/></visual>
  </link>
  <joint name="arm_yaw_joint" type="revolute">
    <parent link="base_link"/><child link="arm_yaw_link"/>
    <origin xyz="0.14 0 0.5"/><axis xyz="0 0 1"/>
    <limit lower="-1.3" upper="1.3" effort="20" velocity="1.5"/>
  </joint>

  <link name="upper_arm">
    <inertial><origin xyz="0.16 0 0"/><mass value="0.25"/><inertia ixx="0.0001" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.16 0 0"/><geometry><box size="0.32 0.035 0.035"/></geometry><material name="accent"/></visual>
    <collision><origin xyz="0.16 0 0"/><geometry><box size="0.3 0.03 0.03"/></geometry></collision>
  </link>
  <joint name="shoulder_joint" type="revolute">
    <parent link="arm_yaw_link"/><child link="upper_arm"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="1.75" effort="30" velocity="1.5"/>
  </joint>

  <link name="forearm">
    <inertial><origin xyz="0.16 0 0"/><mass value="0.2"/><inertia ixx="0.0001" iyy="0.0017" izz="0.0017" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.16 0 0"/><geometry><box size="0.32 0.03 0.03"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0.16 0 0"/><geometry><box size="0.28 0.025 0.025"/></geometry></collision>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.32 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="20" velocity="1.5"/>
  </joint>

  <link name="wrist_link">
    <inertial><origin xyz="0.03 0 0"/><mass value="0.08"/><inertia ixx="0.00002" iyy="0.00003" izz="0.00003" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.03 0 0"/><geometry><box size="0.06 0.03 0.03"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.03 0 0"/><geometry><box size="0.05 0.025 0.025"/></geometry></collision>
  </link>
  <joint name="wrist_joint" type="revolute">
    <parent link="forearm"/><child link="wrist_link"/>
    <origin xyz="0.32 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="10" velocity="2.0"/>
  </joint>

  <!-- The cup: 2 cm long, 1.8 cm radius, its axis along x; what it touches it may hold. -->
  <link name="suction_cup">
    <inertial><mass value="0.02"/><inertia ixx="0.000005" iyy="0.000005" izz="0.000005" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.01 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.018" length="0.02"/></geometry><material name="accent"/></visual>
    <collision><origin xyz="0.01 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.018" length="0.02"/></geometry></collision>
  </link>
  <joint name="suction_cup_joint" type="fixed">
    <parent link="wrist_link"/><child link="suction_cup"/><origin xyz="0.06 0 0"/>
  </joint>

  <link name="suction_tip">
    <inertial><mass value="0.001"/><inertia ixx="0.0000001" iyy="0.0000001" izz="0.0000001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="suction_tip_joint" type="fixed">
    <parent link="suction_cup"/><child link="suction_tip"/><origin xyz="0.02 0 0"/>
  </joint>
</robot>
