<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mrfob_control</name>
  <version>0.1.0</version>
  <description>Force controller for series-elastic actuators: PD plus the Model Reference Friction Observer (MR-FOB) and the baselines it is compared with, live-tunable and passivity-checked; the ROS-free control core and the node plumbing every mrfob node shares. All a robot computer needs besides mrfob_interfaces.</description>
  <maintainer email="mrfob-dev@example.org">mrfob developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>mrfob_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-control-pip</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
