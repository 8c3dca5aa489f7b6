"""
DDS on this machine only: the Fast DDS profile behind ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.

rmw_fastrtps (Jazzy) meets LOCALHOST with transports of its own: to whatever the XML profile
says it adds a UDPv4 transport without an interface allowlist and a metatraffic locator on
any address, so every process still binds UDP sockets on 0.0.0.0 and on the machine's
interface address. With the range ``SYSTEM_DEFAULT`` it adds nothing and the default XML
profile rules.
So, where the range is LOCALHOST, :func:`localhost_profile` points
``FASTRTPS_DEFAULT_PROFILES_FILE`` at ``config/fastdds_localhost.xml`` (shared memory and UDP on
127.0.0.1 alone; discovery by unicast to 127.0.0.1) and sets the range to SYSTEM_DEFAULT, for
rmw_fastrtps to leave the profile alone. Importing :mod:`asrc_ros` does it for its own process
(before rclpy initializes, as the variables are read then) and hence for the processes it
starts; ``python -c 'from asrc_ros.dds import main; main()'`` prints the same as shell
``export`` lines, for ``ros2`` commands started from a shell (``scripts/venv.sh`` evaluates
them).

It leaves everything as it is when the user chose otherwise: a range other than LOCALHOST
(SUBNET: multi-host use, unchanged), ``ROS_STATIC_PEERS`` (peers on other hosts), a profile file
of the user's own, another RMW implementation. A process that inherited this profile where it
does not apply (a test that sets SUBNET or static peers for its child) gets it taken away.
"""

from __future__ import annotations

import os
import shlex
import sys
from pathlib import Path
from typing import MutableMapping

__all__ = ['PROFILE_NAME', 'RANGE', 'PROFILE_VAR', 'profile_path', 'is_ours',
           'localhost_profile']

PROFILE_NAME = 'fastdds_localhost.xml'
RANGE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
PROFILE_VAR = 'FASTRTPS_DEFAULT_PROFILES_FILE'
_FASTRTPS = ('', 'rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')


def profile_path() -> Path | None:
    """Return the shipped profile (the source tree's, else an install prefix's), or None."""
    here = Path(__file__).resolve()
    dirs = [here.parents[1] / 'config', Path(sys.prefix) / 'share' / 'asrc_ros' / 'config']
    for parent in here.parents:             # <prefix>/lib/pythonX.Y/site-packages/asrc_ros
        if parent.name == 'lib':
            dirs.append(parent.parent / 'share' / 'asrc_ros' / 'config')
            break
    for d in dirs:
        if (d / PROFILE_NAME).is_file():
            return d / PROFILE_NAME
    return None


def is_ours(value: str | None) -> bool:
    """Return whether a ``FASTRTPS_DEFAULT_PROFILES_FILE`` value is this profile (any copy)."""
    if not value:
        return False
    path, mine = Path(value), profile_path()
    if mine is None or path.name != PROFILE_NAME:
        return False
    try:
        return path.resolve() == mine.resolve() or path.read_bytes() == mine.read_bytes()
    except OSError:
        return False


def localhost_profile(env: MutableMapping[str, str]) -> bool:
    """
    Apply the loopback-only profile to ``env`` where the range is LOCALHOST; return whether.

    Idempotent: an environment it already set up stays as it is (the range then reads
    SYSTEM_DEFAULT, with this profile). See the module's docstring for when it applies.
    """
    ours = is_ours(env.get(PROFILE_VAR))
    wanted = env.get(RANGE, '')
    if ours and wanted == 'SYSTEM_DEFAULT':
        wanted = 'LOCALHOST'                   # set up by us before: still LOCALHOST
    mine = profile_path()
    applies = (wanted == 'LOCALHOST' and mine is not None
               and not env.get('ROS_STATIC_PEERS', '').strip()
               and env.get('RMW_IMPLEMENTATION', '') in _FASTRTPS
               and (ours or not env.get(PROFILE_VAR)))
    if applies:
        env[PROFILE_VAR] = str(mine)
        env[RANGE] = 'SYSTEM_DEFAULT'
    elif ours:                                 # inherited where it does not apply
        del env[PROFILE_VAR]
        env[RANGE] = wanted
    return applies


def main() -> int:
    """Print the ``export`` lines of :func:`localhost_profile` for a shell to evaluate."""
    env = dict(os.environ)          # importing asrc_ros has applied it to ours already
    for name in (RANGE, PROFILE_VAR):
        if name in env:
            print(f'export {name}={shlex.quote(env[name])}')
        else:
            print(f'unset {name}')
    return 0
