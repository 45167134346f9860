<?xml version="1.0"?>
<!-- KUKA LBR iiwa 14 R820 with primitive geometry, written for pile_drake.
     Kinematics, limits and inertias: the values of the public iiwa14 descriptions and of
     the manufacturer's data sheet (docs/arm.md). Visual geometry only (illustration and perception
     roles in Drake): the arm never touches the pile, and the pile is pymunk's. -->
<robot name="iiwa14">
  <material name="grey"><color rgba="0.72 0.72 0.74 1"/></material>
  <material name="orange"><color rgba="0.96 0.42 0.0 1"/></material>
  <material name="dark"><color rgba="0.3 0.3 0.32 1"/></material>
  <link name="iiwa_link_0">
    <inertial><origin xyz="-0.1 0 0.07" rpy="0 0 0"/><mass value="5.0"/><inertia ixx="0.05" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.03"/></inertial>
    <visual><origin xyz="0 0 0.0785" rpy="0 0 0"/><geometry><cylinder radius="0.11" length="0.157"/></geometry><material name="grey"/></visual>
  </link>
  <link name="iiwa_link_1">
    <inertial><origin xyz="0 -0.03 0.12" rpy="0 0 0"/><mass value="5.76"/><inertia ixx="0.033" ixy="0" ixz="0" iyy="0.0333" iyz="0" izz="0.0123"/></inertial>
    <visual><origin xyz="0 0 0.09" rpy="0 0 0"/><geometry><cylinder radius="0.085" length="0.18"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0.2025" rpy="0 0 0"/><geometry><sphere radius="0.095"/></geometry><material name="grey"/></visual>
  </link>
  <link name="iiwa_link_2">
    <inertial><origin xyz="0.0003 0.059 0.042" rpy="0 0 0"/><mass value="6.35"/><inertia ixx="0.0305" ixy="0" ixz="0" iyy="0.011" iyz="0" izz="0.0304"/></inertial>
    <visual><origin xyz="0 0.11 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.085" length="0.19"/></geometry><material name="orange"/></visual>
  </link>
  <link name="iiwa_link_3">
    <inertial><origin xyz="0 0.03 0.13" rpy="0 0 0"/><mass value="3.5"/><inertia ixx="0.025" ixy="0" ixz="0" iyy="0.0238" iyz="0" izz="0.0076"/></inertial>
    <visual><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.2"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0.2155" rpy="0 0 0"/><geometry><sphere radius="0.085"/></geometry><material name="grey"/></visual>
  </link>
  <link name="iiwa_link_4">
    <inertial><origin xyz="0 0.067 0.034" rpy="0 0 0"/><mass value="3.5"/><inertia ixx="0.017" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.0164"/></inertial>
    <visual><origin xyz="0 0.1 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.075" length="0.17"/></geometry><material name="orange"/></visual>
  </link>
  <link name="iiwa_link_5">
    <inertial><origin xyz="0.0001 0.021 0.076" rpy="0 0 0"/><mass value="3.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.0087" iyz="0" izz="0.00449"/></inertial>
    <visual><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.2"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0.2155" rpy="0 0 0"/><geometry><sphere radius="0.075"/></geometry><material name="grey"/></visual>
  </link>
  <link name="iiwa_link_6">
    <inertial><origin xyz="0 0.0006 0.0004" rpy="0 0 0"/><mass value="1.8"/><inertia ixx="0.0049" ixy="0" ixz="0" iyy="0.0047" iyz="0" izz="0.0036"/></inertial>
    <visual><origin xyz="0 0.03 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.07" length="0.1"/></geometry><material name="orange"/></visual>
  </link>
  <link name="iiwa_link_7">
    <inertial><origin xyz="0 0 0.02" rpy="0 0 0"/><mass value="1.2"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><origin xyz="0 0 0.0225" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.045"/></geometry><material name="dark"/></visual>
  </link>
  <link name="iiwa_link_ee"/>
  <joint name="iiwa_joint_1" type="revolute"><parent link="iiwa_link_0"/><child link="iiwa_link_1"/><origin xyz="0 0 0.1575" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.96706" upper="2.96706" velocity="1.48353" effort="320"/><dynamics damping="0.5"/></joint>
  <transmission name="iiwa_joint_1_tran"><type>transmission_interface/SimpleTransmission</type><joint name="iiwa_joint_1"><hardwareInterface>PositionJointInterface</hardwareInterface></joint><actuator name="iiwa_joint_1_motor"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>
  <joint name="iiwa_joint_2" type="revolute"><parent link="iiwa_link_1"/><child link="iiwa_link_2"/><origin xyz="0 0 0.2025" rpy="1.5707963267948966 0 3.141592653589793"/><axis xyz="0 0 1"/><limit lower="-2.0944" upper="2.0944" velocity="1.48353" effort="320"/><dynamics damping="0.5"/></joint>
  <transmission name="iiwa_joint_2_tran"><type>transmission_interface/SimpleTransmission</type><joint name="iiwa_joint_2"><hardwareInterface>PositionJointInterface</hardwareInterface></joint><actuator name="iiwa_joint_2_motor"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>
  <joint name="iiwa_joint_3" type="revolute"><parent link="iiwa_link_2"/><child link="iiwa_link_3"/><origin xyz="0 0.2045 0" rpy="1.5707963267948966 0 3.141592653589793"/><axis xyz="0 0 1"/><limit lower="-2.96706" upper="2.96706" velocity="1.74533" effort="176"/><dynamics damping="0.5"/></joint>
  <transmission name="iiwa_joint_3_tran"><type>transmission_interface/SimpleTransmission</type><joint name="iiwa_joint_3"><hardwareInterface>PositionJointInterface</hardwareInterface></joint><actuator name="iiwa_joint_3_motor"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>
  <joint name="iiwa_joint_4" type="revolute"><parent link="iiwa_link_3"/><child link="iiwa_link_4"/><origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-2.0944" upper="2.0944" velocity="1.309" effort="176"/><dynamics damping="0.5"/></joint>
  <transmission name="iiwa_joint_4_tran"><type>transmission_interface/SimpleTransmission</type><joint name="iiwa_joint_4"><hardwareInterface>PositionJointInterface</hardwareInterface></joint><actuator name="iiwa_joint_4_motor"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>
  <joint name="iiwa_joint_5" type="revolute"><parent link="iiwa_link_4"/><child link="iiwa_link_5"/><origin xyz="0 0.1845 0" rpy="-1.5707963267948966 3.141592653589793 0"/><axis xyz="0 0 1"/><limit lower="-2.96706" upper="2.96706" velocity="2.26893" effort="110"/><dynamics damping="0.5"/></joint>
  <transmission name="iiwa_joint_5_tran"><type>transmission_interface/SimpleTransmission</type><joint name="iiwa_joint_5"><hardwareInterface>PositionJointInterface</hardwareInterface></joint><actuator name="iiwa_joint_5_motor"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>
  <joint name="iiwa_joint_6" type="revolute"><parent link="iiwa_link_5"/><child link="iiwa_link_6"/><origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-2.0944" upper="2.0944" velocity="2.35619" effort="40"/><dynamics damping="0.5"/></joint>
  <transmission name="iiwa_joint_6_tran"><type>transmission_interface/SimpleTransmission</type><joint name="iiwa_joint_6"><hardwareInterface>PositionJointInterface</hardwareInterface></joint><actuator name="iiwa_joint_6_motor"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>
  <joint name="iiwa_joint_7" type="revolute"><parent link="iiwa_link_6"/><child link="iiwa_link_7"/><origin xyz="0 0.081 0" rpy="-1.5707963267948966 3.141592653589793 0"/><axis xyz="0 0 1"/><limit lower="-3.05433" upper="3.05433" velocity="2.35619" effort="40"/><dynamics damping="0.5"/></joint>
  <transmission name="iiwa_joint_7_tran"><type>transmission_interface/SimpleTransmission</type><joint name="iiwa_joint_7"><hardwareInterface>PositionJointInterface</hardwareInterface></joint><actuator name="iiwa_joint_7_motor"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>
  <joint name="iiwa_joint_ee" type="fixed"><parent link="iiwa_link_7"/><child link="iiwa_link_ee"/><origin xyz="0 0 0.045" rpy="0 0 0"/></joint>
</robot>
