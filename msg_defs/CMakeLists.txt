cmake_minimum_required(VERSION 3.16)
project(collabots_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Header.msg"
  "msg/RobotState.msg"
  "msg/PheromoneDeposit.msg"
  "msg/Chirp.msg"
  "msg/RobotStatus.msg"
  "msg/WorldStatus.msg"
  "msg/SwarmGroundTruth.msg"
  "msg/Step.msg"
  "msg/StepCommand.msg"
  "msg/StepCommands.msg"
  "msg/SensorFrame.msg"
  "srv/Link.srv"
  DEPENDENCIES builtin_interfaces geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
