<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>isac_common</name>
  <version>0.1.0</version>
  <description>The pure core every isac-uav package shares, importing no rclpy: parameter specs, the system model, slot inboxes, the topic contract, CDR codecs.</description>
  <maintainer email="isac-uav-maintainers@users.noreply.github.com">isac-uav maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>ament_index_python</depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
