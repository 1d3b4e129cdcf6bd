<?xml version="1.0"?>
<robot name="arm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="length" value="0.4"/>
  <xacro:macro name="segment" params="name parent">
    <link name="${name}"/>
  </xacro:macro>
  <link name="base"/>
  <xacro:segment name="tool0" parent="base"/>
</robot>
