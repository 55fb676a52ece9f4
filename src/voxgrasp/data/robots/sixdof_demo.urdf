<?xml version="1.0"?>
<!-- A generic 6-DOF arm with a spherical wrist, described for voxgrasp's tests and as an example of
     "any other arm": shoulder 0.25 m high, upper arm 0.30 m, forearm 0.25 m, wrist to tool 0.15 m.
     Tool frame "tool": x axis along the approach (out of the gripper), origin between the pads. -->
<robot name="sixdof_demo">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/><link name="l5"/><link name="l6"/>
  <link name="tool"/>
  <joint name="j1_yaw" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.25"/><axis xyz="0 0 1"/><limit lower="-3.1" upper="3.1" velocity="2" effort="10"/></joint>
  <joint name="j2_shoulder" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.0" upper="2.0" velocity="2" effort="10"/></joint>
  <joint name="j3_elbow" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 0 0.30"/><axis xyz="0 1 0"/><limit lower="-2.6" upper="2.6" velocity="2" effort="10"/></joint>
  <joint name="j4_forearm_roll" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0 0 0.25"/><axis xyz="0 0 1"/><limit lower="-3.1" upper="3.1" velocity="2" effort="10"/></joint>
  <joint name="j5_wrist_pitch" type="revolute"><parent link="l4"/><child link="l5"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.2" upper="2.2" velocity="2" effort="10"/></joint>
  <joint name="j6_wrist_roll" type="revolute"><parent link="l5"/><child link="l6"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.1" upper="3.1" velocity="2" effort="10"/></joint>
  <joint name="tool_fixed" type="fixed"><parent link="l6"/><child link="tool"/>
    <origin xyz="0 0 0.15" rpy="0 -1.5707963267948966 0"/></joint>
</robot>
