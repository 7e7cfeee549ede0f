<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>acm_corner_modules</name>
  <version>0.1.0</version>
  <description>Active corner module ROS 2 nodes (one per wheel corner).</description>
  <maintainer email="acm@example.invalid">ACM project</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>acm_vehicle_model</exec_depend>
  <exec_depend>acm_ros</exec_depend>  <!-- the node only -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
