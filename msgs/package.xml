<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>eots_msgs</name>
  <version>0.1.0</version>
  <description>Line-of-sight error, jitter statistics and PSD messages of the eots-los gimbal stabilization toolkit.</description>

  <maintainer email="eots-los@users.noreply.github.com">eots-los maintainers</maintainer>

  <license>Apache-2.0</license>

  <url type="repository">https://github.com/eots-los/eots-los</url>

  <buildtool_depend>ament_cmake</buildtool_depend>

  <build_depend>rosidl_default_generators</build_depend>

  <depend>std_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
