# The eots_msgs ROS 2 interface package: `colcon build --packages-select eots_msgs`.
# The Rust crate in this directory (eots-msgs) embeds the same msg/*.msg files.
# 3.8 at least; policies of up to 3.31 (what msgs/build-python-types builds with), so that a
# newer CMake does not warn that compatibility with < 3.10 goes away.
cmake_minimum_required(VERSION 3.8...3.31)
project(eots_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/IdentificationSample.msg"
  "msg/ImuBatch.msg"
  "msg/LosError.msg"
  "msg/LosStatistics.msg"
  "msg/PsdFrame.msg"
  DEPENDENCIES builtin_interfaces geometry_msgs std_msgs
)

ament_export_dependencies(rosidl_default_runtime)

ament_package()
