<?xml version="1.0"?>
<!--
  The planar two-link arm of Chan, Yao, Gao and Cheng, "Robust Impedance Control of Robot
  Manipulators", section 4, with the paper's *actual* parameters:
    L1 = 1 m, L2 = 0.5 m, lc1 = 0.5 m, lc2 = 0.25 m, m1 = m2 = 10 kg, I1 = I2 = 2 kg m^2
  (I1, I2 are the moments of inertia about the z axis through each link's centre of mass).
  Both joints turn about the world z axis; q1 is measured from the world x axis.
  The paper's gravity is along -y: URDF cannot say so, so robust_impedance.paper_arm() loads
  this file with gravity (0, -9.81, 0) m/s^2; pass gravity= yourself when loading it by path.
  The link "surface" marks the paper's vertical surface S: the plane x = d = 1 m (normal +x).
  The link "tip" is the end-effector frame, at the end of link 2.
  Ixx and Iyy do not enter planar dynamics; they are set so every inertia is physical.
-->
<robot name="planar_two_link">
  <material name="blue"><color rgba="0.20 0.40 0.80 1.0"/></material>
  <material name="orange"><color rgba="0.90 0.50 0.10 1.0"/></material>
  <material name="grey"><color rgba="0.60 0.60 0.60 0.5"/></material>
  <material name="dark"><color rgba="0.15 0.15 0.15 1.0"/></material>

  <link name="world"/>

  <link name="base">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="2.0" ixy="0" ixz="0" iyy="2.0" iyz="0" izz="2.0"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><box size="1.0 0.05 0.05"/></geometry>
      <material name="blue"/>
    </visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="1000" velocity="10"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="2.0" ixy="0" ixz="0" iyy="2.0" iyz="0" izz="2.0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5 0.04 0.04"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="1000" velocity="10"/>
  </joint>

  <link name="tip">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>

  <link name="surface"/>  <!-- data only: the replays draw the environment's wall themselves -->
  <joint name="surface_joint" type="fixed">
    <parent link="world"/>
    <child link="surface"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
