<?xml version="1.0"?>
<!-- The pusher tool on the iiwa flange: a rod and an 8 cm bar. The link "pusher" is the
     pusher frame P of docs/architecture.md: origin at the centre of the bar's bottom edge, z up when
     the tool points down (P is the flange frame turned by pi about x and moved down the
     rod), x the push direction, y along the bar. Visual geometry only: the bar's contact
     with the carrots is simulated by the PilePlant, from P's pose. -->
<robot name="pusher_tool">
  <material name="tool_dark"><color rgba="0.25 0.25 0.3 1"/></material>
  <link name="pusher_tool_base">
    <inertial><origin xyz="0 0 0.06" rpy="0 0 0"/><mass value="0.3"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0001"/></inertial>
    <visual><origin xyz="0 0 0.005" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.01"/></geometry><material name="tool_dark"/></visual>
    <visual><origin xyz="0 0 0.055" rpy="0 0 0"/><geometry><cylinder radius="0.012" length="0.09"/></geometry><material name="tool_dark"/></visual>
  </link>
  <link name="pusher">
    <inertial><origin xyz="0 0 0.025" rpy="0 0 0"/><mass value="0.1"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
    <visual><origin xyz="0 0 0.025" rpy="0 0 0"/><geometry><box size="0.006 0.08 0.05"/></geometry><material name="tool_dark"/></visual>
  </link>
  <joint name="pusher_frame" type="fixed"><parent link="pusher_tool_base"/><child link="pusher"/>
    <origin xyz="0 0 0.15" rpy="3.14159265358979 0 0"/></joint>
</robot>
