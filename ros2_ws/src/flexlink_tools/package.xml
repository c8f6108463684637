<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>flexlink_tools</name>
  <version>0.1.0</version>
  <description>Tools around the flexlink nodes: command generator (a stand-in controller), MCAP recorder and replay, bag analysis and shaper tuning.</description>
  <maintainer email="flexlink-dev@example.com">flexlink developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>flexlink_msgs</exec_depend>
  <exec_depend>flexlink_common</exec_depend>
  <exec_depend>flexlink_shaper</exec_depend>
  <exec_depend>flexlink_sim</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- rosdep's key for rosbags installs it from PyPI (pip) -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- no rosdep key installs the mcap library alone: this pip key's package requires mcap,
       and mcap requires zstandard (bag recovery imports both) -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- not imported by the package: the figures of scripts/flexlink (plot, sweep) -->
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
