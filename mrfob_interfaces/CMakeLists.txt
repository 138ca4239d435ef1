cmake_minimum_required(VERSION 3.8)
project(mrfob_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

# Message list kept explicit so that a stray file in msg/ is never built silently.
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ActuatorState.msg"
  "msg/EnvironmentState.msg"
  "msg/TorqueCommand.msg"
  "msg/ControllerState.msg"
  "msg/SimGroundTruth.msg"
  "msg/TorqueReference.msg"
  "msg/ControllerStateArray.msg"
  "msg/SimGroundTruthArray.msg"
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
