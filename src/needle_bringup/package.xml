<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>needle_bringup</name>
  <version>0.1.0</version>
  <description>The sim and rig parameter profiles, the description of the graph, and its bring-up.</description>
  <maintainer email="needle-steering@example.invalid">Needle steering team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>needle_common</exec_depend>
  <exec_depend>needle_steering_msgs</exec_depend>
  <exec_depend>sim_plant</exec_depend>
  <exec_depend>robot_driver</exec_depend>
  <exec_depend>needle_estimator</exec_depend>
  <exec_depend>needle_controller</exec_depend>
  <exec_depend>needle_visualization</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
