<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>passive_compensation_ros</name>
  <version>0.1.0</version>
  <description>
    Passive compensation of nonlinear robot dynamics (Duindam, Stramigioli, Scherpen, IEEE T-RA 2004):
    a power-continuous curve-tracking controller, a simulated two-link arm, MCAP recording and replay.
  </description>
  <maintainer email="maintainers@passive-compensation-ros.invalid">passive_compensation_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <!-- Recording, replay and plots also need the PyPI packages mcap and mcap-ros2-support (see the
       README: no rosdep key is known to us for them, so they are not listed here). The study
       command needs dask[distributed], pyarrow and tqdm from PyPI, for the same reason. -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- Also for the tests, from PyPI (no rosdep key known to us): rosbags (an independent rosbag2
       reader that cross-checks the recordings) and example-robot-data (the UR5 and Panda URDFs of the
       benchmark): `pip install rosbags==0.11.9 example-robot-data==6.0.0`. Without them those tests
       skip, saying so. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
