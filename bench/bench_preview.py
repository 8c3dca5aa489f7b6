"""
Benchmark of the preview (a gain predicted before it is set); prints figures, asserts nothing.

1. one prediction of ``--horizon`` seconds from a running state of the robot (ASRC1, 50 Hz)
   in-process, on the compiled loop and on the Python loop, side by side: milliseconds
   (median and range of ``--repeat``) and their ratio;
2. what ``~/preview`` does for one request: the state copied, both predictions (the current
   values and a candidate) in the worker process, the reply: milliseconds round trip through
   :class:`asrc_ros.core.loop.preview.Predictor` (the node adds its DDS service round trip);
3. the same for the two-link arm at 1 kHz (the Python loop: no compiled arm yet).

Run: ``.venv/bin/python bench/bench_preview.py [--horizon 10] [--repeat 20]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..'))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'test'))

from asrc_ros.core.loop.preview import LoopState, model_values, run_from  # noqa: E402
from asrc_ros.predictor import Predictor  # noqa: E402
from asrc_ros.core.config.schema import validate  # noqa: E402
from test_preview import running  # noqa: E402


def timed(fn, repeat: int) -> list[float]:
    fn()                                                   # warm: kernels loaded
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(1e3 * (time.perf_counter() - t0))
    return out


def show(what: str, ms: list[float]) -> float:
    med = statistics.median(ms)
    print(f'{what:<58} {med:8.2f} ms  ({min(ms):.2f}-{max(ms):.2f})')
    return med


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--horizon', type=float, default=10.0)
    ap.add_argument('--repeat', type=int, default=20)
    args = ap.parse_args()
    for files, samples, label in ((('pioneer3', 'asrc1'), 600, 'robot, 50 Hz'),
                                  (('arm2',), 2000, 'arm, 1 kHz')):
        controller, session, monitor, _ = running(files, samples)
        model = model_values(session.config)
        candidate = validate('asrc_controller', {**controller, 'asrc.varpi': 0.1})
        state = LoopState.of(session, monitor)
        print(f'{label}: {args.horizon:g} s ahead')
        repeat = args.repeat if 'robot' in label else max(2, args.repeat // 10)
        fast = show('  one prediction, in-process, compiled where it applies',
                    timed(lambda: run_from(state, model, args.horizon), repeat))
        if 'robot' in label:
            slow = show('  one prediction, in-process, the Python loop',
                        timed(lambda: run_from(state, model, args.horizon, compiled=False),
                              repeat))
            print(f'  {"compiled / Python":<56} {fast / slow:8.3f}')
        predictor = Predictor()
        try:
            show('  a request: state copied, both predictions in the worker',
                 timed(lambda: predictor.predict(LoopState.of(session, monitor, copies=False),
                                                 model, args.horizon, candidate), repeat))
        finally:
            predictor.close()


if __name__ == '__main__':
    main()
