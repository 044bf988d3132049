<?xml version="1.0"?>
<!-- KUKA LWR4+ reference model, written by config/generate/make_lwr4plus.py.
     Kinematics from the public facts sheet; meshes are simplified link shapes;
     inertias are uniform-density solids of those meshes (a model assumption). -->
<robot name="kuka_lwr4plus">
  <link name="lwr_base">
    <!-- 380 triangles -->
    <inertial>
      <origin xyz="0 0 0.050999999" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.00501215874" ixy="0" ixz="0" iyy="0.00501215874" iyz="0" izz="0.0065563176"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_base.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_base.stl"/></geometry>
    </collision>
  </link>
  <link name="lwr_link_1">
    <!-- 1724 triangles -->
    <inertial>
      <origin xyz="0 0.0110929162 0.131098517" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.0189357534" ixy="0" ixz="0" iyy="0.0175751641" iyz="-0.00216209824" izz="0.00623482871"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_link_1.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_link_1.stl"/></geometry>
    </collision>
  </link>
  <link name="lwr_link_2">
    <!-- 1724 triangles -->
    <inertial>
      <origin xyz="0 -0.0117454213 0.0617047384" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.0170033193" ixy="0" ixz="0" iyy="0.0155833903" iyz="-0.00204519262" izz="0.00629520997"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_link_2.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_link_2.stl"/></geometry>
    </collision>
  </link>
  <link name="lwr_link_3">
    <!-- 1724 triangles -->
    <inertial>
      <origin xyz="0 -0.0111116224 0.130832658" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0174769483" ixy="0" ixz="0" iyy="0.0162155386" iyz="0.00199881458" izz="0.00577462197"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_link_3.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_link_3.stl"/></geometry>
    </collision>
  </link>
  <link name="lwr_link_4">
    <!-- 1724 triangles -->
    <inertial>
      <origin xyz="0 0.0117454213 0.0617047384" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0157438141" ixy="0" ixz="0" iyy="0.0144290651" iyz="0.00189369687" izz="0.00582889812"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_link_4.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_link_4.stl"/></geometry>
    </collision>
  </link>
  <link name="lwr_link_5">
    <!-- 1724 triangles -->
    <inertial>
      <origin xyz="0 0.0114994509 0.125503818" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.0131033271" ixy="0" ixz="0" iyy="0.0120678974" iyz="-0.00154743165" izz="0.00464645812"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_link_5.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_link_5.stl"/></geometry>
    </collision>
  </link>
  <link name="lwr_link_6">
    <!-- 3680 triangles -->
    <inertial>
      <origin xyz="0 -0.0110574281 -0.00152897886" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.00341178935" ixy="0" ixz="0" iyy="0.00298647797" iyz="2.53598608e-05" izz="0.00354603278"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_link_6.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_link_6.stl"/></geometry>
    </collision>
  </link>
  <link name="lwr_link_7">
    <!-- 380 triangles -->
    <inertial>
      <origin xyz="0 0 -0.0154999997" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.000143939359" ixy="0" ixz="0" iyy="0.000143939359" iyz="0" izz="0.000239828719"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_link_7.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lwr_link_7.stl"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_1" type="revolute">
    <parent link="lwr_base"/>
    <child link="lwr_link_1"/>
    <origin xyz="0 0 0.11" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705973" upper="2.96705973" effort="176" velocity="1.91986218"/>
  </joint>
  <joint name="lwr_joint_2" type="revolute">
    <parent link="lwr_link_1"/>
    <child link="lwr_link_2"/>
    <origin xyz="0 0 0.2005" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0943951" upper="2.0943951" effort="176" velocity="1.91986218"/>
  </joint>
  <joint name="lwr_joint_3" type="revolute">
    <parent link="lwr_link_2"/>
    <child link="lwr_link_3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705973" upper="2.96705973" effort="100" velocity="2.23402144"/>
  </joint>
  <joint name="lwr_joint_4" type="revolute">
    <parent link="lwr_link_3"/>
    <child link="lwr_link_4"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951" upper="2.0943951" effort="100" velocity="2.23402144"/>
  </joint>
  <joint name="lwr_joint_5" type="revolute">
    <parent link="lwr_link_4"/>
    <child link="lwr_link_5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705973" upper="2.96705973" effort="100" velocity="3.56047167"/>
  </joint>
  <joint name="lwr_joint_6" type="revolute">
    <parent link="lwr_link_5"/>
    <child link="lwr_link_6"/>
    <origin xyz="0 0 0.19" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0943951" upper="2.0943951" effort="38" velocity="3.21140582"/>
  </joint>
  <joint name="lwr_joint_7" type="revolute">
    <parent link="lwr_link_6"/>
    <child link="lwr_link_7"/>
    <origin xyz="0 0 0.078" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705973" upper="2.96705973" effort="38" velocity="3.21140582"/>
  </joint>
  <link name="lwr_flange"/>
  <joint name="lwr_flange_joint" type="fixed">
    <parent link="lwr_link_7"/>
    <child link="lwr_flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
