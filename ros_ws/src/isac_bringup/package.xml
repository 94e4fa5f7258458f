<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>isac_bringup</name>
  <version>0.1.0</version>
  <description>Launch file, whole-graph run, MCAP record and replay for the isac-uav graph.</description>
  <maintainer email="isac-uav-maintainers@users.noreply.github.com">isac-uav maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>isac_common</depend>
  <depend>isac_experiments</depend>
  <depend>isac_ros</depend>
  <depend>isac_sensing</depend>
  <depend>isac_tracker</depend>
  <depend>isac_planner</depend>
  <depend>isac_sim</depend>
  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>lifecycle_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>ament_index_python</depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2bag</exec_depend>
  <exec_depend>rosbag2_storage_mcap</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
