<?xml version="1.0"?>
<!-- A 7-dof arm with a two-finger linkage gripper. Written by tools/gen_example_urdfs.py. -->
<robot name="mecanum_gripper_7dof">
  <material name="gripper_grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="pad_black"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0.0 0.0 0.03" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="arm_joint1" type="revolute">
    <parent link="base_link"/>
    <child link="arm_link1"/>
    <origin xyz="0.0 0.0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" velocity="1.5" effort="80"/>
  </joint>
  <link name="arm_link1">
    <inertial>
      <origin xyz="0.0 0.0 0.05" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="arm_joint2" type="revolute">
    <parent link="arm_link1"/>
    <child link="arm_link2"/>
    <origin xyz="0.0 0.0 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.7" upper="1.7" velocity="1.5" effort="80"/>
  </joint>
  <link name="arm_link2">
    <inertial>
      <origin xyz="0.0 0.0 0.05" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="arm_joint3" type="revolute">
    <parent link="arm_link2"/>
    <child link="arm_link3"/>
    <origin xyz="0.0 0.0 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" velocity="1.7" effort="50"/>
  </joint>
  <link name="arm_link3">
    <inertial>
      <origin xyz="0.0 0.0 0.05" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="arm_joint4" type="revolute">
    <parent link="arm_link3"/>
    <child link="arm_link4"/>
    <origin xyz="0.0 0.0 0.15" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.0" upper="-0.1" velocity="1.7" effort="50"/>
  </joint>
  <link name="arm_link4">
    <inertial>
      <origin xyz="0.0 0.0 0.05" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="arm_joint5" type="revolute">
    <parent link="arm_link4"/>
    <child link="arm_link5"/>
    <origin xyz="0.0 0.0 0.14" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" velocity="2.5" effort="20"/>
  </joint>
  <link name="arm_link5">
    <inertial>
      <origin xyz="0.0 0.0 0.05" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.006" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.003"/>
    </inertial>
  </link>
  <joint name="arm_joint6" type="revolute">
    <parent link="arm_link5"/>
    <child link="arm_link6"/>
    <origin xyz="0.0 0.0 0.14" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.1" upper="3.6" velocity="2.5" effort="20"/>
  </joint>
  <link name="arm_link6">
    <inertial>
      <origin xyz="0.0 0.0 0.05" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="arm_joint7" type="revolute">
    <parent link="arm_link6"/>
    <child link="arm_link7"/>
    <origin xyz="0.0 0.0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" velocity="2.5" effort="10"/>
  </joint>
  <link name="arm_link7">
    <inertial>
      <origin xyz="0.0 0.0 0.05" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="hand_joint" type="fixed">
    <parent link="arm_link7"/>
    <child link="hand"/>
    <origin xyz="0.0 0.0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="0.0 0.0 0.03" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0008"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.03" rpy="0 0 0"/>
      <geometry>
        <mesh filename="meshes/gripper_hand.stl"/>
      </geometry>
      <material name="gripper_grey"/>
    </visual>
  </link>
  <joint name="finger_joint" type="revolute">
    <parent link="hand"/>
    <child link="left_outer_knuckle"/>
    <origin xyz="0.0 0.03 0.06" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.8" velocity="2.0" effort="20.0"/>
  </joint>
  <link name="left_outer_knuckle">
    <inertial>
      <origin xyz="0.0 0.0 0.02" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2e-05" ixy="0" ixz="0" iyy="2e-05" iyz="0" izz="1e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.02" rpy="0 0 0"/>
      <geometry>
        <mesh filename="meshes/gripper_finger.stl"/>
      </geometry>
      <material name="gripper_grey"/>
    </visual>
  </link>
  <joint name="left_outer_finger_joint" type="fixed">
    <parent link="left_outer_knuckle"/>
    <child link="left_outer_finger"/>
    <origin xyz="0.0 0.0 0.04" rpy="0 0 0"/>
  </joint>
  <link name="left_outer_finger">
    <inertial>
      <origin xyz="0.0 0.0 0.01" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="5e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.01" rpy="0 0 0"/>
      <geometry>
        <mesh filename="meshes/gripper_finger.stl"/>
      </geometry>
      <material name="gripper_grey"/>
    </visual>
  </link>
  <joint name="left_inner_finger_joint" type="revolute">
    <parent link="left_outer_finger"/>
    <child link="left_inner_finger"/>
    <origin xyz="0.0 0.0 0.02" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.0" velocity="2.0" effort="20.0"/>
    <mimic joint="finger_joint" multiplier="-1.0" offset="0.0"/>
  </joint>
  <link name="left_inner_finger">
    <inertial>
      <origin xyz="0.0 0.0 0.015" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="5e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.015" rpy="0 0 0"/>
      <geometry>
        <mesh filename="meshes/gripper_finger.stl"/>
      </geometry>
      <material name="gripper_grey"/>
    </visual>
  </link>
  <joint name="left_pad_joint" type="fixed">
    <parent link="left_inner_finger"/>
    <child link="left_pad"/>
    <origin xyz="0.0 -0.005 0.03" rpy="0 0 0"/>
  </joint>
  <link name="left_pad">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="meshes/gripper_pad.stl"/>
      </geometry>
      <material name="pad_black"/>
    </visual>
  </link>
  <joint name="right_outer_knuckle_joint" type="revolute">
    <parent link="hand"/>
    <child link="right_outer_knuckle"/>
    <origin xyz="0.0 -0.03 0.06" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0.0" upper="0.8" velocity="2.0" effort="20.0"/>
    <mimic joint="finger_joint" multiplier="1.0" offset="0.0"/>
  </joint>
  <link name="right_outer_knuckle">
    <inertial>
      <origin xyz="0.0 0.0 0.02" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2e-05" ixy="0" ixz="0" iyy="2e-05" iyz="0" izz="1e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.02" rpy="0 0 0"/>
      <geometry>
        <mesh filename="meshes/gripper_finger.stl"/>
      </geometry>
      <material name="gripper_grey"/>
    </visual>
  </link>
  <joint name="right_outer_finger_joint" type="fixed">
    <parent link="right_outer_knuckle"/>
    <child link="right_outer_finger"/>
    <origin xyz="0.0 0.0 0.04" rpy="0 0 0"/>
  </joint>
  <link name="right_outer_finger">
    <inertial>
      <origin xyz="0.0 0.0 0.01" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="5e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.01" rpy="0 0 0"/>
      <geometry>
        <mesh filename="meshes/gripper_finger.stl"/>
      </geometry>
      <material name="gripper_grey"/>
    </visual>
  </link>
  <joint name="right_inner_finger_joint" type="revolute">
    <parent link="right_outer_finger"/>
    <child link="right_inner_finger"/>
    <origin xyz="0.0 0.0 0.02" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.8" upper="0.0" velocity="2.0" effort="20.0"/>
    <mimic joint="finger_joint" multiplier="-1.0" offset="0.0"/>
  </joint>
  <link name="right_inner_finger">
    <inertial>
      <origin xyz="0.0 0.0 0.015" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="5e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.015" rpy="0 0 0"/>
      <geometry>
        <mesh filename="meshes/gripper_finger.stl"/>
      </geometry>
      <material name="gripper_grey"/>
    </visual>
  </link>
  <joint name="right_pad_joint" type="fixed">
    <parent link="right_inner_finger"/>
    <child link="right_pad"/>
    <origin xyz="0.0 0.005 0.03" rpy="0 0 0"/>
  </joint>
  <link name="right_pad">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="meshes/gripper_pad.stl"/>
      </geometry>
      <material name="pad_black"/>
    </visual>
  </link>
</robot>
