<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>acls_report</name>
  <version>0.1.0</version>
  <description>The run report of one landing (table, figures, page), read from its recording alone, without ROS.</description>
  <maintainer email="maintainers@acls-project.org">ACLS maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>acls_graph</exec_depend>
  <exec_depend>acls_sim</exec_depend>
  <exec_depend>acls_control</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
