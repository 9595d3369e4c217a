<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>archie_bags</name>
  <version>0.1.0</version>
  <description>rosbag2 recording, replay and bag info for the Archie suite (rosbags; mcap and sqlite3).</description>
  <maintainer email="archie-dev@example.com">Archie developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>archie_interfaces</exec_depend>
  <exec_depend>archie_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-rosbags</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-ruamel.yaml</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
