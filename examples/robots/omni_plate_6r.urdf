<?xml version="1.0"?>
<!-- A 6R arm on a mounting plate, with a lidar bracket. Written by tools/gen_example_urdfs.py. -->
<robot name="omni_plate_6r">
  <link name="base_link">
    <inertial>
      <origin xyz="0.0 0.0 0.04" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.08" ixy="0" ixz="0" iyy="0.08" iyz="0" izz="0.15"/>
    </inertial>
  </link>
  <joint name="plate_joint" type="fixed">
    <parent link="base_link"/>
    <child link="mount_plate"/>
    <origin xyz="0.1 0.0 0.12" rpy="0 0 0"/>
  </joint>
  <link name="mount_plate">
    <inertial>
      <origin xyz="0.0 0.0 0.005" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <joint name="bracket_joint" type="fixed">
    <parent link="base_link"/>
    <child link="lidar_bracket"/>
    <origin xyz="-0.15 0.0 0.15" rpy="0 0 0"/>
  </joint>
  <link name="lidar_bracket">
    <inertial>
      <origin xyz="0.0 0.0 0.04" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0002"/>
    </inertial>
  </link>
  <joint name="lidar_joint" type="fixed">
    <parent link="lidar_bracket"/>
    <child link="lidar"/>
    <origin xyz="0.0 0.0 0.09" rpy="0 0 0"/>
  </joint>
  <link name="lidar">
    <inertial>
      <origin xyz="0.0 0.0 0.02" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0008" iyz="0" izz="0.0008"/>
    </inertial>
  </link>
  <joint name="arm_base_joint" type="fixed">
    <parent link="mount_plate"/>
    <child link="arm_base"/>
    <origin xyz="0.0 0.0 0.01" rpy="0 0 0"/>
  </joint>
  <link name="arm_base">
    <inertial>
      <origin xyz="0.0 0.0 0.03" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="arm_base"/>
    <child link="shoulder_pan_link"/>
    <origin xyz="0.0 0.0 0.09" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" velocity="2.0" effort="150"/>
  </joint>
  <link name="shoulder_pan_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="3.7"/>
      <inertia ixx="0.037000000000000005" ixy="0" ixz="0" iyy="0.037000000000000005" iyz="0" izz="0.018500000000000003"/>
    </inertial>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_pan_link"/>
    <child link="shoulder_lift_link"/>
    <origin xyz="0.0 0.13 0.0" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1" upper="3.1" velocity="2.0" effort="150"/>
  </joint>
  <link name="shoulder_lift_link">
    <inertial>
      <origin xyz="0.0 0.0 0.21" rpy="0 0 0"/>
      <mass value="8.4"/>
      <inertia ixx="0.084" ixy="0" ixz="0" iyy="0.084" iyz="0" izz="0.042"/>
    </inertial>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="shoulder_lift_link"/>
    <child link="elbow_link"/>
    <origin xyz="0.0 -0.12 0.42" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" velocity="3.0" effort="150"/>
  </joint>
  <link name="elbow_link">
    <inertial>
      <origin xyz="0.0 0.0 0.19" rpy="0 0 0"/>
      <mass value="2.3"/>
      <inertia ixx="0.023" ixy="0" ixz="0" iyy="0.023" iyz="0" izz="0.0115"/>
    </inertial>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="elbow_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="0.0 0.0 0.39" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1" upper="3.1" velocity="3.0" effort="28"/>
  </joint>
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0.0 0.09 0.0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.012" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.006"/>
    </inertial>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0.0 0.09 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" velocity="3.0" effort="28"/>
  </joint>
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0.0 0.0 0.09" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.012" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.006"/>
    </inertial>
  </link>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0.0 0.0 0.09" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1" upper="3.1" velocity="3.0" effort="28"/>
  </joint>
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0.0 0.06 0.0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0.0 0.08 0.0" rpy="-1.5707963267948966 0 0"/>
  </joint>
  <link name="tool0">
    <inertial>
      <origin xyz="0.0 0.0 0.02" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0002"/>
    </inertial>
  </link>
</robot>
