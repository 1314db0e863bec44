cmake_minimum_required(VERSION 3.16)
project(scara_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(action_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "srv/SolveIK.srv"
  "srv/SolveFK.srv"
  "srv/ComputeJacobian.srv"
  "srv/Step.srv"
  "srv/SetPayload.srv"
  "action/MoveJoints.action"
  "action/MoveToPose.action"
  "action/MoveLinear.action"
  DEPENDENCIES action_msgs builtin_interfaces geometry_msgs sensor_msgs
)

include("${CMAKE_CURRENT_SOURCE_DIR}/cmake/wheel_python_targets.cmake")

ament_export_dependencies(rosidl_default_runtime)
ament_package()
