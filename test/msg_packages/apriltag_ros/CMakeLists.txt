cmake_minimum_required(VERSION 3.0.2)
project(apriltag_ros)

# Test stand-in: the messages of apriltag_ros, nothing else (test/msg_packages/README.md).
find_package(catkin REQUIRED COMPONENTS geometry_msgs message_generation std_msgs)

add_message_files(
  FILES
  AprilTagDetection.msg
  AprilTagDetectionArray.msg
)

generate_messages(DEPENDENCIES geometry_msgs std_msgs)

catkin_package(CATKIN_DEPENDS geometry_msgs message_runtime std_msgs)
