<?xml version="1.0"?>
<robot name="virtual">
  <link name="world"/>
  <joint name="odom" type="planar">
    <parent link="world"/>
    <child link="base"/>
  </joint>
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="link_j1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" velocity="1.2" effort="80.0"/>
  </joint>
  <link name="link_j1">
    <inertial>
      <mass value="3.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/>
    </inertial>
  </link>
</robot>
