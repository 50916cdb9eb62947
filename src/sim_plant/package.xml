<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sim_plant</name>
  <version>0.1.0</version>
  <description>Simulated needle rig: CiA 402 drives on a python-can bus, the true tip through model (1), a simulated 5-DOF tracker.</description>
  <maintainer email="needle-steering@example.invalid">Needle steering team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>needle_common</exec_depend>
  <exec_depend>needle_model</exec_depend>
  <exec_depend>needle_steering_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>robot_driver</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-can</exec_depend>
  <exec_depend>python3-can-remote</exec_depend>
  <exec_depend>python3-canopen</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
