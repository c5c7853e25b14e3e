cmake_minimum_required(VERSION 3.8)
project(mtaps_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Action.msg"
  "msg/EnvInfo.msg"
  "msg/EnvState.msg"
  "msg/Feedback.msg"
  "msg/KeyPress.msg"
  "msg/LearnerStatus.msg"
  "msg/PaceControl.msg"
  "msg/TeacherEvent.msg"
  "msg/TeacherTables.msg"
  "msg/Transition.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
