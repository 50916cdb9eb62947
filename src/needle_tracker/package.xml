<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>needle_tracker</name>
  <version>0.1.0</version>
  <description>NDI Aurora tracker over ndicapi: 5-DOF tip and target coil samples, frame time stamps, registration of the tracker frame to needle_base (Sec. IX-B); tracker node.</description>
  <maintainer email="needle-steering@example.invalid">Needle steering team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>needle_common</exec_depend>
  <exec_depend>needle_model</exec_depend>
  <exec_depend>needle_steering_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-ndicapi</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>sim_plant</test_depend>
  <test_depend>needle_bringup</test_depend>
  <test_depend>needle_experiments</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
