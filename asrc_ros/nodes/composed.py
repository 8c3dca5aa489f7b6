"""
``asrc_composed``: the simulator and the controller in one process, on one executor.

ROS 2's answer to a loop whose round trip must be short is composition: nodes that talk at
a high rate run in one process. ``asrc_simulator`` and ``asrc_controller`` are the same nodes
as ever (names, topics, services, parameters, ``ros2 param``, ``ros2 lifecycle``); they share
one executor thread, so a JointState and the command that answers it never wait for another
process to be scheduled; Fast DDS delivers between them in the process. Use it with
``--executor events`` (the launch file's ``composed:=true`` does): at 1 kHz it leaves a few
times fewer periods without their answer than two processes (docs/performance.md); with the
SingleThreadedExecutor, which waits on both nodes' wait sets in one thread, more.

Usage::

    ros2 run asrc_ros asrc_composed --executor events --ros-args -p rate_hz:=1000.0

A params file's ``asrc_simulator`` and ``asrc_controller`` sections go to their node, ``-p``
to both (as to every node of a process); ``-r __node:=...`` would rename both and is refused.
"""

from __future__ import annotations

import sys

from .common import spin_nodes

__all__ = ['main']


def main(args=None) -> int:
    """Entry point of ``asrc_composed`` (``ros2 run asrc_ros asrc_composed``)."""
    from .controller import AsrcController
    from .simulator import AsrcSimulator
    argv = list(sys.argv if args is None else args)
    if any(a.startswith('__node:=') or a.startswith('__name:=') for a in argv):
        print('asrc_composed: error: -r __node:=NAME would give both nodes one name; remap '
              'their namespace (-r __ns:=/robot) or run asrc_simulator and asrc_controller '
              'apart', file=sys.stderr)
        return 2
    return spin_nodes('asrc_composed', (AsrcSimulator, AsrcController), argv)


if __name__ == '__main__':
    sys.exit(main())
