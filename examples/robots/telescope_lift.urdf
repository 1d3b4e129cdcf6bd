<?xml version="1.0"?>
<!-- A lift and a telescoping arm of four mimic segments. Written by tools/gen_example_urdfs.py. -->
<robot name="telescope_lift">
  <link name="base_link">
    <inertial>
      <origin xyz="0.0 0.0 0.05" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.08"/>
    </inertial>
  </link>
  <joint name="joint_mast" type="fixed">
    <parent link="base_link"/>
    <child link="link_mast"/>
    <origin xyz="-0.07 0.13 0.03" rpy="0 0 0"/>
  </joint>
  <link name="link_mast">
    <inertial>
      <origin xyz="0.0 0.0 0.55" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.18" ixy="0" ixz="0" iyy="0.18" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="joint_lift" type="prismatic">
    <parent link="link_mast"/>
    <child link="link_lift"/>
    <origin xyz="0.0 0.0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="1.1" velocity="0.3" effort="100.0"/>
  </joint>
  <link name="link_lift">
    <inertial>
      <origin xyz="0.02 -0.05 0.0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="joint_arm_l3" type="prismatic">
    <parent link="link_lift"/>
    <child link="link_arm_l3"/>
    <origin xyz="0.0 -0.24 0.0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.13" velocity="0.3" effort="100.0"/>
  </joint>
  <link name="link_arm_l3">
    <inertial>
      <origin xyz="0.0 0.1 0.0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="joint_arm_l2" type="prismatic">
    <parent link="link_arm_l3"/>
    <child link="link_arm_l2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.13" velocity="0.3" effort="100.0"/>
    <mimic joint="joint_arm_l3" multiplier="1.0" offset="0.0"/>
  </joint>
  <link name="link_arm_l2">
    <inertial>
      <origin xyz="0.0 0.1 0.0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="joint_arm_l1" type="prismatic">
    <parent link="link_arm_l2"/>
    <child link="link_arm_l1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.13" velocity="0.3" effort="100.0"/>
    <mimic joint="joint_arm_l3" multiplier="1.0" offset="0.0"/>
  </joint>
  <link name="link_arm_l1">
    <inertial>
      <origin xyz="0.0 0.1 0.0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="joint_arm_l0" type="prismatic">
    <parent link="link_arm_l1"/>
    <child link="link_arm_l0"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.13" velocity="0.3" effort="100.0"/>
    <mimic joint="joint_arm_l3" multiplier="1.0" offset="0.0"/>
  </joint>
  <link name="link_arm_l0">
    <inertial>
      <origin xyz="0.0 0.1 0.0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="joint_wrist_yaw" type="revolute">
    <parent link="link_arm_l0"/>
    <child link="link_wrist_yaw"/>
    <origin xyz="0.0 -0.05 -0.02" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.75" upper="4.0" velocity="1.5" effort="10.0"/>
  </joint>
  <link name="link_wrist_yaw">
    <inertial>
      <origin xyz="0.0 0.0 -0.03" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="5e-05" ixy="0" ixz="0" iyy="5e-05" iyz="0" izz="5e-05"/>
    </inertial>
  </link>
  <joint name="joint_gripper" type="fixed">
    <parent link="link_wrist_yaw"/>
    <child link="link_gripper"/>
    <origin xyz="0.0 0.0 -0.06" rpy="0 0 0"/>
  </joint>
  <link name="link_gripper">
    <inertial>
      <origin xyz="0.0 -0.05 0.0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <joint name="joint_grasp_center" type="fixed">
    <parent link="link_gripper"/>
    <child link="link_grasp_center"/>
    <origin xyz="0.0 -0.15 -0.03" rpy="0 0 0"/>
  </joint>
  <link name="link_grasp_center"/>
  <joint name="joint_head_pan" type="revolute">
    <parent link="link_mast"/>
    <child link="link_head_pan"/>
    <origin xyz="0.0 0.0 1.3" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.0" upper="1.7" velocity="1.0" effort="5.0"/>
  </joint>
  <link name="link_head_pan">
    <inertial>
      <origin xyz="0.0 0.0 0.02" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/>
    </inertial>
  </link>
  <joint name="joint_head_tilt" type="revolute">
    <parent link="link_head_pan"/>
    <child link="link_head_tilt"/>
    <origin xyz="0.0 0.0 0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="0.8" velocity="1.0" effort="5.0"/>
  </joint>
  <link name="link_head_tilt">
    <inertial>
      <origin xyz="0.02 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
</robot>
