"""
``asrc_whatif BAG --params-file FILE --out NEWBAG``: the torques other gains would have commanded.

Examples
--------
::

    asrc_whatif bags/run1 --params-file asrc1 --set asrc.varpi=0.1 --out bags/run1-varpi01
    asrc_whatif bags/run1 --params-file asmc --out bags/run1-asmc --json
    asrc_analyze bags/run1-varpi01

Reads the recorded ``/joint_states`` of ``BAG`` and feeds every sample, offline (no ROS graph,
deterministic), to the :class:`asrc_ros.core.loop.session.ControlSession` that ``asrc_controller``
runs (``publish_on: joint_state``), built from the parameter files and ``--set`` overrides: the
same object, so the wheels are read by the same names, the same samples are refused, skipped,
re-anchored or answered again (lockstep resends), exactly as the node did. With the recorded
run's own parameters the result is the recorded ``/wheel_torques``, to the last bit.

``NEWBAG`` holds the recorded ``/joint_states`` (and ``/ground_truth`` if the bag has it), each
at its recorded log time, and what the controller would have published, at the log time of
the sample it answers: ``/wheel_torques`` (std_msgs/Float64MultiArray, layout label
``wheel <sec>.<nanosec>``), ``/asrc_controller/state`` (sensor_msgs/JointState, names the
session's ``signal_names``, as the node publishes them) and ``desired_joint_states``, so
``asrc_analyze NEWBAG`` gives the what-if RMS |tau| and adaptive gains.

This is an open-loop replay: the what-if torques do not move the recorded robot. The wheel
angles, and so ``E_p`` from ``NEWBAG``, are the recorded run's; only the commands, the errors'
filtered signals and the adaptive gains are the other controller's answers to that motion.
A run recorded with ``publish_on: timer``, live parameter changes, ``~/reset`` or
``~/enable`` calls is replayed as if none of these happened.

Prints the recorded and the what-if RMS |tau| (over the answered samples; watchdog zeros are
left out) and the largest difference of the two commands of a sample.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Sequence

from ..analysis.whatif import Summary, WhatIfError, recorded_parameters, whatif
from ..core.config.files import apply_override, config_path, load_params
from ..core.params.errors import AsrcError
from .common import fail

__all__ = ['main']

PROG = 'asrc_whatif'


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[1].strip())
    ap.add_argument('bag', type=Path, metavar='BAG', help='recorded run (rosbag2 directory)')
    ap.add_argument('--params-file', action='append', default=[], metavar='FILE',
                    help='ROS 2 parameter file of the what-if controller (repeatable; later '
                         'files win). A bare name (asrc1, asmc ...) is looked up in config/. '
                         'Default: the recorded run\'s own parameters (from metadata.yaml).')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE', dest='overrides',
                    help='override one parameter (repeatable), e.g. asrc.varpi=0.1')
    ap.add_argument('--out', type=Path, required=True, metavar='NEWBAG',
                    help='bag directory to create')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    return ap


def _report(s: Summary) -> str:
    def num(x: float, fmt: str) -> str:
        return '-' if math.isnan(x) else format(x, fmt)
    extra = ''.join(f', {n} {what}' for n, what in ((s.repeats, 'repeated'),
                                                    (s.rejected, 'refused')) if n)
    lines = [f'{s.out}: {s.samples} samples answered by {s.controller}{extra}',
             f'RMS |tau|: recorded {num(s.rms_tau_recorded, ".4f")}, what-if '
             f'{num(s.rms_tau_whatif, ".4f")}']
    if s.matched:
        lines.append(f'max |tau_whatif - tau_recorded|: {num(s.max_tau_difference, ".4g")} '
                     f'({s.matched} samples of the recorded {s.recorded_from})')
    return '\n'.join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``asrc_whatif``."""
    args = _parser().parse_args(argv)
    try:
        params = load_params([config_path(f) for f in args.params_file]) if args.params_file \
            else recorded_parameters(args.bag)
        for text in args.overrides:
            apply_override(params, text)
        summary = whatif(args.bag, params, args.out, {
            'params_files': list(args.params_file), 'set': list(args.overrides),
            'asrc_controller': {'ros__parameters': params['asrc_controller']}}, PROG)
    except (AsrcError, WhatIfError) as exc:
        return fail(PROG, str(exc))
    except KeyboardInterrupt:
        return fail(PROG, 'interrupted', 130)
    print(json.dumps(summary.as_dict(), sort_keys=True) if args.json else _report(summary))
    return 0


if __name__ == '__main__':
    sys.exit(main())
