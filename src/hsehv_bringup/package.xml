<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hsehv_bringup</name>
  <version>0.1.0</version>
  <description>Launch file and the end-to-end study of hsehv: simulate, analyse, optimise, verify over the ROS graph.</description>
  <maintainer email="maintainers@hsehv.org">hsehv maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hsehv_core</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>hsehv_msgs</exec_depend>
  <exec_depend>hsehv_sim</exec_depend>
  <exec_depend>hsehv_analysis</exec_depend>
  <exec_depend>hsehv_opt</exec_depend>
  <exec_depend>hsehv_control</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <exec_depend>hsehv_ros</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
