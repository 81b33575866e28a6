<?xml version="1.0"?>
<!-- Clearpath Jackal for adp, written from the published dimensions (REFERENCE "Clearpath Jackal"):
     chassis collision box 0.420 x 0.310 x 0.184 m of 16.523 kg whose bottom is 0.0635 m above the
     ground; four wheels of 0.477 kg, radius 0.098 m, width 0.040 m; wheelbase 0.262 m, track
     0.37559 m.  The base frame is the chassis box centre (0.1555 m above the ground), which is
     also the centre of mass, so pybullet's base pose is the robot pose.  Inertias are those of
     a uniform box and uniform cylinders.  Collision-only: no visual meshes. -->
<robot name="jackal">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="16.523"/>
      <inertia ixx="0.178939" ixy="0" ixz="0" iyy="0.289505" iyz="0" izz="0.375210"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.42 0.31 0.184"/></geometry>
    </collision>
  </link>
  <link name="front_left_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.477"/>
      <inertia ixx="0.0012089" ixy="0" ixz="0" iyy="0.0022906" iyz="0" izz="0.0012089"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.098" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="front_left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="front_left_wheel"/>
    <origin xyz="0.131 0.187795 -0.0575" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="front_right_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.477"/>
      <inertia ixx="0.0012089" ixy="0" ixz="0" iyy="0.0022906" iyz="0" izz="0.0012089"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.098" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="front_right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="front_right_wheel"/>
    <origin xyz="0.131 -0.187795 -0.0575" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="rear_left_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.477"/>
      <inertia ixx="0.0012089" ixy="0" ixz="0" iyy="0.0022906" iyz="0" izz="0.0012089"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.098" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="rear_left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="rear_left_wheel"/>
    <origin xyz="-0.131 0.187795 -0.0575" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="rear_right_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.477"/>
      <inertia ixx="0.0012089" ixy="0" ixz="0" iyy="0.0022906" iyz="0" izz="0.0012089"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.098" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="rear_right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="rear_right_wheel"/>
    <origin xyz="-0.131 -0.187795 -0.0575" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
</robot>
