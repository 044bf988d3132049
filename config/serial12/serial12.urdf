<?xml version="1.0"?>
<!-- A 12-joint serial arm with primitive geometry, written by
     config/generate/make_serial12.py (see there for the numbers).
     For the estimator's cost against joint count only. -->
<robot name="serial12">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.00823333333" ixy="0" ixz="0" iyy="0.00823333333" iyz="0" izz="0.0098"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.0091" ixy="0" ixz="0" iyy="0.0091" iyz="0" izz="0.0054"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.16"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.16"/></geometry>
    </collision>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="100" velocity="2"/>
  </joint>
  <link name="link_2">
    <inertial>
      <origin xyz="0 0 0.0763635" rpy="0 0 0"/>
      <mass value="2.763636"/>
      <inertia ixx="0.0076743307" ixy="0" ixz="0" iyy="0.0076743307" iyz="0" izz="0.00460477933"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0763635" rpy="0 0 0"/>
      <geometry><cylinder radius="0.057727" length="0.152727"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.0763635" rpy="0 0 0"/>
      <geometry><cylinder radius="0.057727" length="0.152727"/></geometry>
    </collision>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.16" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.96706" upper="2.96706" effort="100" velocity="2"/>
  </joint>
  <link name="link_3">
    <inertial>
      <origin xyz="0 0 0.0727275" rpy="0 0 0"/>
      <mass value="2.527273"/>
      <inertia ixx="0.00639882949" ixy="0" ixz="0" iyy="0.00639882949" iyz="0" izz="0.00388600702"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0727275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055455" length="0.145455"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.0727275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055455" length="0.145455"/></geometry>
    </collision>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.152727" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="100" velocity="2"/>
  </joint>
  <link name="link_4">
    <inertial>
      <origin xyz="0 0 0.069091" rpy="0 0 0"/>
      <mass value="2.290909"/>
      <inertia ixx="0.00526512752" ixy="0" ixz="0" iyy="0.00526512752" iyz="0" izz="0.00323971774"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.069091" rpy="0 0 0"/>
      <geometry><cylinder radius="0.053182" length="0.138182"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.069091" rpy="0 0 0"/>
      <geometry><cylinder radius="0.053182" length="0.138182"/></geometry>
    </collision>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.145455" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.96706" upper="2.96706" effort="100" velocity="2"/>
  </joint>
  <link name="link_5">
    <inertial>
      <origin xyz="0 0 0.0654545" rpy="0 0 0"/>
      <mass value="2.054545"/>
      <inertia ixx="0.00426529451" ixy="0" ixz="0" iyy="0.00426529451" iyz="0" izz="0.00266240914"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0654545" rpy="0 0 0"/>
      <geometry><cylinder radius="0.050909" length="0.130909"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.0654545" rpy="0 0 0"/>
      <geometry><cylinder radius="0.050909" length="0.130909"/></geometry>
    </collision>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0 0.138182" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="100" velocity="2"/>
  </joint>
  <link name="link_6">
    <inertial>
      <origin xyz="0 0 0.061818" rpy="0 0 0"/>
      <mass value="1.818182"/>
      <inertia ixx="0.00339124912" ixy="0" ixz="0" iyy="0.00339124912" iyz="0" izz="0.00215041885"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.061818" rpy="0 0 0"/>
      <geometry><cylinder radius="0.048636" length="0.123636"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.061818" rpy="0 0 0"/>
      <geometry><cylinder radius="0.048636" length="0.123636"/></geometry>
    </collision>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 0.130909" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.96706" upper="2.96706" effort="100" velocity="2"/>
  </joint>
  <link name="link_7">
    <inertial>
      <origin xyz="0 0 0.058182" rpy="0 0 0"/>
      <mass value="1.581818"/>
      <inertia ixx="0.0026349716" ixy="0" ixz="0" iyy="0.0026349716" iyz="0" izz="0.0017001542"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.058182" rpy="0 0 0"/>
      <geometry><cylinder radius="0.046364" length="0.116364"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.058182" rpy="0 0 0"/>
      <geometry><cylinder radius="0.046364" length="0.116364"/></geometry>
    </collision>
  </link>
  <joint name="joint_7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="0 0 0.123636" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="100" velocity="2"/>
  </joint>
  <link name="link_8">
    <inertial>
      <origin xyz="0 0 0.0545455" rpy="0 0 0"/>
      <mass value="1.345455"/>
      <inertia ixx="0.00198823437" ixy="0" ixz="0" iyy="0.00198823437" iyz="0" izz="0.00130779321"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0545455" rpy="0 0 0"/>
      <geometry><cylinder radius="0.044091" length="0.109091"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.0545455" rpy="0 0 0"/>
      <geometry><cylinder radius="0.044091" length="0.109091"/></geometry>
    </collision>
  </link>
  <joint name="joint_8" type="revolute">
    <parent link="link_7"/>
    <child link="link_8"/>
    <origin xyz="0 0 0.116364" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.96706" upper="2.96706" effort="100" velocity="2"/>
  </joint>
  <link name="link_9">
    <inertial>
      <origin xyz="0 0 0.050909" rpy="0 0 0"/>
      <mass value="1.109091"/>
      <inertia ixx="0.0014430328" ixy="0" ixz="0" iyy="0.0014430328" iyz="0" izz="0.000969758739"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.050909" rpy="0 0 0"/>
      <geometry><cylinder radius="0.041818" length="0.101818"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.050909" rpy="0 0 0"/>
      <geometry><cylinder radius="0.041818" length="0.101818"/></geometry>
    </collision>
  </link>
  <joint name="joint_9" type="revolute">
    <parent link="link_8"/>
    <child link="link_9"/>
    <origin xyz="0 0 0.109091" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="100" velocity="2"/>
  </joint>
  <link name="link_10">
    <inertial>
      <origin xyz="0 0 0.0472725" rpy="0 0 0"/>
      <mass value="0.872727"/>
      <inertia ixx="0.00099128537" ixy="0" ixz="0" iyy="0.00099128537" iyz="0" izz="0.000682388307"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0472725" rpy="0 0 0"/>
      <geometry><cylinder radius="0.039545" length="0.094545"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.0472725" rpy="0 0 0"/>
      <geometry><cylinder radius="0.039545" length="0.094545"/></geometry>
    </collision>
  </link>
  <joint name="joint_10" type="revolute">
    <parent link="link_9"/>
    <child link="link_10"/>
    <origin xyz="0 0 0.101818" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.96706" upper="2.96706" effort="100" velocity="2"/>
  </joint>
  <link name="link_11">
    <inertial>
      <origin xyz="0 0 0.0436365" rpy="0 0 0"/>
      <mass value="0.636364"/>
      <inertia ixx="0.000624930984" ixy="0" ixz="0" iyy="0.000624930984" iyz="0" izz="0.000442042785"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0436365" rpy="0 0 0"/>
      <geometry><cylinder radius="0.037273" length="0.087273"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.0436365" rpy="0 0 0"/>
      <geometry><cylinder radius="0.037273" length="0.087273"/></geometry>
    </collision>
  </link>
  <joint name="joint_11" type="revolute">
    <parent link="link_10"/>
    <child link="link_11"/>
    <origin xyz="0 0 0.094545" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="100" velocity="2"/>
  </joint>
  <link name="link_12">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000335833333" ixy="0" ixz="0" iyy="0.000335833333" iyz="0" izz="0.000245"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.08"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.08"/></geometry>
    </collision>
  </link>
  <joint name="joint_12" type="revolute">
    <parent link="link_11"/>
    <child link="link_12"/>
    <origin xyz="0 0 0.087273" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.96706" upper="2.96706" effort="100" velocity="2"/>
  </joint>
</robot>
