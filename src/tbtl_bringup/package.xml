<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tbtl_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the tbtl system: the one parameter file of all nodes and the system launch file.</description>
  <maintainer email="tbtl@example.org">tbtl developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>

  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>tbtl_sim</exec_depend>
  <exec_depend>tbtl_policy</exec_depend>
  <exec_depend>tbtl_learner</exec_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
