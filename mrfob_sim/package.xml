<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mrfob_sim</name>
  <version>0.1.0</version>
  <description>Simulated series-elastic actuator (motor inertia, friction: viscous, Coulomb, Stribeck, LuGre; series spring) and virtual environment actuator for the MR-FOB stack.</description>
  <maintainer email="mrfob-dev@example.org">mrfob developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>mrfob_interfaces</exec_depend>
  <exec_depend>mrfob_control</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <!-- The arm plant (mrfob_sim.core.arm); pinned in requirements/python.txt. -->
  <exec_depend>python3-mujoco-pip</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
