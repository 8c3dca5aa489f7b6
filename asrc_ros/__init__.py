"""asrc_ros: Adaptive Switching-gain based Robust Control for a simulated Pioneer 3 on ROS 2."""

__version__ = '0.1.0'
