cmake_minimum_required(VERSION 3.0.2)
project(fiducial_msgs)

# Test stand-in: the messages and the service of fiducial_msgs (test/msg_packages/README.md).
find_package(catkin REQUIRED COMPONENTS geometry_msgs message_generation std_msgs)

add_message_files(
  FILES
  Fiducial.msg
  FiducialArray.msg
  FiducialTransform.msg
  FiducialTransformArray.msg
  FiducialMapEntry.msg
  FiducialMapEntryArray.msg
)

add_service_files(
  FILES
  InitializeMap.srv
)

generate_messages(DEPENDENCIES geometry_msgs std_msgs)

catkin_package(CATKIN_DEPENDS geometry_msgs message_runtime std_msgs)
