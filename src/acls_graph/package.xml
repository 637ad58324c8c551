<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>acls_graph</name>
  <version>0.1.0</version>
  <description>What every node and tool of the acls landing graph shares: the topic table, declared settings, run bags (MCAP + rosbag2 metadata), the rclpy node runtime.</description>
  <maintainer email="maintainers@acls-project.org">ACLS maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- acls_graph.node (the rclpy node framework); the rest of the package is ROS-free -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <!-- the topic table's message types (node.qos.message_class), and the .msg files the recorder stores -->
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>acls_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- recording: pip only (no rosdep key used; pinned in requirements-core.txt): mcap, rosbags -->
  <!-- live view (acls_graph.live, the live_view node): pip only, pinned in requirements-core.txt: foxglove-sdk -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
