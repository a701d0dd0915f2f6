cmake_minimum_required(VERSION 3.10)
project(kinect_vo_msgs)

find_package(catkin REQUIRED COMPONENTS message_generation std_msgs geometry_msgs)

add_message_files(FILES
  Keypoint.msg
  FeatureFrame.msg
  VoStatus.msg
  Octomap.msg
  MessageAddress.msg
  KeyframeGraph.msg
)
add_service_files(FILES
  SaveFile.srv
  GetOctomap.srv
)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs geometry_msgs)
