cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

# The message interfaces of ROS 2 Jazzy's tf2_msgs (ros2/geometry2, branch jazzy),
# built here because the PyPI wheels of Jazzy have no tf2_msgs: same package name,
# type names and fields, hence the same type hashes (test/test_tf2_msgs.py), so
# RViz, Foxglove and a Jazzy install recognise /tf and /tf_static.  Only the
# messages: the FrameGraph service and LookupTransform action (tf2's buffer
# server) are not used here.  With a sourced Jazzy install that provides
# tf2_msgs, scripts/setup.sh skips this package (docs/setup.md).

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TF2Error.msg"
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

# The PyPI wheels' include-directory workaround of src/uav_ugv_msgs/CMakeLists.txt
# (one copy of the module, shared by the workspace's interface packages).
include("${CMAKE_CURRENT_LIST_DIR}/../uav_ugv_msgs/cmake/fix_wheel_include_dirs.cmake")

ament_export_dependencies(rosidl_default_runtime)
ament_package()
