"""Helpers shared by the command-line tools."""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ['config_dirs', 'config_path', 'fail', 'add_run_arguments']


def config_dirs() -> list[Path]:
    """Where shipped parameter files live: the source tree, then the install prefixes."""
    here = Path(__file__).resolve()
    dirs = [here.parents[2] / 'config',                        # the source tree
            Path(sys.prefix) / 'share' / 'asrc_ros' / 'config']
    # the prefix this copy is installed under: <prefix>/lib/pythonX.Y/site-packages/asrc_ros
    for parent in here.parents:
        if parent.name == 'lib':
            dirs.append(parent.parent / 'share' / 'asrc_ros' / 'config')
            break
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / 'share' / 'asrc_ros' / 'config')
    return dirs


def config_path(name: str) -> Path:
    """
    Resolve a parameter file: an existing path as is, else a bare name such as ``asrc1``.

    A name that is found nowhere is returned unchanged, so the reader reports it.
    """
    path = Path(name)
    if path.exists() or os.sep in name or '/' in name:
        return path
    file = name if name.endswith(('.yaml', '.yml')) else f'{name}.yaml'
    for d in config_dirs():
        if (d / file).is_file():
            return d / file
    return path


def add_run_arguments(ap) -> None:
    """Add the options ``asrc_run`` and ``asrc_experiment`` share."""
    ap.add_argument('--params-file', action='append', default=[], metavar='FILE',
                    help='ROS 2 parameter file (repeatable; later files win). A bare name '
                         '(asrc1, asmc, pioneer3 ...) is looked up in the installed config/.')
    ap.add_argument('--duration', type=float, default=60.0, metavar='S',
                    help='simulated seconds (default 60, the paper\'s run)')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE', dest='overrides',
                    help='override one parameter by its nested name (repeatable), e.g. '
                         'asrc.varpi=0.3 or pioneer3.payload_mass=0.0; NODE.NAME=VALUE for a '
                         'name of both nodes, e.g. asrc_simulator.rate_hz=100.0')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    ap.add_argument('--out', metavar='DIR',
                    help='write timeseries.csv (every signal) and metrics.json into DIR')
    ap.add_argument('--paper', action='store_true',
                    help='run every run of the paper (ASRC1, the varpi sweep, ASRC2, ASMC) and '
                         'compare with Table 3')


def fail(prog: str, message: str, code: int = 2) -> int:
    """Print ``prog: error: message`` on one line to stderr; return the exit code."""
    print(f'{prog}: error: {message}', file=sys.stderr)
    return code
