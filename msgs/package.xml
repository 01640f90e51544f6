<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- The ROS 2 interface package linematch_msgs. The same folder is the Rust crate
     linematch-msgs (Cargo.toml), which serialises against these very files
     (include_str! in src/linematch_msgs.rs); colcon builds only what
     CMakeLists.txt names. -->
<package format="3">
  <name>linematch_msgs</name>
  <version>0.1.0</version>
  <description>LineMatch's own messages and action: scan bookkeeping (ScanEvent, FrameInfo), the inspection verdict (InspectionVerdict, Metric) and the Scan action.</description>

  <maintainer email="maintainers@users.noreply.linematch.example">LineMatch maintainers</maintainer>

  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <!-- std_msgs/Header in ScanEvent, FrameInfo and InspectionVerdict; its stamp is a
       builtin_interfaces/Time. -->
  <depend>std_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <!-- The Scan action; Jazzy's rosidl adds it by itself, Humble's tutorial lists it. -->
  <depend>action_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
