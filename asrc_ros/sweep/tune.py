"""
Gain tuning: the Pareto front over continuous gain ranges, by a multi-objective optimizer.

optuna (a well-kept library) proposes the trials; each trial is one run per Monte Carlo draw
(or the nominal plant), executed like any sweep's runs (in this process or on Dask, a whole
generation at a time) and judged by the median of each objective over its draws. The study
lives in ``DIR/tune.db`` (SQLite) beside the sweep's parts, so an interrupted tuning resumes:
a trial whose runs are all written is told, one whose runs are not is run again.

Samplers: ``tpe`` (optuna's multi-objective TPE, the default), ``nsga2`` (NSGA-II, one
generation of :func:`population` trials at a time), ``random``. TPE is the default because its
front is the widest at a sweep's budgets (``bench/bench_tune.py``; figures in docs/sweeps.md).
"""

from __future__ import annotations

import logging
import math
from typing import Callable, Sequence

import numpy as np

from .plan import RunSpec, SweepPlan
from .store import SweepStore

__all__ = ['SAMPLERS', 'make_sampler', 'population', 'run_specs', 'tune', 'hypervolume_2d']

SAMPLERS = ('tpe', 'nsga2', 'random')


def population(trials: int) -> int:
    """Return the size of an NSGA-II generation for a budget of ``trials``."""
    return max(4, min(50, trials // 4))


def make_sampler(name: str, seed: int, trials: int):
    """Return the optuna sampler ``name``, seeded."""
    import optuna
    if name == 'nsga2':
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=population(trials))
    if name == 'tpe':
        return optuna.samplers.TPESampler(seed=seed, n_startup_trials=population(trials))
    if name == 'random':
        return optuna.samplers.RandomSampler(seed=seed)
    raise ValueError(f'--sampler {name!r}: must be one of {", ".join(SAMPLERS)}')


def run_specs(plan: SweepPlan, number: int, params: dict) -> list[RunSpec]:
    """Return the runs of trial ``number`` with searched values ``params``: one per draw."""
    draws = list(range(plan.draws)) if plan.draws else [-1]
    point = tuple((r.name, float(params[r.name])) for r in plan.ranges)
    return [RunSpec(number * len(draws) + j, '', point, d) for j, d in enumerate(draws)]


def _values(rows: Sequence[dict], objectives: Sequence[str]) -> list[float] | None:
    """Return the median of each objective over a trial's runs, None if one failed."""
    if not rows or any(r.get('error') for r in rows):
        return None
    out = []
    for name in objectives:
        x = [r.get(name) for r in rows]
        if any(v is None or not math.isfinite(v) for v in x):
            return None
        out.append(float(np.median(x)))
    return out


def tune(plan: SweepPlan, store: SweepStore, run: Callable[[list[RunSpec]], None],
         batch: int) -> list[dict]:
    """
    Run the tuning of ``plan`` until ``plan.trials`` trials are finished.

    ``run(specs)`` executes runs and writes their chunks to ``store`` (the sweep's executor);
    NSGA-II is asked one generation at a time, the others ``batch`` trials at a time. Returns
    the non-dominated trials: number, parameters, objective values.
    """
    import optuna
    from optuna.distributions import FloatDistribution
    from optuna.trial import TrialState
    optuna.logging.set_verbosity(logging.WARNING)
    study = optuna.create_study(
        study_name='asrc_sweep', storage=f'sqlite:///{store.root / "tune.db"}',
        load_if_exists=True, directions=['minimize'] * len(plan.objectives),
        sampler=make_sampler(plan.sampler, plan.seed, plan.trials))
    space = {r.name: FloatDistribution(r.low, r.high, log=r.log) for r in plan.ranges}
    size = population(plan.trials) if plan.sampler == 'nsga2' else batch
    while True:
        trials = study.get_trials(deepcopy=False)
        finished = sum(t.state in (TrialState.COMPLETE, TrialState.FAIL) for t in trials)
        pending = [(t.number, t.params) for t in trials if t.state == TrialState.RUNNING]
        if finished + len(pending) < plan.trials and len(pending) < size:
            for _ in range(min(size - len(pending), plan.trials - finished - len(pending))):
                t = study.ask(space)
                pending.append((t.number, t.params))
        if not pending:
            break
        specs = {n: run_specs(plan, n, p) for n, p in pending}
        done = store.done()
        run([s for n, _ in pending for s in specs[n] if s.run not in done])
        rows = {r['run']: r for r in store.rows()}
        for n, _ in pending:
            values = _values([rows[s.run] for s in specs[n] if s.run in rows], plan.objectives)
            if values is None:
                study.tell(n, state=TrialState.FAIL)
            else:
                study.tell(n, values)
    return [{'trial': t.number, 'params': dict(t.params), 'values': list(t.values)}
            for t in sorted(study.best_trials, key=lambda t: t.values[0])]


def hypervolume_2d(points: np.ndarray, ref: Sequence[float]) -> float:
    """Return the area dominated by ``points`` (minimized) up to the reference point ``ref``."""
    pts = np.asarray([p for p in np.asarray(points, dtype=float)
                      if p[0] < ref[0] and p[1] < ref[1]])
    if not len(pts):
        return 0.0
    pts = pts[np.argsort(pts[:, 0])]
    area, best_y = 0.0, ref[1]
    for x, y in pts:
        if y < best_y:
            area += (ref[0] - x) * (best_y - y)
            best_y = y
    return area
