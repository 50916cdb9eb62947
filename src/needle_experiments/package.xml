<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>needle_experiments</name>
  <version>0.1.0</version>
  <description>Experiment and rig tooling: send_goal, retract, experiment runner, reports, latency benchmark, curvature calibration.</description>
  <maintainer email="needle-steering@example.invalid">Needle steering team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>needle_common</exec_depend>
  <exec_depend>needle_model</exec_depend>
  <exec_depend>needle_bag_tools</exec_depend>
  <exec_depend>needle_steering_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>unique_identifier_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>rosbags</exec_depend>
  <exec_depend>robot_driver</exec_depend>
  <exec_depend>sim_plant</exec_depend>
  <exec_depend>needle_estimator</exec_depend>
  <exec_depend>needle_controller</exec_depend>
  <exec_depend>needle_bringup</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
