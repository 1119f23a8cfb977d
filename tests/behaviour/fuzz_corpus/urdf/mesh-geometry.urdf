<?xml version="1.0"?>
<!-- paper-scara: a 4-axis SCARA reproducing the forward kinematics of the
     SCARA in Zhong et al. 2022 (Table 3). See README.md in this folder. -->
<robot name="paper-scara">
  <material name="grey"><color rgba="0.6 0.6 0.62 1"/></material>
  <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="steel"><color rgba="0.85 0.85 0.9 1"/></material>

  <link name="base_link">
    <inertial><origin xyz="0 0 0.25"/><mass value="20"/><inertia ixx="0.5542" ixy="0" ixz="0" iyy="0.5542" iyz="0" izz="0.1"/></inertial>
    <visual><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.1" length="0.5"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.25"/><geometry><mesh filename="package://nowhere/x.stl" scale="1 1 1"/></geometry></collision>
  </link>

  <joint name="joint_1" type="revolute">
    <origin xyz="0 0 0.55" rpy="0 0 0"/>
    <parent link="base_link"/><child link="arm_1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="300" velocity="3.0"/>
  </joint>
  <!-- Arm 1 (0.4 m) leaves joint 1 at 28.955 deg to the line to the needle; arm 2
       (0.4 m) comes back to it: at joint 2 = 0 the elbow is bent, not at the singular stretch. -->
  <link name="arm_1">
    <inertial><origin xyz="0.175 0.096824584 0" rpy="0 1.5707963 0.505360510"/><mass value="10"/><inertia ixx="0.1423" ixy="0" ixz="0" iyy="0.1423" iyz="0" izz="0.018"/></inertial>
    <visual><origin xyz="0.175 0.096824584 0" rpy="0 1.5707963 0.505360510"/><geometry><cylinder radius="0.06" length="0.4"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.175 0.096824584 0" rpy="0 1.5707963 0.505360510"/><geometry><cylinder radius="0.06" length="0.28"/></geometry></collision>
  </link>

  <joint name="joint_2" type="revolute">
    <origin xyz="0.35 0.193649167 0" rpy="0 0 0"/>
    <parent link="arm_1"/><child link="arm_2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="150" velocity="3.0"/>
  </joint>
  <link name="arm_2">
    <inertial><origin xyz="0.175 -0.096824584 0" rpy="0 1.5707963 -0.505360510"/><mass value="6"/><inertia ixx="0.0838" ixy="0" ixz="0" iyy="0.0838" iyz="0" izz="0.0075"/></inertial>
    <visual><origin xyz="0.175 -0.096824584 0" rpy="0 1.5707963 -0.505360510"/><geometry><cylinder radius="0.05" length="0.4"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.175 -0.096824584 0" rpy="0 1.5707963 -0.505360510"/><geometry><cylinder radius="0.05" length="0.28"/></geometry></collision>
  </link>

  <!-- The quill: positive values move the needle down. -->
  <joint name="joint_3" type="prismatic">
    <origin xyz="0.35 -0.193649167 0" rpy="0 0 0"/>
    <parent link="arm_2"/><child link="quill"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.1" upper="0.1" effort="200" velocity="1.0"/>
  </joint>
  <link name="quill">
    <inertial><mass value="1.5"/><inertia ixx="0.0114" ixy="0" ixz="0" iyy="0.0114" iyz="0" izz="0.0003"/></inertial>
    <visual><geometry><cylinder radius="0.02" length="0.3"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="0 0 0.08"/><geometry><cylinder radius="0.02" length="0.14"/></geometry></collision>
  </link>

  <joint name="joint_4" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="quill"/><child link="flange"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28318531" upper="6.28318531" effort="20" velocity="6.0"/>
  </joint>
  <!-- flange carries the calibration needle, 0.25 m below the arm plane. -->
  <link name="flange">
    <inertial><origin xyz="0 0 -0.15"/><mass value="0.5"/><inertia ixx="0.0002167" ixy="0" ixz="0" iyy="0.0002167" iyz="0" izz="0.000225"/></inertial>
    <visual><origin xyz="0 0 -0.175"/><geometry><cylinder radius="0.03" length="0.05"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 -0.225"/><geometry><cylinder radius="0.003" length="0.05"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="0 0 -0.175"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision>
  </link>

  <!-- The needle tip centre. Its frame keeps the arm's orientation, as in
       Table 3 (RPY 0, 0, q1); the needle points along -z. -->
  <joint name="needle_joint" type="fixed">
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
    <parent link="flange"/><child link="needle_tip"/>
  </joint>
  <link name="needle_tip">
    <inertial><mass value="0.001"/><inertia ixx="1e-8" ixy="0" ixz="0" iyy="1e-8" iyz="0" izz="1e-8"/></inertial>
    <visual><geometry><sphere radius="0.003"/></geometry><material name="steel"/></visual>
    <collision><geometry><sphere radius="0.003"/></geometry></collision>
  </link>
</robot>
