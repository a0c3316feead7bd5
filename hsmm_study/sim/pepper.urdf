<?xml version="1.0"?>
<!-- Pepper's torso and arms from primitive shapes (hsmm-study's own model).
     Kinematics in metres and radians, fixed-axis rpy; torso frame 0.82 m above the floor,
     Pepper facing +x, right arm at -y. Joint values mirror hsmm_study/sim/kinematics.py.
     Joint effort (N m) and velocity (rad/s) limits are qiBullet's Pepper model
     (softbankrobotics-research/qibullet, qibullet/robot_data/pepper_1.7/pepper.urdf):
     shoulder pitch and elbow yaw 5.428 / 7.33998, shoulder roll and elbow roll
     2.666 / 9.22756, wrist yaw 0.2014 / 17.3835; the scene's motors use them. -->
<robot name="pepper_primitive">
  <material name="white"><color rgba="0.95 0.95 0.95 1"/></material>
  <material name="grey"><color rgba="0.45 0.45 0.5 1"/></material>
  <material name="dark"><color rgba="0.15 0.15 0.2 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="15.0"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/>
    </inertial>
    <!-- the wheeled base (wide) and the hip (narrow enough for the arms to hang beside it) -->
    <visual>
      <origin xyz="0 0 0.15"/>
      <geometry><cylinder length="0.3" radius="0.2"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.15"/>
      <geometry><cylinder length="0.3" radius="0.2"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.46"/>
      <geometry><cylinder length="0.32" radius="0.11"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.46"/>
      <geometry><cylinder length="0.32" radius="0.11"/></geometry>
    </collision>
  </link>
  <joint name="BaseToTorso" type="fixed">
    <parent link="base_link"/>
    <child link="torso"/>
    <origin xyz="0 0 0.82" rpy="0 0 0"/>
  </joint>
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/>
    </inertial>
    <visual>
      <origin xyz="-0.02 0 -0.06"/>
      <geometry><box size="0.18 0.2 0.36"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="-0.02 0 -0.06"/>
      <geometry><box size="0.18 0.2 0.36"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.062 0 -0.02"/>
      <geometry><box size="0.01 0.16 0.12"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="TorsoToHead" type="fixed">
    <parent link="torso"/>
    <child link="head"/>
    <origin xyz="-0.038 0 0.30" rpy="0 0 0"/>
  </joint>
  <link name="head">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.11"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.11"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.085 0.035 0.01"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0.085 -0.035 0.01"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="RShoulderPitch" type="revolute">
    <parent link="torso"/>
    <child link="RShoulder"/>
    <origin xyz="-0.057 -0.14974 0.08682" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.08567" upper="2.08567" effort="5.428" velocity="7.33998"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="RShoulder">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <joint name="RShoulderRoll" type="revolute">
    <parent link="RShoulder"/>
    <child link="RBicep"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.56207" upper="-0.00873" effort="2.666" velocity="9.22756"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="RBicep">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.31"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder length="0.16" radius="0.04"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.1 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder length="0.16" radius="0.04"/></geometry>
    </collision>
  </link>
  <joint name="RElbowYaw" type="revolute">
    <parent link="RBicep"/>
    <child link="RElbow"/>
    <origin xyz="0.1812 -0.015 0.00013" rpy="0 -0.157079 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.08567" upper="2.08567" effort="5.428" velocity="7.33998"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="RElbow">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="RElbowRoll" type="revolute">
    <parent link="RElbow"/>
    <child link="RForeArm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.00873" upper="1.56207" effort="2.666" velocity="9.22756"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="RForeArm">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <origin xyz="0.075 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder length="0.13" radius="0.03"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.075 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder length="0.13" radius="0.03"/></geometry>
    </collision>
  </link>
  <joint name="RWristYaw" type="revolute">
    <parent link="RForeArm"/>
    <child link="r_wrist"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.82387" upper="1.82387" effort="0.2014" velocity="17.3835"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="r_wrist">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="5e-05" ixy="0" ixz="0" iyy="5e-05" iyz="0" izz="5e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
    </collision>
  </link>
  <joint name="RHand" type="fixed">
    <parent link="r_wrist"/>
    <child link="r_hand"/>
    <origin xyz="0.025 0 0" rpy="0 0 0"/>
  </joint>
  <link name="r_hand">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="5e-05" ixy="0" ixz="0" iyy="5e-05" iyz="0" izz="5e-05"/>
    </inertial>
    <!-- the hand: a sphere of radius 0.035 m around the palm centre (0.07 m beyond the wrist) -->
    <visual>
      <origin xyz="0.045 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.045 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <!-- the palm centre: the hand point of every contact metric (PALM_OFFSET beyond the wrist) -->
  <joint name="RPalm" type="fixed">
    <parent link="r_hand"/>
    <child link="r_palm"/>
    <origin xyz="0.045 0 0" rpy="0 0 0"/>
  </joint>
  <link name="r_palm">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-07" ixy="0" ixz="0" iyy="1e-07" iyz="0" izz="1e-07"/>
    </inertial>
  </link>
  <joint name="LShoulderPitch" type="revolute">
    <parent link="torso"/>
    <child link="LShoulder"/>
    <origin xyz="-0.057 0.14974 0.08682" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.08567" upper="2.08567" effort="5.428" velocity="7.33998"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="LShoulder">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <joint name="LShoulderRoll" type="revolute">
    <parent link="LShoulder"/>
    <child link="LBicep"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.00873" upper="1.56207" effort="2.666" velocity="9.22756"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="LBicep">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.31"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder length="0.16" radius="0.04"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.1 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder length="0.16" radius="0.04"/></geometry>
    </collision>
  </link>
  <joint name="LElbowYaw" type="revolute">
    <parent link="LBicep"/>
    <child link="LElbow"/>
    <origin xyz="0.1812 0.015 0.00013" rpy="0 -0.157079 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.08567" upper="2.08567" effort="5.428" velocity="7.33998"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="LElbow">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="LElbowRoll" type="revolute">
    <parent link="LElbow"/>
    <child link="LForeArm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.56207" upper="-0.00873" effort="2.666" velocity="9.22756"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="LForeArm">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <origin xyz="0.075 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder length="0.13" radius="0.03"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.075 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder length="0.13" radius="0.03"/></geometry>
    </collision>
  </link>
  <joint name="LWristYaw" type="revolute">
    <parent link="LForeArm"/>
    <child link="l_wrist"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.82387" upper="1.82387" effort="0.2014" velocity="17.3835"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="l_wrist">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="5e-05" ixy="0" ixz="0" iyy="5e-05" iyz="0" izz="5e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
    </collision>
  </link>
  <joint name="LHand" type="fixed">
    <parent link="l_wrist"/>
    <child link="l_hand"/>
    <origin xyz="0.025 0 0" rpy="0 0 0"/>
  </joint>
  <link name="l_hand">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="5e-05" ixy="0" ixz="0" iyy="5e-05" iyz="0" izz="5e-05"/>
    </inertial>
    <!-- the hand: a sphere of radius 0.035 m around the palm centre (0.07 m beyond the wrist) -->
    <visual>
      <origin xyz="0.045 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.045 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <!-- the palm centre: the hand point of every contact metric (PALM_OFFSET beyond the wrist) -->
  <joint name="LPalm" type="fixed">
    <parent link="l_hand"/>
    <child link="l_palm"/>
    <origin xyz="0.045 0 0" rpy="0 0 0"/>
  </joint>
  <link name="l_palm">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-07" ixy="0" ixz="0" iyy="1e-07" iyz="0" izz="1e-07"/>
    </inertial>
  </link>
</robot>
