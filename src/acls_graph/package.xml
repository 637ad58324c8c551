<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>acls_graph</name>
  <version>0.1.0</version>
  <description>What every node and tool of the acls landing graph shares: the topic table, declared settings, run bags (MCAP + rosbag2 metadata), the rclpy node runtime.</description>
  <maintainer email="maintainers@acls-project.org">ACLS maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- pip only (no rosdep key used; pinned in requirements-core.txt): mcap, rosbags -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
