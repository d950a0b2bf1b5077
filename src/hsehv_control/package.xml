<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hsehv_control</name>
  <version>0.1.0</version>
  <description>Active guide control of a high-speed elevator car: passive, skyhook, LQG and rail-map feedforward controllers designed from a given car, their evaluation on the 2-DOF plant with actuators and noisy sensors, and their tuning (pymoo).</description>
  <maintainer email="maintainers@hsehv.org">hsehv maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hsehv_core</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>hsehv_ros</exec_depend>
  <exec_depend>hsehv_msgs</exec_depend>
  <exec_depend>hsehv_sim</exec_depend>
  <exec_depend>hsehv_analysis</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-pymoo-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
