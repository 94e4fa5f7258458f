<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>isac_planner</name>
  <version>0.1.0</version>
  <description>Per-slot secure UAV trajectory design by successive convex approximation (CasADi/IPOPT).</description>
  <maintainer email="isac-uav-maintainers@users.noreply.github.com">isac-uav maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>isac_common</depend>
  <depend>isac_ros</depend>
  <depend>isac_sensing</depend>
  <depend>rclpy</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
