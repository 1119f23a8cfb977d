<?xml version="1.0"?>
<!-- scara-650: a 4-axis SCARA with 0.4 m and 0.25 m arms (0.65 m reach), like
     an ABB IRB 910SC 0.65 m variant. See README.md in this folder. -->
<robot name="scara-650">
  <material name="grey"><color rgba="0.6 0.6 0.62 1"/></material>
  <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="steel"><color rgba="0.85 0.85 0.9 1"/></material>

  <link name="base_link">
    <inertial><origin xyz="0 0 0.25"/><mass value="20"/><inertia ixx="0.5542" ixy="0" ixz="0" iyy="0.5542" iyz="0" izz="0.1"/></inertial>
    <visual><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.1" length="0.5"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.1" length="0.5"/></geometry></collision>
  </link>

  <joint name="joint_1" type="revolute">
    <origin xyz="0 0 0.45" rpy="0 0 0"/>
    <parent link="base_link"/><child link="arm_1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.44346095" upper="2.44346095" effort="300" velocity="3.0"/>
  </joint>
  <link name="arm_1">
    <inertial><origin xyz="0.2 0 0" rpy="0 1.5707963 0"/><mass value="10"/><inertia ixx="0.1423" ixy="0" ixz="0" iyy="0.1423" iyz="0" izz="0.018"/></inertial>
    <visual><origin xyz="0.2 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.06" length="0.4"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.2 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.06" length="0.28"/></geometry></collision>
  </link>

  <joint name="joint_2" type="revolute">
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <parent link="arm_1"/><child link="arm_2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.61799388" upper="2.61799388" effort="150" velocity="3.0"/>
  </joint>
  <link name="arm_2">
    <inertial><origin xyz="0.125 0 0" rpy="0 1.5707963 0"/><mass value="4"/><inertia ixx="0.02333" ixy="0" ixz="0" iyy="0.02333" iyz="0" izz="0.005"/></inertial>
    <visual><origin xyz="0.125 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.05" length="0.25"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.125 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.05" length="0.15"/></geometry></collision>
  </link>

  <!-- The quill: positive values move the needle down. -->
  <joint name="joint_3" type="prismatic">
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <parent link="arm_2"/><child link="quill"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="0.18" effort="200" velocity="1.0"/>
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
    <limit lower="-6.98131701" upper="6.98131701" effort="20" velocity="6.0"/>
  </joint>
  <!-- flange carries the calibration needle, 0.2 m below the arm plane. -->
  <link name="flange">
    <inertial><origin xyz="0 0 -0.12"/><mass value="0.5"/><inertia ixx="0.0002167" ixy="0" ixz="0" iyy="0.0002167" iyz="0" izz="0.000225"/></inertial>
    <visual><origin xyz="0 0 -0.125"/><geometry><cylinder radius="0.03" length="0.05"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 -0.175"/><geometry><cylinder radius="0.003" length="0.05"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="0 0 -0.125"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision>
  </link>

  <!-- The needle tip centre. Its frame keeps the arm's orientation, as in
       paper-scara; the needle points along -z. -->
  <joint name="needle_joint" type="fixed">
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <parent link="flange"/><child link="needle_tip"/>
  </joint>
  <link name="needle_tip">
    <inertial><mass value="0.001"/><inertia ixx="1e-8" ixy="0" ixz="0" iyy="1e-8" iyz="0" izz="1e-8"/></inertial>
    <visual><geometry><sphere radius="0.003"/></geometry><material name="steel"/></visual>
    <collision><geometry><sphere radius="0.003"/></geometry></collision>
  </link>
</robot>
