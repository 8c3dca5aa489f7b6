"""The ROS 2 nodes of asrc_ros: thin wrappers over asrc_ros.core."""
