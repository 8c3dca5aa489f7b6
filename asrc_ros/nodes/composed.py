"""
``asrc_composed``: the simulator and the controller in one process, on one executor.

ROS 2's answer to a loop whose round trip must be short is composition: nodes that talk at
a high rate run in one process. ``asrc_simulator`` and ``asrc_controller`` are the same nodes
as ever (names, topics, services, parameters, ``ros2 param``, ``ros2 lifecycle``); they share
one executor thread, so a JointState and the command that answers it never wait for another
process to be scheduled. rclpy has no intra-process communication, so this process makes its
own for the loop's two topics (:mod:`asrc_ros.nodes.intra`): the simulator's JointState is
handed to the controller in the simulator's tick, and the command back to the simulator, as
ros2_control's read, update, write; both still go out on DDS whenever a reader outside the
loop (a recorder, ``ros2 topic echo``, Foxglove) has matched, and only then.
``--intra-process off`` leaves the two to Fast DDS (docs/performance.md compares them). Use
it with ``--executor events`` (the launch file's ``composed:=true`` does).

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
    return spin_nodes('asrc_composed', (AsrcSimulator, AsrcController), argv,
                      intra_process=True)


if __name__ == '__main__':
    sys.exit(main())
