"""Shared test set-up: DDS discovery stays on this machine."""

import os

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
