<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bag_tools</name>
  <version>0.1.0</version>
  <description>Bag recorder node (raw CDR, crash-safe flushing) and the bag-tools analysis command.</description>
  <maintainer email="acm@example.invalid">ACM project</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>acm_vehicle_model</exec_depend>
  <exec_depend>acm_ros</exec_depend>  <!-- the node only -->
  <exec_depend>driver_scenarios</exec_depend>
  <exec_depend>rclpy</exec_depend>  <!-- the recorder node; bag-tools needs no ROS -->
  <exec_depend>rosidl_runtime_py</exec_depend>
  <!-- PyPI (requirements.txt); rosdep key python3-rosbags where available -->
  <exec_depend>python3-rosbags</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
