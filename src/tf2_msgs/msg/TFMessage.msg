# A batch of transforms, as published on /tf and /tf_static (interface of ROS 2
# Jazzy's tf2_msgs, ros2/geometry2 branch jazzy: same field, so the same RIHS01 hash).
geometry_msgs/TransformStamped[] transforms
