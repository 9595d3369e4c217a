<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>archie_analysis</name>
  <version>0.1.0</version>
  <description>Offline analysis of Archie bags: the paper's figures, ZMP margins, torques, tracking, report.</description>
  <maintainer email="archie-dev@example.com">Archie developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>pyarrow</exec_depend>
  <exec_depend>archie_bags</exec_depend>
  <exec_depend>archie_description</exec_depend>
  <exec_depend>archie_dynamics</exec_depend>
  <exec_depend>archie_interfaces</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
