"""asrc_ros: Adaptive Switching-gain based Robust Control for a simulated Pioneer 3 on ROS 2."""

import os

__version__ = '0.2.0'

# Every process of the project keeps DDS discovery on this machine unless the user chose
# otherwise; rcl reads the variable when a context is initialized, so this must come first.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

# ... and on loopback alone: rmw_fastrtps's own LOCALHOST binds UDP on every interface, so the
# range LOCALHOST becomes this package's Fast DDS profile (asrc_ros/dds.py, docs/security.md)
from .dds import localhost_profile  # noqa: E402

localhost_profile(os.environ)
