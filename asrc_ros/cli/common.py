"""Helpers shared by the command-line tools."""

from __future__ import annotations

import sys

__all__ = ['fail', 'add_run_arguments']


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
