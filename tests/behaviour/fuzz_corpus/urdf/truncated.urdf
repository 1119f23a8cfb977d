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
    <collision><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.1" length="0.5"/></geometry></collision>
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
    <visual><origin xyz="0.175 -0.096824584 0" rpy="0 1.5707963 -0.505360510"/><geometry><cylinder radius="0.05" length="0.4"/></geometry><mate