"""
Which optimizer finds the Pareto front of gain tuning best, for the same number of runs.

Tunes ASRC1 on the default robot profile over ``asrc.varpi``, ``asrc.alpha3`` and
``asrc.varsigma`` (objectives: RMS E_p and RMS ||tau||) with optuna's NSGA-II, its
multi-objective TPE and random search, several seeds each, and a full grid of about the same
budget, and prints the hypervolume each front dominates (normalized objectives, one reference
point for all; larger is better) and the wall time. Prints figures, asserts nothing.

Run: ``.venv/bin/python bench/bench_tune.py [--trials 48] [--seeds 3] [--duration 30]``.
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..'))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from asrc_ros.sweep.execute import Executor  # noqa: E402
from asrc_ros.sweep.plan import Axis, Range, SweepPlan  # noqa: E402
from asrc_ros.sweep.report import pareto_front  # noqa: E402
from asrc_ros.sweep.store import SweepStore  # noqa: E402
from asrc_ros.sweep.tune import hypervolume_2d, tune  # noqa: E402

RANGES = (Range('asrc.varpi', 0.05, 1.0), Range('asrc.alpha3', 1.0, 40.0, log=True),
          Range('asrc.varsigma', 0.5, 40.0, log=True))
OBJECTIVES = ('rms_ep_m', 'rms_tau')


def _points(store: SweepStore) -> np.ndarray:
    return np.array([[r[o] for o in OBJECTIVES] for r in store.rows() if not r.get('error')])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--trials', type=int, default=48)
    ap.add_argument('--seeds', type=int, default=3)
    ap.add_argument('--duration', type=float, default=30.0)
    ap.add_argument('--workers', type=int, default=2)
    args = ap.parse_args()
    results: dict[str, list[tuple[np.ndarray, float]]] = {}
    with Executor(workers=args.workers, series=False) as ex:
        for sampler, seed in itertools.product(('nsga2', 'tpe', 'random'), range(args.seeds)):
            plan = SweepPlan(params_files=('asrc1',), duration=args.duration, ranges=RANGES,
                             trials=args.trials, sampler=sampler, objectives=OBJECTIVES,
                             seed=seed)
            store = SweepStore(tempfile.mkdtemp(prefix='bench_tune_'))
            store.open(plan)
            t0 = time.perf_counter()
            tune(plan, store, lambda s, plan=plan, store=store: ex.run(
                plan, s, store.write_part), batch=4 * args.workers)
            results.setdefault(sampler, []).append((_points(store), time.perf_counter() - t0))
        k = max(2, round(args.trials ** (1 / len(RANGES))))
        axes = tuple(Axis(r.name, tuple(float(v) for v in (
            np.geomspace(r.low, r.high, k) if r.log else np.linspace(r.low, r.high, k))))
            for r in RANGES)
        plan = SweepPlan(params_files=('asrc1',), duration=args.duration, axes=axes)
        store = SweepStore(tempfile.mkdtemp(prefix='bench_tune_'))
        store.open(plan)
        t0 = time.perf_counter()
        ex.run(plan, plan.runs(), store.write_part)
        results[f'grid {k}^{len(RANGES)}'] = [(_points(store), time.perf_counter() - t0)]
    every = np.vstack([p for runs in results.values() for p, _ in runs])
    lo, hi = every.min(axis=0), every.max(axis=0)
    # normalized objectives; the reference point is the worst value seen in each, +10 %
    ref = (1.1, 1.1)
    print(f'{args.trials} trials of {args.duration:g} s each; objectives {OBJECTIVES}; '
          f'hypervolume of the normalized front up to {ref} (larger is better)')
    print(f"{'optimizer':14s} {'runs':>5s} {'front':>6s} {'hypervolume':>22s} {'wall [s]':>9s}")
    for name, runs in results.items():
        hv = [hypervolume_2d((p - lo) / (hi - lo), ref) for p, _ in runs]
        fronts = [int(pareto_front(p).sum()) for p, _ in runs]
        spread = f'{np.mean(hv):.4f} +- {np.std(hv):.4f}' if len(hv) > 1 else f'{hv[0]:.4f}'
        print(f'{name:14s} {len(runs[0][0]):5d} {np.mean(fronts):6.1f} {spread:>22s} '
              f'{np.mean([w for _, w in runs]):9.1f}')


if __name__ == '__main__':
    main()
