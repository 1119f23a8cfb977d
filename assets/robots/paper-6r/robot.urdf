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
  <link name="link_2">
    <inertial><origin xyz="0 0 0.35"/><mass value="25"/><inertia ixx="1.061" ixy="0" ixz="0" iyy="1.061" iyz="0" izz="0.08"/></inertial>
    <visual><origin xyz="0 0 0.35"/><geometry><cylinder radius="0.08" length="0.7"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0.35"/><geometry><cylinder radius="0.08" length="0.54"/></geometry></collision>
  </link>

  <joint name="joint_3" type="revolute">
    <origin xyz="0 0 0.7" rpy="0 0 0"/>
    <parent link="link_2"/><child link="link_3"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.6" upper="2.6" effort="1000" velocity="2.0"/>
  </joint>
  <link name="link_3">
    <inertial><origin xyz="0 0 0.3"/><mass value="12"/><inertia ixx="0.3708" ixy="0" ixz="0" iyy="0.3708" iyz="0" izz="0.0216"/></inertial>
    <visual><origin xyz="0 0 0.3"/><geometry><cylinder radius="0.06" length="0.6"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0.3"/><geometry><cylinder radius="0.06" length="0.48"/></geometry></collision>
  </link>

  <joint name="joint_4" type="revolute">
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <parent link="link_3"/><child link="link_4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="300" velocity="3.0"/>
  </joint>
  <link name="link_4">
    <inertial><origin xyz="0 0 0.075"/><mass value="4"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.005"/></inertial>
    <visual><origin xyz="0 0 0.075"/><geometry><cylinder radius="0.05" length="0.15"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.06"/><geometry><cylinder radius="0.05" length="0.08"/></geometry></collision>
  </link>

  <joint name="joint_5" type="revolute">
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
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
