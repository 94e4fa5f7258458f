<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>isac_experiments</name>
  <version>0.1.0</version>
  <description>Experiments on the simulated closed loop: batch Monte-Carlo runs on Dask, the paper figures, the studies, parameter sweeps.</description>
  <maintainer email="isac-uav-maintainers@users.noreply.github.com">isac-uav maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>isac_common</depend>
  <depend>isac_sensing</depend>
  <depend>isac_tracker</depend>
  <depend>isac_planner</depend>
  <depend>isac_sim</depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
