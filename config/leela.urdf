<?xml version="1.0"?>
<!-- Leela (thesis 5.1): 36 x 28 x 19 cm differential-drive body. All joints are fixed, so
     robot_state_publisher alone publishes every frame as static tf (no joint_state_publisher).
     base_link: centre of the body's footprint rectangle at floor height (REP-103: x forward,
     z up); the simulator's ground truth and odometry are of this frame. The robot's sizes live
     here only: leela_docking.core.robot_model reads the footprint (base_link's box), the connector,
     camera and laser mounts from this file or /robot_description. -->
<robot name="leela">
  <material name="grey"><color rgba="0.5 0.5 0.5 1.0"/></material>
  <material name="black"><color rgba="0.1 0.1 0.1 1.0"/></material>
  <material name="copper"><color rgba="0.8 0.5 0.2 1.0"/></material>

  <link name="base_link">
    <visual>
      <!-- Body from 2 cm above the floor (wheels and caster) to 19 cm. -->
      <origin xyz="0 0 0.105" rpy="0 0 0"/>
      <geometry><box size="0.36 0.28 0.17"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <!-- RPLidar A1 on top, at the centre. -->
  <link name="laser">
    <visual>
      <geometry><cylinder radius="0.035" length="0.04"/></geometry>
      <material name="black"/>
    </visual>
  </link>
  <joint name="laser_joint" type="fixed">
    <parent link="base_link"/>
    <child link="laser"/>
    <origin xyz="0 0 0.21" rpy="0 0 0"/>
  </joint>

  <!-- Webcam at the front top, looking forward; its lens at the height of the station markers
       (0.17 m), so the markers are seen head-on on the final approach. -->
  <link name="camera_link">
    <visual>
      <geometry><box size="0.02 0.06 0.03"/></geometry>
      <material name="black"/>
    </visual>
  </link>
  <joint name="camera_joint" type="fixed">
    <parent link="base_link"/>
    <child link="camera_link"/>
    <origin xyz="0.15 0 0.17" rpy="0 0 0"/>
  </joint>

  <!-- REP-103 optical frame: z forward, x right, y down. Marker poses are reported in it. -->
  <link name="camera_optical_frame"/>
  <joint name="camera_optical_joint" type="fixed">
    <parent link="camera_link"/>
    <child link="camera_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>

  <!-- Contact plates at the front of the body, low. connector_joint's x (0.18 m) is the one home
       of the plates' offset ahead of base_link: the docking core's mating point, the simulator's
       contact and the test loop read it here (leela_docking.core.robot_model). -->
  <link name="connector_link">
    <visual>
      <geometry><box size="0.005 0.12 0.03"/></geometry>
      <material name="copper"/>
    </visual>
  </link>
  <joint name="connector_joint" type="fixed">
    <parent link="base_link"/>
    <child link="connector_link"/>
    <origin xyz="0.18 0 0.05" rpy="0 0 0"/>
  </joint>
</robot>
