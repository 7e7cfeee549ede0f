<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>acm_vehicle_sim</name>
  <version>0.1.0</version>
  <description>Chassis simulation node and the acm-sim command line launcher.</description>
  <maintainer email="acm@example.invalid">ACM project</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>acm_vehicle_model</exec_depend>
  <exec_depend>acm_ros</exec_depend>  <!-- the node only -->
  <exec_depend>acm_corner_modules</exec_depend>
  <exec_depend>driver_scenarios</exec_depend>
  <exec_depend>yaw_controller</exec_depend>
  <exec_depend>bag_tools</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
