<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hsehv_core</name>
  <version>0.1.0</version>
  <description>What every hsehv package shares, without ROS: the exit-2 command-line parser and argument types, input and output path checks, the one-line error, JSON-ready numbers, table I/O, progress lines, the Dask client, the 1 mg constant.</description>
  <maintainer email="maintainers@hsehv.org">hsehv maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-pyarrow</exec_depend>
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
