# The ROS 2 interface package linematch_msgs (package.xml), built by colcon:
#   cp -r msgs ~/ws/src/linematch_msgs && cd ~/ws && colcon build --packages-select linematch_msgs
# The .msg / .action files are the texts the Rust crate in this folder serialises
# against (include_str!); msgs/tests/interface_package.rs checks this list.
cmake_minimum_required(VERSION 3.8)
project(linematch_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ScanEvent.msg"
  "msg/FrameInfo.msg"
  "msg/Metric.msg"
  "msg/InspectionVerdict.msg"
  "action/Scan.action"
  DEPENDENCIES std_msgs builtin_interfaces geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
