<?xml version="1.0"?>
<!-- paper-6r: a 6R arm reproducing the forward kinematics of the 6R robot in
     Zhong et al. 2022 (Table 3). See README.md in this folder. -->
<robot name="paper-6r">
  <material name="grey"><color rgba="0.6 0.6 0.62 1"/></material>
  <material name="orange"><color rgba="0.95 0.5 0.1 1"/></material>
  <material name="steel"><color rgba="0.85 0.85 0.9 1"/></material>

  <link name="base_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="80"/><inertia ixx="2.5" ixy="0" ixz="0" iyy="2.5" iyz="0" izz="4.0"/></inertial>
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.3" length="0.1"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.3" length="0.1"/></geometry></collision>
  </link>

  <joint name="joint_1" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/><child link="link_1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="2000" velocity="2.0"/>
  </joint>
  <link name="link_1">
    <inertial><origin xyz="0 0 0.85"/><mass value="60"/><inertia ixx="13.02" ixy="0" ixz="0" iyy="13.02" iyz="0" izz="0.432"/></inertial>
    <visual><origin xyz="0 0 0.85"/><geometry><cylinder radius="0.12" length="1.5"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0.85"/><geometry><cylinder radius="0.12" length="1.5"/></geometry></collision>
  </link>

  <joint name="joint_2" type="revolute">
    <origin xyz="0 0 1.6" rpy="0 0 0"/>
    <parent link="link_1"/><child link="link_2"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="2000" velocity="2.0"/>
  </joint>
  <!-- Upper arm, 0.8 m, leaving the shoulder 30 deg above the line to the wrist. -->
  <link name="link_2">
    <inertial><origin xyz="-0.2 0 0.34641" rpy="0 -0.52359878 0"/><mass value="25"/><inertia ixx="1.373" ixy="0" ixz="0" iyy="1.373" iyz="0" izz="0.08"/></inertial>
    <visual><origin xyz="-0.2 0 0.34641" rpy="0 -0.52359878 0"/><geometry><cylinder radius="0.08" length="0.8"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="-0.2 0 0.34641" rpy="0 -0.52359878 0"/><geometry><cylinder radius="0.08" length="0.6"/></geometry></collision>
  </link>

  <joint name="joint_3" type="revolute">
    <origin xyz="-0.4 0 0.69282032" rpy="0 0 0"/>
    <parent link="link_2"/><child link="link_3"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.6" upper="2.6" effort="1000" velocity="2.0"/>
  </joint>
  <!-- Forearm, 0.8564 m from elbow to wrist, in two halves split by the roll joint 4. -->
  <link name="link_3">
    <inertial><origin xyz="0.1 0 0.18929492" rpy="0 0.48601 0"/><mass value="7"/><inertia ixx="0.1133" ixy="0" ixz="0" iyy="0.1133" iyz="0" izz="0.0126"/></inertial>
    <visual><origin xyz="0.1 0 0.18929492" rpy="0 0.48601 0"/><geometry><cylinder radius="0.06" length="0.4282"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0.1 0 0.18929492" rpy="0 0.48601 0"/><geometry><cylinder radius="0.06" length="0.3"/></geometry></collision>
  </link>

  <joint name="joint_4" type="revolute">
    <origin xyz="0.2 0 0.37858984" rpy="0 0 0"/>
    <parent link="link_3"/><child link="link_4"/>
    <axis xyz="0.46710293 0 0.88419029"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="300" velocity="3.0"/>
  </joint>
  <link name="link_4">
    <inertial><origin xyz="0.1 0 0.18929492" rpy="0 0.48601 0"/><mass value="6"/><inertia ixx="0.0971" ixy="0" ixz="0" iyy="0.0971" iyz="0" izz="0.0075"/></inertial>
    <visual><origin xyz="0.1 0 0.18929492" rpy="0 0.48601 0"/><geometry><cylinder radius="0.05" length="0.4282"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0.1 0 0.18929492" rpy="0 0.48601 0"/><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision>
  </link>

  <joint name="joint_5" type="revolute">
    <origin xyz="0.2 0 0.37858984" rpy="0 0 0"/>
    <parent link="link_4"/><child link="link_5"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="300" velocity="3.0"/>
  </joint>
  <link name="link_5">
    <inertial><origin xyz="0 0 0.05"/><mass value="2"/><inertia ixx="0.002679" ixy="0" ixz="0" iyy="0.002679" iyz="0" izz="0.002025"/></inertial>
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.045" length="0.1"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.04" length="0.04"/></geometry></collision>
  </link>

  <joint name="joint_6" type="revolute">
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <parent link="link_5"/><child link="link_6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28318531" upper="6.28318531" effort="200" velocity="3.0"/>
  </joint>
  <!-- link_6 carries the flange and the 0.2 m calibration needle. -->
  <link name="link_6">
    <inertial><origin xyz="0 0 0.06"/><mass value="1"/><inertia ixx="0.003733" ixy="0" ixz="0" iyy="0.003733" iyz="0" izz="0.0008"/></inertial>
    <visual><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.04" length="0.04"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0.12"/><geometry><cylinder radius="0.003" length="0.16"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.04" length="0.04"/></geometry></collision>
  </link>

  <!-- The needle tip centre. Its frame matches Table 3's RPY: x radial, z down. -->
  <joint name="needle_joint" type="fixed">
    <origin xyz="0 0 0.2" rpy="0 0 3.14159265358979"/>
    <parent link="link_6"/><child link="needle_tip"/>
  </joint>
  <link name="needle_tip">
    <inertial><mass value="0.001"/><inertia ixx="1e-8" ixy="0" ixz="0" iyy="1e-8" iyz="0" izz="1e-8"/></inertial>
    <visual><geometry><sphere radius="0.003"/></geometry><material name="steel"/></visual>
    <collision><geometry><sphere radius="0.003"/></geometry></collision>
  </link>
</robot>
