"""
The commands' entry points (``asrc_run`` ... ``asrc_simulator``): Ctrl-C from the first line.

A command's module imports rclpy, numpy or the core at its top, for up to half a second: a
SIGINT then (a launch stopping a node that is still starting, an early Ctrl-C) would print
Python's KeyboardInterrupt traceback. Each entry point imports its module inside a handler: a
node stopped that early ends quietly with 0, as :func:`~asrc_ros.nodes.common.spin_nodes`
does once it runs; a tool prints ``NAME: error: interrupted`` and ends with 130, as each
tool's ``main`` does. ``python -m asrc_ros.entry NAME ARGS...`` runs one by its name (what
``ros2 run`` starts, ``resource/exec/``).
"""

from __future__ import annotations

import importlib
import sys
from typing import Callable

__all__ = ['COMMANDS', 'entry']

#: command: (its module, whether it is a node)
COMMANDS = {
    'asrc_run': ('asrc_ros.cli.run', False),
    'asrc_experiment': ('asrc_ros.cli.experiment', False),
    'asrc_recover': ('asrc_ros.cli.recover', False),
    'asrc_analyze': ('asrc_ros.cli.analyze', False),
    'asrc_player': ('asrc_ros.cli.player', False),
    'asrc_whatif': ('asrc_ros.cli.whatif', False),
    'asrc_sweep': ('asrc_ros.cli.sweep', False),
    'asrc_controller': ('asrc_ros.nodes.controller', True),
    'asrc_simulator': ('asrc_ros.nodes.simulator', True),
    'asrc_composed': ('asrc_ros.nodes.composed', True),
    'asrc_recorder': ('asrc_ros.nodes.recorder', True),
    'asrc_live': ('asrc_ros.nodes.live', True),
}


def entry(name: str) -> Callable[[], int]:
    """Return the entry point of command ``name`` (a key of :data:`COMMANDS`)."""
    module, node = COMMANDS[name]

    def main() -> int:
        try:
            return importlib.import_module(module).main()
        except KeyboardInterrupt:
            if node:
                return 0
            print(f'{name}: error: interrupted', file=sys.stderr)
            return 130
    main.__name__ = main.__qualname__ = name
    return main


# the console scripts' targets (setup.py: asrc_run = asrc_ros.entry:asrc_run ...)
globals().update({name: entry(name) for name in COMMANDS})


if __name__ == '__main__':
    if len(sys.argv) < 2 or sys.argv[1] not in COMMANDS:
        print(f'asrc_ros.entry: error: give a command: {", ".join(COMMANDS)}', file=sys.stderr)
        sys.exit(2)
    command = sys.argv.pop(1)
    sys.exit(entry(command)())
