<?xml version="1.0"?>
<!-- armsweep's built-in puma560 (docs/model.md section 10, standard DH) written
     as URDF, for tests/urdf.rs: revolute joint i turns DH frame i-1 about its z;
     a fixed joint then reaches DH frame i by Tz(d) Tx(a) Rx(alpha), and link
     dh{i} carries the DH table's inertial data in DH frame i. Link 1 is given
     1 kg on joint 1's axis and Ixx = Izz = 0.175 (the DH table has mass 0 and
     only Iyy = 0.35, which URDF refuses): neither changes M, C or g, since body
     1 only turns about that axis. -->
<robot name="puma560_urdf">
  <link name="dh0"/>
  <joint name="joint1" type="revolute">
    <parent link="dh0"/>
    <child link="turned1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="2"/>
  </joint>
  <link name="turned1"/>
  <joint name="dh_frame1" type="fixed">
    <parent link="turned1"/>
    <child link="dh1"/>
    <origin xyz="0.0 0 0.67183" rpy="1.5707963267948966 0 0"/>
  </joint>
  <link name="dh1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.175" ixy="0" ixz="0" iyy="0.35" iyz="0" izz="0.175"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="dh1"/>
    <child link="turned2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="2"/>
  </joint>
  <link name="turned2"/>
  <joint name="dh_frame2" type="fixed">
    <parent link="turned2"/>
    <child link="dh2"/>
    <origin xyz="0.4318 0 0.0" rpy="0.0 0 0"/>
  </joint>
  <link name="dh2">
    <inertial>
      <origin xyz="-0.3638 0.006 0.2275" rpy="0 0 0"/>
      <mass value="17.4"/>
      <inertia ixx="0.13" ixy="0" ixz="0" iyy="0.524" iyz="0" izz="0.539"/>
    </inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="dh2"/>
    <child link="turned3"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="2"/>
  </joint>
  <link name="turned3"/>
  <joint name="dh_frame3" type="fixed">
    <parent link="turned3"/>
    <child link="dh3"/>
    <origin xyz="0.0203 0 0.15005" rpy="-1.5707963267948966 0 0"/>
  </joint>
  <link name="dh3">
    <inertial>
      <origin xyz="-0.0203 -0.0141 0.07" rpy="0 0 0"/>
      <mass value="4.8"/>
      <inertia ixx="0.066" ixy="0" ixz="0" iyy="0.086" iyz="0" izz="0.0125"/>
    </inertial>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="dh3"/>
    <child link="turned4"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="2"/>
  </joint>
  <link name="turned4"/>
  <joint name="dh_frame4" type="fixed">
    <parent link="turned4"/>
    <child link="dh4"/>
    <origin xyz="0.0 0 0.4318" rpy="1.5707963267948966 0 0"/>
  </joint>
  <link name="dh4">
    <inertial>
      <origin xyz="0.0 0.019 0.0" rpy="0 0 0"/>
      <mass value="0.82"/>
      <inertia ixx="0.0018" ixy="0" ixz="0" iyy="0.0013" iyz="0" izz="0.0018"/>
    </inertial>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="dh4"/>
    <child link="turned5"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="2"/>
  </joint>
  <link name="turned5"/>
  <joint name="dh_frame5" type="fixed">
    <parent link="turned5"/>
    <child link="dh5"/>
    <origin xyz="0.0 0 0.0" rpy="-1.5707963267948966 0 0"/>
  </joint>
  <link name="dh5">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.34"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="dh5"/>
    <child link="turned6"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="2"/>
  </joint>
  <link name="turned6"/>
  <joint name="dh_frame6" type="fixed">
    <parent link="turned6"/>
    <child link="dh6"/>
    <origin xyz="0.0 0 0.0" rpy="0.0 0 0"/>
  </joint>
  <link name="dh6">
    <inertial>
      <origin xyz="0 0 0.032" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.00015" ixy="0" ixz="0" iyy="0.00015" iyz="0" izz="4e-05"/>
    </inertial>
  </link>
</robot>
