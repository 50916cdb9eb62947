<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>needle_model</name>
  <version>0.1.0</version>
  <description>Pure kinematic model of a bevel-tipped needle: unicycle model (1), closed form (7)-(9), tip error (2)-(3); the true needle of the sim and studies (windup, curvature along the path).</description>
  <maintainer email="needle-steering@example.invalid">Needle steering team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
