<?xml version="1.0"?>
<!-- Katana 6M180 (KatanaII HD-6M), 5 revolute joints, written for voxgrasp from the public facts
     (Neuronics Katana manual values as carried by katana_description / KNI; see docs/robot.md).
     Every joint turns about its local z axis; metres, radians.  Tool frame "katana_tool" at the gripper:
     its z axis is the approach direction of the jaw (pointing out of the gripper). -->
<robot name="katana_6m180">
  <link name="katana_base_link"/>
  <link name="katana_motor1_link"/>
  <link name="katana_motor2_link"/>
  <link name="katana_motor3_link"/>
  <link name="katana_motor4_link"/>
  <link name="katana_motor5_link"/>
  <link name="katana_tool"/>

  <joint name="katana_motor1_pan" type="revolute">
    <parent link="katana_base_link"/><child link="katana_motor1_link"/>
    <origin xyz="0 0 0.2015" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.025528" upper="2.891097" velocity="2.208932" effort="10"/>
  </joint>
  <joint name="katana_motor2_lift" type="revolute">
    <parent link="katana_motor1_link"/><child link="katana_motor2_link"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.135228" upper="2.168572" velocity="1.190799" effort="10"/>
  </joint>
  <joint name="katana_motor3_lift" type="revolute">
    <parent link="katana_motor2_link"/><child link="katana_motor3_link"/>
    <origin xyz="0.19 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.221804" upper="2.054223" velocity="1.190799" effort="10"/>
  </joint>
  <joint name="katana_motor4_lift" type="revolute">
    <parent link="katana_motor3_link"/><child link="katana_motor4_link"/>
    <origin xyz="0.139 0 0" rpy="3.141592653589793 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.033309" upper="1.876133" velocity="2.208932" effort="10"/>
  </joint>
  <joint name="katana_motor5_wrist_roll" type="revolute">
    <parent link="katana_motor4_link"/><child link="katana_motor5_link"/>
    <origin xyz="0.1523 0 0" rpy="1.5707963267948966 0 -1.5707963267948966"/><axis xyz="0 0 1"/>
    <limit lower="-2.993240" upper="2.870985" velocity="2.208932" effort="10"/>
  </joint>
  <joint name="katana_tool_fixed" type="fixed">
    <parent link="katana_motor5_link"/><child link="katana_tool"/>
    <origin xyz="0 0 -0.1505" rpy="0 1.5707963267948966 0"/>
  </joint>
</robot>
