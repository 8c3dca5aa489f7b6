"""
Typed errors of the ROS-free core.

Every error carries the offending value and the constraint it broke, so a command-line tool or a
ROS parameter callback can print one precise line instead of a traceback.
"""

from __future__ import annotations

__all__ = ['AsrcError', 'ParameterError', 'InputError', 'ConfigError']


class AsrcError(Exception):
    """Base class of every error raised by :mod:`asrc_ros.core`."""


class ParameterError(AsrcError, ValueError):
    """
    A parameter value breaks its constraint.

    Parameters
    ----------
    name : str
        The parameter's name, as in the parameter files (``varpi``, ``gamma0`` ...).
    value : object
        The offending value.
    constraint : str
        What the value must satisfy, in words (``must be > 0``).

    """

    def __init__(self, name: str, value: object, constraint: str) -> None:
        self.name = name
        self.value = value
        self.constraint = constraint
        super().__init__(f'{name} = {value!r}: {constraint}')


class InputError(AsrcError, ValueError):
    """A per-sample input (error vector, time step, torque) is malformed or not finite."""


class ConfigError(AsrcError, ValueError):
    """A parameter file or a command-line override cannot be read."""
