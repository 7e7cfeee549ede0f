<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>acm_ros</name>
  <version>0.1.0</version>
  <description>The ROS 2 side every ACM node shares: the core's wire values in standard messages (messages), the same as raw CDR (codecs), the node runtime (runtime: run_node, parameters, QoS) and the run guard (guard).</description>
  <maintainer email="acm@example.invalid">ACM project</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>acm_vehicle_model</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
