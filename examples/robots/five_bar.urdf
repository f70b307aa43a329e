<?xml version="1.0"?>
<!--
  The planar five-bar of five_bar.xml written as a URDF tree, as a CAD exporter or a ROS
  package gives it: URDF has no loops, so the tree stops at the two distal links and each ends
  in a frame link at the tip ("tip" on the left, "tip_r" on the right, fixed joints, z axes
  along the hinge axes). The loop closure is not in this file: five_bar_urdf.toml lists it
  ([robot] closures = [{ frames = ["tip", "tip_r"], type = "revolute" }]).

  The zero pose of the URDF is the home pose of five_bar.xml (cranks at 120 and 60 deg from +x,
  tip at (0, 0, 0.373205) m), so the URDF joint angles are those of five_bar.xml minus 120 deg
  (q1) and 60 deg (q2). The inertials are those MuJoCo computes for five_bar.xml's aluminium
  capsules (and the 0.1 kg effector on the left distal link), printed to 17 digits, so the two
  files describe the same mechanism and tests/test_urdf.py compares their efforts.
-->
<robot name="five_bar_urdf">
  <link name="base"/>

  <link name="crank_l">
    <inertial>
      <origin xyz="-0.05 0 0.0866025405" rpy="0 0 0"/>
      <mass value="0.11436402580145597"/>
      <inertia ixx="0.0003197884536813356" ixy="0" ixz="0.00018253844677373836"
               iyy="0.0004251770749156853" iyz="0" izz="0.00010901121032509"/>
    </inertial>
  </link>
  <link name="distal_l">
    <inertial>
      <origin xyz="0.10605495081359037 0 0.14140660108478717" rpy="0 0 0"/>
      <mass value="0.24150738621417578"/>
      <inertia ixx="0.0011111100837429557" ixy="0" ixz="-0.000823214180339256"
               iyy="0.001728520718997398" iyz="0" izz="0.0006309018118783892"/>
    </inertial>
  </link>
  <link name="tip"/>
  <link name="crank_r">
    <inertial>
      <origin xyz="0.05 0 0.0866025405" rpy="0 0 0"/>
      <mass value="0.11436402580145597"/>
      <inertia ixx="0.0003197884536813356" ixy="0" ixz="-0.00018253844677373836"
               iyy="0.0004251770749156853" iyz="0" izz="0.00010901121032509"/>
    </inertial>
  </link>
  <link name="distal_r">
    <inertial>
      <origin xyz="-0.075 0 0.1" rpy="0 0 0"/>
      <mass value="0.14150738621417577"/>
      <inertia ixx="0.0005161760945908279" ixy="0" ixz="0.0003837636884751604"
               iyy="0.0008039988609471981" iyz="0" izz="0.0002923139429803177"/>
    </inertial>
  </link>
  <link name="tip_r"/>

  <joint name="q1" type="revolute">
    <parent link="base"/>
    <child link="crank_l"/>
    <origin xyz="-0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.8726646259971648" upper="1.3962634015954636" effort="3" velocity="6.3"/>
  </joint>
  <joint name="p1" type="revolute">
    <parent link="crank_l"/>
    <child link="distal_l"/>
    <origin xyz="-0.1 0 0.173205081" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.7453292519943295" upper="0.9599310885968813" effort="0" velocity="6.3"/>
  </joint>
  <joint name="tip_frame" type="fixed">
    <parent link="distal_l"/>
    <child link="tip"/>
    <origin xyz="0.15 0 0.2" rpy="1.5707963267948966 0 0"/>
  </joint>
  <joint name="q2" type="revolute">
    <parent link="base"/>
    <child link="crank_r"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.3962634015954636" upper="0.8726646259971648" effort="3" velocity="6.3"/>
  </joint>
  <joint name="p2" type="revolute">
    <parent link="crank_r"/>
    <child link="distal_r"/>
    <origin xyz="0.1 0 0.173205081" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.9599310885968813" upper="1.7453292519943295" effort="0" velocity="6.3"/>
  </joint>
  <joint name="tip_r_frame" type="fixed">
    <parent link="distal_r"/>
    <child link="tip_r"/>
    <origin xyz="-0.15 0 0.2" rpy="1.5707963267948966 0 0"/>
  </joint>
</robot>
