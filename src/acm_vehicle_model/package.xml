<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>acm_vehicle_model</name>
  <version>0.1.0</version>
  <description>The pure core of the ACM simulator (vehicle model, parameters, lockstep kernels, results and metrics), and the graph protocol as plain values (protocol/contract). It imports no ROS package.</description>
  <maintainer email="acm@example.invalid">ACM project</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-mujoco-pip</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
