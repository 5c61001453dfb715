<?xml version="1.0"?>
<!-- A 7-DOF arm with the kinematics, masses, inertias, limits and <dynamics> of a common
     research arm (one joint's zero outside its range), a flange, a hand and two prismatic
     fingers (the second a <mimic>). No gains: every one is derived. -->
<robot name="arm7_gripper">
  <link name="link0"><inertial><origin xyz="-0.04 0 0.05"/><mass value="3.06"/><inertia ixx="0.0159375" ixy="0" ixz="0" iyy="0.0159375" iyz="0" izz="0.0204"/></inertial></link>
  <link name="link1"><inertial><origin xyz="0 -0.04 -0.13"/><mass value="4.97"/><inertia ixx="0.041748" ixy="0" ixz="0" iyy="0.041748" iyz="0" izz="0.008946"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0 -0.07 0.03"/><mass value="0.65"/><inertia ixx="0.001365" ixy="0" ixz="0" iyy="0.001365" iyz="0" izz="0.00117"/></inertial></link>
  <link name="link3"><inertial><origin xyz="0.04 0.03 -0.07"/><mass value="3.23"/><inertia ixx="0.027132" ixy="0" ixz="0" iyy="0.027132" iyz="0" izz="0.005814"/></inertial></link>
  <link name="link4"><inertial><origin xyz="-0.05 0.1 0.03"/><mass value="3.59"/><inertia ixx="0.030156" ixy="0" ixz="0" iyy="0.030156" iyz="0" izz="0.006462"/></inertial></link>
  <link name="link5"><inertial><origin xyz="0 0.04 -0.1"/><mass value="1.23"/><inertia ixx="0.00999375" ixy="0" ixz="0" iyy="0.00999375" iyz="0" izz="0.0015375"/></inertial></link>
  <link name="link6"><inertial><origin xyz="0.05 0 0.01"/><mass value="1.67"/><inertia ixx="0.00243542" ixy="0" ixz="0" iyy="0.00243542" iyz="0" izz="0.0020875"/></inertial></link>
  <link name="link7"><inertial><origin xyz="0.01 0.01 0.08"/><mass value="0.74"/><inertia ixx="0.000912667" ixy="0" ixz="0" iyy="0.000912667" iyz="0" izz="0.000592"/></inertial></link>
  <joint name="joint1" type="revolute"><parent link="link0"/><child link="link1"/><origin xyz="0 0 0.333" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/><dynamics damping="0.15" friction="0.2"/></joint>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0 0" rpy="-1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/><dynamics damping="0.15" friction="0.2"/></joint>
  <joint name="joint3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0 -0.316 0" rpy="1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/><dynamics damping="0.15" friction="0.2"/></joint>
  <joint name="joint4" type="revolute"><parent link="link3"/><child link="link4"/><origin xyz="0.0825 0 0" rpy="1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/><dynamics damping="0.15" friction="0.2"/></joint>
  <joint name="joint5" type="revolute"><parent link="link4"/><child link="link5"/><origin xyz="-0.0825 0.384 0" rpy="-1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/><dynamics damping="0.1" friction="0.2"/></joint>
  <joint name="joint6" type="revolute"><parent link="link5"/><child link="link6"/><origin xyz="0 0 0" rpy="1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/><dynamics damping="0.1" friction="0.2"/></joint>
  <joint name="joint7" type="revolute"><parent link="link6"/><child link="link7"/><origin xyz="0.088 0 0" rpy="1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/><dynamics damping="0.1" friction="0.2"/></joint>
  <link name="link8"></link>
  <joint name="joint8" type="fixed"><parent link="link7"/><child link="link8"/><origin xyz="0 0 0.107"/></joint>
  <link name="hand"><inertial><origin xyz="0 0 0.03"/><mass value="0.73"/><inertia ixx="0.00265233" ixy="0" ixz="0" iyy="0.000371083" iyz="0" izz="0.00258542"/></inertial></link>
  <joint name="hand_joint" type="fixed"><parent link="link8"/><child link="hand"/><origin xyz="0 0 0" rpy="0 0 -0.785398"/></joint>
  <link name="leftfinger"><inertial><origin xyz="0 0 0.02"/><mass value="0.015"/><inertia ixx="2.125e-06" ixy="0" ixz="0" iyy="2.5e-06" iyz="0" izz="6.25e-07"/></inertial></link>
  <link name="rightfinger"><inertial><origin xyz="0 0 0.02"/><mass value="0.015"/><inertia ixx="2.125e-06" ixy="0" ixz="0" iyy="2.5e-06" iyz="0" izz="6.25e-07"/></inertial></link>
  <joint name="finger_joint1" type="prismatic"><parent link="hand"/><child link="leftfinger"/><origin xyz="0 0 0.0584"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
  <joint name="finger_joint2" type="prismatic"><parent link="hand"/><child link="rightfinger"/><origin xyz="0 0 0.0584"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/><mimic joint="finger_joint1" multiplier="1" offset="0"/></joint>
</robot>
