cmake_minimum_required(VERSION 3.10)
project(hrc_tool)

find_package(catkin REQUIRED COMPONENTS message_generation std_msgs geometry_msgs)

catkin_python_setup()

add_message_files(
  FILES
  PoseArrays.msg
  GoalBelief.msg
  PossibleGoals.msg
  RobotStop.msg
  TwistStatus.msg
  Skeleton.msg
  HumanTask.msg
  WorkpieceStatus.msg
  PerceptionStatus.msg
  SafetyStatus.msg
  FrameDone.msg
  TagDetection.msg
  TagDetectionArray.msg
  MoveWorkpiece.msg
)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs geometry_msgs)

file(GLOB HRC_NODES RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} nodes/*)
catkin_install_python(PROGRAMS ${HRC_NODES}
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
