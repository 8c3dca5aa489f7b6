"""
The ROS-free core of asrc_ros: control laws, plant, trajectories, odometry and metrics.

Imports numpy (and PyYAML for parameter files) only; never rclpy.
"""

from .errors import AsrcError, ConfigError, InputError, ParameterError
from .laws import (AsmcLaw, AsmcParams, AsrcLaw, AsrcParams, Branch, PidLaw, PidParams,
                   law_params, make_law)
from .plant import Pioneer3, PlantParams, mass_matrix, mass_properties
from .trajectories import Circle, LawnMower, Straight, make_trajectory

__all__ = [
    'AsrcError', 'ConfigError', 'InputError', 'ParameterError', 'AsmcLaw', 'AsmcParams',
    'AsrcLaw', 'AsrcParams', 'Branch', 'PidLaw', 'PidParams', 'law_params', 'make_law',
    'Pioneer3', 'PlantParams', 'mass_matrix', 'mass_properties', 'Circle', 'LawnMower',
    'Straight', 'make_trajectory',
]
