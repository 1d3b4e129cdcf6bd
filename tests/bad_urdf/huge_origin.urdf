<?xml version="1.0"?>
<!-- The 6R arm of unicycle_castor_6r.ron as URDF; written by tools/gen_urdf_6r.py. -->
<robot name="arm_6r">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="link_j1"/>
    <origin xyz="0 0 0.20000000000000001" rpy="0 -0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" velocity="1.2" effort="80.0"/>
  </joint>
  <link name="link_j1">
    <inertial>
      <origin xyz="0.0 0.0 -0.05" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="link_j1"/>
    <child link="link_j2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 -0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.2" upper="2.2" velocity="1.2" effort="80.0"/>
  </joint>
  <link name="link_j2">
    <inertial>
      <origin xyz="0.2 0.0 0.0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.06"/>
    </inertial>
  </link>
  <joint name="j3" type="revolute">
    <parent link="link_j2"/>
    <child link="link_j3"/>
    <origin xyz="1e308 0 0" rpy="0 -0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" velocity="1.5" effort="50.0"/>
  </joint>
  <link name="link_j3">
    <inertial>
      <origin xyz="0.02 0.0 0.15" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="j4" type="revolute">
    <parent link="link_j3"/>
    <child link="link_j4"/>
    <origin xyz="0.050000000000000003 0.34999999999999998 2.143131898507868e-17" rpy="-1.5707963267948966 -0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" velocity="2.0" effort="20.0"/>
  </joint>
  <link name="link_j4">
    <inertial>
      <origin xyz="0.0 0.0 -0.05" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="j5" type="revolute">
    <parent link="link_j4"/>
    <child link="link_j5"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 -0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.0" velocity="2.0" effort="15.0"/>
  </joint>
  <link name="link_j5">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="j6" type="revolute">
    <parent link="link_j5"/>
    <child link="link_j6"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 -0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" velocity="3.0" effort="10.0"/>
  </joint>
  <link name="link_j6">
    <inertial>
      <origin xyz="0.0 0.0 0.03" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="tool_mount" type="fixed">
    <parent link="link_j6"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>
</robot>
