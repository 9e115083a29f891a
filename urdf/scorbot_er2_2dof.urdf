<?xml version="1.0"?>
<!--
  Scorbot ER-II, upper arm + forearm only, as modelled by eq. 40 of
  Han, Cheong & Lee (2013), doi:10.1155/2013/978241.

  A 2R arm in the vertical x-z plane. Both joint axes are -y, so that a positive
  angle lifts the arm; q = (0, 0) is the arm stretched out horizontally along +x.
  Joint angles are measured from the horizontal (q1) and relative to link 1 (q2).

  Dynamics (paper: eq. 40, Table 1): point masses at the distal end of each link,
  zero rotational inertia.
    m1 = 12.1 kg at the distal end of link 1, L1 = 0.30 m   (paper: Table 1)
    m2 = 3.59 kg at the distal end of link 2, L2 = 0.41 m   (paper: Table 1)
  Gravity 9.81 m/s^2 along -z is Pinocchio's default (reading: not given in the paper).

  Joint limits (choice: not in the paper): Scorbot-like ranges, shoulder -35 deg .. +130 deg,
  elbow -130 deg .. +130 deg (the ranges published for the Scorbot ER-III/ER-V shoulder and
  elbow). Velocity limit 3 rad/s, effort limit 150 N m (choice; G1 peaks at 60.6 N m).

  Visual geometry: primitives only, carrying no mass (pedestal, upper arm, forearm, wrist).
  Pedestal height 0.35 m (choice: about the Scorbot's shoulder height).
-->
<robot name="scorbot_er2_2dof">
  <material name="scorbot_orange"><color rgba="0.95 0.55 0.10 1.0"/></material>
  <material name="scorbot_grey"><color rgba="0.35 0.35 0.38 1.0"/></material>
  <material name="scorbot_dark"><color rgba="0.15 0.15 0.15 1.0"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.35"/></geometry>
      <material name="scorbot_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.35"/></geometry>
    </collision>
  </link>

  <joint name="shoulder" type="revolute">
    <parent link="base_link"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.35" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.6108652381980153" upper="2.2689280275926285" effort="150" velocity="3"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.3 0 0" rpy="0 0 0"/>
      <mass value="12.1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.30 0.07 0.08"/></geometry>
      <material name="scorbot_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.10"/></geometry>
      <material name="scorbot_dark"/>
    </visual>
    <collision>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.30 0.07 0.08"/></geometry>
    </collision>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.2689280275926285" upper="2.2689280275926285" effort="150" velocity="3"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0.41 0 0" rpy="0 0 0"/>
      <mass value="3.59"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.205 0 0" rpy="0 0 0"/>
      <geometry><box size="0.41 0.05 0.06"/></geometry>
      <material name="scorbot_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.09"/></geometry>
      <material name="scorbot_dark"/>
    </visual>
    <collision>
      <origin xyz="0.205 0 0" rpy="0 0 0"/>
      <geometry><box size="0.41 0.05 0.06"/></geometry>
    </collision>
  </link>

  <joint name="wrist_fixed" type="fixed">
    <parent link="forearm"/>
    <child link="wrist"/>
    <origin xyz="0.41 0 0" rpy="0 0 0"/>
  </joint>

  <link name="wrist">
    <visual>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.06 0.06"/></geometry>
      <material name="scorbot_dark"/>
    </visual>
  </link>
</robot>
