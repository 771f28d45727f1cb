<?xml version="1.0"?>
<!--
  UR10 (CB series) with the NimbRo Picking APC 2016 suction end effector.

  Arm: the classic ROS-Industrial ur_description layout, written from the
  published UR10 DH parameters d1 = 0.1273, a2 = -0.612, a3 = -0.5723,
  d4 = 0.163941, d5 = 0.1157, d6 = 0.0922 (shoulder_offset 0.220941,
  elbow_offset -0.1719, wrist_1_length = d4 - elbow_offset - shoulder_offset
  = 0.1149). Joint limits +-2pi, elbow +-pi.

  End effector (numbers of the released robot description): an extender of
  0.432 m on the flange, the prismatic suc_finger_joint (0 - 0.36 m) along
  the flange axis, a finger of 0.504 m, and at its tip the revolute
  suc_fingertip_joint (0 - pi/2 about y) carrying the suction cup. The
  placement of the frames along the flange axis and the 0.04 m cup length
  are this crate's choices.

  Collision geometry: cylinders and boxes enclosing each link (metres).
-->
<robot name="ur10_suction">
  <link name="base_link">
    <collision><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.095" length="0.08"/></geometry></collision>
  </link>
  <link name="base"/>
  <joint name="base_link-base_fixed_joint" type="fixed">
    <parent link="base_link"/><child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 -3.141592653589793"/>
  </joint>

  <link name="shoulder_link">
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.18"/></geometry></collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin xyz="0 0 0.1273" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="330" velocity="2.16"/>
  </joint>

  <link name="upper_arm_link">
    <collision><origin xyz="0 0 0.306" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.48"/></geometry></collision>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin xyz="0 0.220941 0" rpy="0 1.5707963267948966 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="330" velocity="2.16"/>
  </joint>

  <link name="forearm_link">
    <collision><origin xyz="0 0 0.286" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.48"/></geometry></collision>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin xyz="0 -0.1719 0.612" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150" velocity="3.15"/>
  </joint>

  <link name="wrist_1_link">
    <collision><origin xyz="0 0.06 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.045" length="0.10"/></geometry></collision>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin xyz="0 0 0.5723" rpy="0 1.5707963267948966 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="54" velocity="3.2"/>
  </joint>

  <link name="wrist_2_link">
    <collision><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.10"/></geometry></collision>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin xyz="0 0.1149 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="54" velocity="3.2"/>
  </joint>

  <link name="wrist_3_link">
    <collision><origin xyz="0 0.045 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.045" length="0.09"/></geometry></collision>
  </link>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <origin xyz="0 0 0.1157" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="54" velocity="3.2"/>
  </joint>

  <link name="tool0"/>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/><child link="tool0"/>
    <origin xyz="0 0.0922 0" rpy="-1.5707963267948966 0 0"/>
  </joint>

  <link name="suc_extender_link">
    <collision><origin xyz="0 0 0.216" rpy="0 0 0"/><geometry><box size="0.06 0.06 0.432"/></geometry></collision>
  </link>
  <joint name="suc_extender_joint" type="fixed">
    <parent link="tool0"/><child link="suc_extender_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="suc_finger_link">
    <collision><origin xyz="0 0 0.252" rpy="0 0 0"/><geometry><cylinder radius="0.015" length="0.504"/></geometry></collision>
  </link>
  <joint name="suc_finger_joint" type="prismatic">
    <parent link="suc_extender_link"/><child link="suc_finger_link"/>
    <origin xyz="0 0 0.432" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="0.36" effort="100" velocity="0.5"/>
  </joint>

  <link name="suc_fingertip_link">
    <collision><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><cylinder radius="0.02" length="0.04"/></geometry></collision>
  </link>
  <joint name="suc_fingertip_joint" type="revolute">
    <parent link="suc_finger_link"/><child link="suc_fingertip_link"/>
    <origin xyz="0 0 0.504" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="1.5707963267948966" effort="10" velocity="2.0"/>
  </joint>

  <link name="suction_cup"/>
  <joint name="suction_cup_joint" type="fixed">
    <parent link="suc_fingertip_link"/><child link="suction_cup"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
  </joint>
</robot>
