<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uhlm_ros</name>
  <version>0.1.0</version>
  <description>
    ROS 2 node suite for the Unsupervised Hybrid Learning Model (UHLM, Gavrilov and Lee):
    MLP-ART-RL controller, award critic, pymunk 2D simulator and a pure numpy model library.
  </description>
  <maintainer email="dev@uhlm-ros.invalid">uhlm_ros developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <!-- uhlm_ros/graph/bag.py: the .msg definitions for run.mcap's schemas (mcap itself, which
       writes the file, has no rosdep key: pip, like pymunk below) -->
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- pymunk and mcap have no rosdep key; install them with pip (see requirements.txt). The optional
       extras [dask], [gym] and [viz] (foxglove-sdk: the live view of uhlm-graph) are pip-only too.
       tf2_msgs is used where installed (the sim then publishes tf) and not required. -->

  <!-- What the tests import or run (pytest.ini's timeout needs pytest-timeout, test/test_lint.py
       runs flake8 with the import-order plugin). test/test_packaging.py checks both lists
       against the imports. -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-flake8</test_depend>
  <test_depend>python3-flake8-import-order</test_depend>
  <test_depend>python3-websocket</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
