<?xml version="1.0"?>
<!-- ur5e: Universal Robots UR5e from its published DH parameters, with a
     0.12 m calibration needle on the tool flange. See README.md. -->
<robot name="ur5e">
  <material name="blue"><color rgba="0.35 0.55 0.8 1"/></material>
  <material name="grey"><color rgba="0.7 0.7 0.72 1"/></material>
  <material name="steel"><color rgba="0.85 0.85 0.9 1"/></material>

  <link name="base_link">
    <inertial><origin xyz="0 0 0.04"/><mass value="4.0"/><inertia ixx="0.0106" ixy="0" ixz="0" iyy="0.0106" iyz="0" izz="0.0162"/></inertial>
    <visual><origin xyz="0 0 0.04"/><geometry><cylinder radius="0.09" length="0.08"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.04"/><geometry><cylinder radius="0.09" length="0.08"/></geometry></collision>
  </link>

  <!-- DH: T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i); the URDF origin of joint
       i+1 is Tz(d_i) Tx(a_i) Rx(alpha_i) = xyz (a_i, 0, d_i), rpy (alpha_i, 0, 0). -->
  <joint name="shoulder_pan_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/><child link="shoulder_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28318531" upper="6.28318531" effort="150" velocity="3.14159265"/>
  </joint>
  <link name="shoulder_link">
    <inertial><origin xyz="0 0 0.081"/><mass value="3.761"/><inertia ixx="0.01166" ixy="0" ixz="0" iyy="0.01166" iyz="0" izz="0.00677"/></inertial>
    <visual><origin xyz="0 0 0.081"/><geometry><cylinder radius="0.06" length="0.1625"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0 0 0.11"/><geometry><cylinder radius="0.06" length="0.1"/></geometry></collision>
  </link>

  <joint name="shoulder_lift_joint" type="revolute">
    <origin xyz="0 0 0.1625" rpy="1.5707963267949 0 0"/>
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28318531" upper="6.28318531" effort="150" velocity="3.14159265"/>
  </joint>
  <link name="upper_arm_link">
    <inertial><origin xyz="-0.2125 0 0.138" rpy="0 1.5707963267949 0"/><mass value="8.058"/><inertia ixx="0.1272" ixy="0" ixz="0" iyy="0.1272" iyz="0" izz="0.01175"/></inertial>
    <visual><origin xyz="-0.2125 0 0.138" rpy="0 1.5707963267949 0"/><geometry><cylinder radius="0.054" length="0.425"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="-0.2125 0 0.138" rpy="0 1.5707963267949 0"/><geometry><cylinder radius="0.054" length="0.3"/></geometry></collision>
  </link>

  <joint name="elbow_joint" type="revolute">
    <origin xyz="-0.425 0 0" rpy="0 0 0"/>
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="3.14159265"/>
  </joint>
  <link name="forearm_link">
    <inertial><origin xyz="-0.1961 0 0.007" rpy="0 1.5707963267949 0"/><mass value="2.846"/><inertia ixx="0.03792" ixy="0" ixz="0" iyy="0.03792" iyz="0" izz="0.002882"/></inertial>
    <visual><origin xyz="-0.1961 0 0.007" rpy="0 1.5707963267949 0"/><geometry><cylinder radius="0.045" length="0.3922"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="-0.1961 0 0.007" rpy="0 1.5707963267949 0"/><geometry><cylinder radius="0.045" length="0.28"/></geometry></collision>
  </link>

  <joint name="wrist_1_joint" type="revolute">
    <origin xyz="-0.3922 0 0" rpy="0 0 0"/>
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28318531" upper="6.28318531" effort="28" velocity="3.14159265"/>
  </joint>
  <link name="wrist_1_link">
    <inertial><origin xyz="0 0 0.0667"/><mass value="1.37"/><inertia ixx="0.002577" ixy="0" ixz="0" iyy="0.002577" iyz="0" izz="0.001096"/></inertial>
    <visual><origin xyz="0 0 0.0667"/><geometry><cylinder radius="0.04" length="0.1333"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0 0 0.09"/><geometry><cylinder radius="0.04" length="0.06"/></geometry></collision>
  </link>

  <joint name="wrist_2_joint" type="revolute">
    <origin xyz="0 0 0.1333" rpy="1.5707963267949 0 0"/>
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28318531" upper="6.28318531" effort="28" velocity="3.14159265"/>
  </joint>
  <link name="wrist_2_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="1.3"/><inertia ixx="0.001597" ixy="0" ixz="0" iyy="0.001597" iyz="0" izz="0.00104"/></inertial>
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.04" length="0.0997"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0 0 0.07"/><geometry><cylinder radius="0.04" length="0.04"/></geometry></collision>
  </link>

  <joint name="wrist_3_joint" type="revolute">
    <origin xyz="0 0 0.0997" rpy="-1.5707963267949 0 0"/>
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28318531" upper="6.28318531" effort="28" velocity="3.14159265"/>
  </joint>
  <link name="wrist_3_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="0.365"/><inertia ixx="0.0004135" ixy="0" ixz="0" iyy="0.0004135" iyz="0" izz="0.0002236"/></inertial>
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.035" length="0.0996"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.07"/><geometry><cylinder radius="0.035" length="0.04"/></geometry></collision>
  </link>

  <joint name="flange_joint" type="fixed">
    <origin xyz="0 0 0.0996" rpy="0 0 0"/>
    <parent link="wrist_3_link"/><child link="tool0"/>
  </joint>
  <!-- tool0 carries the 0.12 m calibration needle along +z. -->
  <link name="tool0">
    <inertial><origin xyz="0 0 0.06"/><mass value="0.05"/><inertia ixx="6.011e-05" ixy="0" ixz="0" iyy="6.011e-05" iyz="0" izz="2.25e-07"/></inertial>
    <visual><origin xyz="0 0 0.06"/><geometry><cylinder radius="0.003" length="0.12"/></geometry><material name="steel"/></visual>
  </link>

  <joint name="needle_joint" type="fixed">
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <parent link="tool0"/><child link="needle_tip"/>
  </joint>
  <link name="needle_tip">
    <inertial><mass value="0.001"/><inertia ixx="1e-8" ixy="0" ixz="0" iyy="1e-8" iyz="0" izz="1e-8"/></inertial>
    <visual><geometry><sphere radius="0.003"/></geometry><material name="steel"/></visual>
    <collision><geometry><sphere radius="0.003"/></geometry></collision>
  </link>
</robot>
