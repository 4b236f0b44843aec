<!-- expect: E040: from its parent link; the limit is 100 m -->
<?xml version="1.0"?>
<!-- rpy6: the patent's 6-DOF "RPY-type" arm (J1 twist, J2/J3 bend, J4 twist, J5 bend, J6 twist).
     All joint axes are aligned with the links at q = 0, where the arm stands straight up.
     Links are modelled as solid aluminium-and-motor rods: inertia from mass, length and radius
     (I = m(L²/12 + r²/4) across, m r²/2 along the rod). Base height 0.40 m to the shoulder,
     upper arm 0.40 m, forearm 0.40 m (J3→J4 0.20, J4→J5 0.20), wrist 0.10 m to the flange. -->
<robot name="rpy6">
  <link name="base_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="8.0"/><inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.08"/></inertial>
  </link>
  <!-- J1 twist (base) -->
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 1e9" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="150" velocity="2.5"/>
    <dynamics damping="0.5" friction="0"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0 0 0.15"/><mass value="4.0"/><inertia ixx="0.0336" ixy="0" ixz="0" iyy="0.0336" iyz="0" izz="0.0072"/></inertial>
    <visual><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.06" length="0.3"/></geometry></visual>
  </link>
  <!-- J2 bend (shoulder) -->
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" effort="200" velocity="2.5"/>
    <dynamics damping="0.5" friction="0"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0 0 0.2"/><mass value="5.0"/><inertia ixx="0.0697917" ixy="0" ixz="0" iyy="0.0697917" iyz="0" izz="0.00625"/></inertial>
    <visual><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.05" length="0.4"/></geometry></visual>
  </link>
  <!-- J3 bend (elbow) -->
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.617994" upper="2.617994" effort="100" velocity="3.0"/>
    <dynamics damping="0.3" friction="0"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0 0 0.1"/><mass value="2.5"/><inertia ixx="0.00959896" ixy="0" ixz="0" iyy="0.00959896" iyz="0" izz="0.00253125"/></inertial>
    <visual><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.045" length="0.2"/></geometry></visual>
  </link>
  <!-- J4 twist (forearm) -->
  <joint name="joint4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.141593" upper="3.141593" effort="40" velocity="4.0"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="link4">
    <inertial><origin xyz="0 0 0.1"/><mass value="1.5"/><inertia ixx="0.0056" ixy="0" ixz="0" iyy="0.0056" iyz="0" izz="0.0012"/></inertial>
    <visual><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.04" length="0.2"/></geometry></visual>
  </link>
  <!-- J5 bend (wrist) -->
  <joint name="joint5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.181662" upper="2.181662" effort="40" velocity="4.0"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="link5">
    <inertial><origin xyz="0 0 0.05"/><mass value="0.8"/><inertia ixx="0.000911667" ixy="0" ixz="0" iyy="0.000911667" iyz="0" izz="0.00049"/></inertial>
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.035" length="0.1"/></geometry></visual>
  </link>
  <!-- J6 twist (flange) -->
  <joint name="joint6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185" upper="6.283185" effort="20" velocity="5.0"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <link name="link6">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.3"/><inertia ixx="0.000101875" ixy="0" ixz="0" iyy="0.000101875" iyz="0" izz="0.00018375"/></inertial>
    <visual><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.035" length="0.02"/></geometry></visual>
  </link>
  <!-- flange: the tool is mounted here -->
  <joint name="flange" type="fixed"><parent link="link6"/><child link="tool0"/><origin xyz="0 0 0.02" rpy="0 0 0"/></joint>
  <link name="tool0"/>
</robot>
