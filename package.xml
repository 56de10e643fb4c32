<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>headneck_ros</name>
  <version>0.1.0</version>
  <description>3-DOF head-neck impact dynamics (differential transform method) streamed as ROS 2 joint states, recorded to rosbag2 and analysed for head-injury metrics.</description>
  <maintainer email="headneck@example.com">headneck_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- The nodes and the launch file. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- The standard interfaces on the topics and services. -->
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- The core: model, solvers (numba kernels), plots, bag I/O (rosbags). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- Palette PNGs of the study figures (Pillow, which matplotlib already needs). -->
  <exec_depend>python3-pil</exec_depend>
  <!-- DataFrames of the Python API (headneck_ros.simulate) and of the sweeps. -->
  <exec_depend>python3-pandas</exec_depend>
  <!-- Sweeps: progress bar (rosdep key python3-tqdm); Dask clusters, Parquet files and Sobol
       indices have no rosdep key in ros/rosdistro (rosdep/python.yaml), so they are the pip
       keys a local rosdep source would define; requirements.txt pins them. -->
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-dask-pip</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>
  <exec_depend>python3-salib-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>ament_copyright</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-sympy</test_depend>
  <test_depend>python3-mpmath</test_depend>
  <!-- The independent MCAP reader of the tests (it brings the mcap package). -->
  <test_depend>mcap-ros2-support</test_depend>
  <test_depend>python3-colcon-common-extensions</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
