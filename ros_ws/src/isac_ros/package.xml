<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>isac_ros</name>
  <version>0.1.0</version>
  <description>The ROS 2 glue every isac-uav node uses: the slot node base, parameters declared from their specs, QoS from the topic contract, message conversions, the entry-point body.</description>
  <maintainer email="isac-uav-maintainers@users.noreply.github.com">isac-uav maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>isac_common</depend>
  <depend>rclpy</depend>
  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>lifecycle_msgs</depend>
  <depend>rcl_interfaces</depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
