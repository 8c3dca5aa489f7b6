"""
The speed targets of sweeps, side by side with their baselines, in one process; asserts nothing.

1. one 60 s paper run (ASRC1, the full record and its metrics) as ``asrc_run`` runs it: the
   compiled loop (``core/loop/fastloop.py``, the default) against the Python loop of the same
   equations (``compiled=False`` and the plant's own kernel as Python: what runs without
   numba), and the real-time factor against the target 5,000x;
2. the closed loop with the plant integrated by ``solve_ivp`` (RK45 at the core's accuracy,
   see ``bench_core.py``, the law in Python) against the compiled run (target 20x), and
   against the same Python loop with the core's compiled plant step;
3. a sweep of ``--runs`` 60 s runs (Monte Carlo draws of the plant) on a local Dask cluster of
   one and of two workers: aggregate real-time factor per core (target 20,000x) and the
   speed-up of two workers over one (target 1.8x); beside them the host's own ceiling for
   that speed-up: the same runs in one plain process alone, and in two plain processes at
   once (no Dask, no scheduling: what two workers could at best be on this machine). The
   four take turns, ``--rounds`` times, every pool up throughout; medians and each round;
4. memory: the RSS growth over 200 runs in chunks of 50 (as a worker runs them), after a
   first chunk, only metrics kept;
5. a cold ``asrc_run`` of the 60 s run in a new process (target < 2 s);
6. the alternative not chosen, measured: the plant's 60 s of RK4 substeps with numpy across
   ``L`` lanes (the wheel dynamics and friction's saturated branch only, no law, no payload,
   no ground truth: a lower bound of that design's cost), per lane, beside the compiled run.

Run: ``.venv/bin/python bench/bench_sweep.py [--runs 1000] [--repeat 5] [--rounds 3]``.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path
from statistics import median

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..'))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from asrc_ros.core.plants import pioneer3 as plant_module  # noqa: E402
from asrc_ros.core.loop.experiment import Controller, run  # noqa: E402
from asrc_ros.core.loop.fastloop import LANES  # noqa: E402
from asrc_ros.core.plants.pioneer3 import Pioneer3, PlantParams  # noqa: E402
from asrc_ros.core.config.schema import defaults  # noqa: E402
from asrc_ros.sweep.execute import Executor, chunks  # noqa: E402
from asrc_ros.sweep.plan import Perturbation, SweepPlan  # noqa: E402
from asrc_ros.sweep.runner import run_chunk  # noqa: E402

from bench_core import IvpPlant, closed_loop  # noqa: E402

PERTURB = tuple(Perturbation.parse(p) for p in (
    'pioneer3.base_mass=20%', 'pioneer3.coulomb_friction=50%', 'pioneer3.payload_mass=0:7',
    'pioneer3.disturbance_amplitude=0:0.05'))


def best_run(repeat: int, python: bool) -> float:
    kernel = plant_module.HELD
    saved = kernel.ready()
    kernel._fn = kernel.py if python else saved      # the same function, not compiled
    try:
        c, s = defaults('asrc_controller'), defaults('asrc_simulator')
        run(c, s, 1.0, compiled=not python)
        walls = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            run(c, s, 60.0, compiled=not python)
            walls.append(time.perf_counter() - t0)
        return min(walls)
    finally:
        kernel._fn = saved


def sweep_plan(runs: int) -> SweepPlan:
    """Return item 3's sweep: ``runs`` Monte Carlo draws of the plant around ASRC1."""
    return SweepPlan(params_files=('asrc1',), draws=runs, perturb=PERTURB, seed=1)


def timed(ex: Executor, plan: SweepPlan) -> float:
    """Return the wall of ``plan``'s runs on ``ex``."""
    t0 = time.perf_counter()
    ex.run(plan, plan.runs(), lambda r: None)
    return time.perf_counter() - t0


def plain_worker(runs: int) -> None:
    """Be one of :class:`PlainProcesses`: warm, say so, then run the sweep on each line read."""
    plan = sweep_plan(runs)
    with Executor(workers=0, chunk=6 * LANES, series=False) as ex:
        ex.run(plan, plan.runs()[:LANES], lambda r: None)
        print('ready', flush=True)
        for _ in sys.stdin:
            print(f'{timed(ex, plan):.6f}', flush=True)


class PlainProcesses:
    """
    Two plain processes (no Dask, no scheduling), warm, that run item 3's sweep when told.

    Told together, they start within microseconds of each other: what two workers could at
    best be on this machine, beside the Dask workers in the same minute.
    """

    def __init__(self, runs: int) -> None:
        self.procs = [subprocess.Popen([sys.executable, __file__, '--plain', str(runs)],
                                       stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                       text=True) for _ in range(2)]
        for proc in self.procs:
            if proc.stdout.readline().strip() != 'ready':
                raise SystemExit('bench_sweep.py: a plain process did not start')

    def run(self, n: int) -> list[float]:
        """Return the walls of the first ``n`` processes, each running the sweep, at once."""
        for proc in self.procs[:n]:
            proc.stdin.write('go\n')
            proc.stdin.flush()
        return [float(proc.stdout.readline()) for proc in self.procs[:n]]

    def __enter__(self) -> 'PlainProcesses':
        return self

    def __exit__(self, *exc) -> None:
        for proc in self.procs:
            proc.stdin.close()
            proc.wait(60)


def sweep_scaling(runs: int, rounds: int) -> dict[str, list[float]]:
    """
    Return item 3's walls, ``rounds`` of each, the four kinds taking turns within a round.

    One and two Dask workers and the plain processes stay up throughout (idle between their
    turns), so that a round compares them within a few seconds of each other: this host's
    speed drifts by a third from one minute to the next (the same sweep on one worker took
    2.4 s and 3.4 s in consecutive runs).
    """
    plan = sweep_plan(runs)
    walls: dict[str, list[float]] = {'one': [], 'two': [], 'alone': [], 'pair': []}
    with Executor(workers=1, series=False) as ex1, Executor(workers=2, series=False) as ex2, \
            PlainProcesses(runs) as plain:
        for ex, n in ((ex1, 1), (ex2, 2)):
            ex.run(plan, plan.runs()[:8 * n], lambda r: None)           # workers warm
        for _ in range(rounds):
            walls['one'].append(timed(ex1, plan))
            walls['two'].append(timed(ex2, plan))
            walls['alone'].append(plain.run(1)[0])
            walls['pair'].append(max(plain.run(2)))
    return walls


def numpy_lanes_plant_s(lanes: int, seconds: float = 60.0) -> float:
    """Return the wall time per lane of the plant's RK4 substeps with numpy across lanes."""
    import math
    import numpy as np
    p = PlantParams()
    rng = np.random.default_rng(0)
    m11 = np.full(lanes, 0.05) * (1 + 0.1 * rng.random(lanes))
    m12 = np.full(lanes, 0.01)
    cv, fc = p.viscous_friction, p.coulomb_friction
    wr, wl = np.full(lanes, 1.0), np.full(lanes, 1.0)
    u_r, u_l = np.full(lanes, 0.3), np.full(lanes, 0.25)
    h, om = 1e-3, 2 * math.pi * 0.5

    def accel(wr, wl, pr, pl):
        fr = cv * wr + np.where(wr > 0, fc, -fc)
        fl = cv * wl + np.where(wl > 0, fc, -fc)
        dr, dl = pr - fr, pl - fl
        return m11 * dr + m12 * dl, m12 * dr + m11 * dl
    t0 = time.perf_counter()
    for i in range(int(seconds / h)):
        t = i * h
        pr2 = u_r - 0.007 * math.sin(om * (t + h / 2))
        pl2 = u_l - 0.007 * math.cos(om * (t + h / 2))
        a1 = accel(wr, wl, u_r, u_l)
        a2 = accel(wr + h / 2 * a1[0], wl + h / 2 * a1[1], pr2, pl2)
        a3 = accel(wr + h / 2 * a2[0], wl + h / 2 * a2[1], pr2, pl2)
        a4 = accel(wr + h * a3[0], wl + h * a3[1], u_r, u_l)
        wr = wr + h / 6 * (a1[0] + 2 * (a2[0] + a3[0]) + a4[0])
        wl = wl + h / 6 * (a1[1] + 2 * (a2[1] + a3[1]) + a4[1])
    return (time.perf_counter() - t0) / lanes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--runs', type=int, default=1000, help='runs of the Dask sweeps')
    ap.add_argument('--repeat', type=int, default=5, help='60 s runs timed (best of)')
    ap.add_argument('--rounds', type=int, default=3,
                    help='rounds of item 3, its sweeps taking turns in each (default 3)')
    ap.add_argument('--plain', type=int, metavar='RUNS', help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.plain:                                 # one of item 3's plain processes
        plain_worker(args.plain)
        return
    if args.runs < 1 or args.rounds < 1:
        ap.error(f'--runs {args.runs} --rounds {args.rounds}: both must be >= 1')

    py = best_run(args.repeat, python=True)
    jit = best_run(args.repeat, python=False)
    print(f'1. 60 s paper run: compiled {jit * 1e3:.1f} ms ({60 / jit:.0f}x real time), pure '
          f'Python {py * 1e3:.1f} ms ({60 / py:.0f}x): {py / jit:.2f}x; target 5000x real time'
          f' ({"met" if 60 / jit >= 5000 else "NOT met"})')

    params = PlantParams.from_values(defaults('asrc_simulator'))
    c = defaults('asrc_controller')
    t0 = time.perf_counter()
    closed_loop(IvpPlant(params, 'RK45', 1e-6, 1e-8), Controller(c), 3000)
    ivp = time.perf_counter() - t0
    t0 = time.perf_counter()
    closed_loop(Pioneer3(params), Controller(c), 3000)
    core = time.perf_counter() - t0
    print(f'2. closed loop 60 s, plant by solve_ivp RK45 rtol 1e-6: {ivp:.2f} s; the compiled '
          f'run {jit * 1e3:.1f} ms: {ivp / jit:.0f}x (target 20x: '
          f'{"met" if ivp / jit >= 20 else "NOT met"}); the same Python loop with the core\'s '
          f'compiled plant step {core:.3f} s: {ivp / core:.1f}x')

    walls = sweep_scaling(args.runs, args.rounds)
    one, two = median(walls['one']), median(walls['two'])
    rt1, rt2 = args.runs * 60.0 / one, args.runs * 60.0 / two / 2
    speedup = [a / b for a, b in zip(walls['one'], walls['two'])]
    ceiling = [2 * a / b for a, b in zip(walls['alone'], walls['pair'])]
    per_core = [args.runs * 60.0 / b / 2 for b in walls['two']]
    print(f'3. sweep of {args.runs} runs of 60 s, {args.rounds} rounds taking turns (medians): '
          f'1 worker {one:.2f} s ({rt1:.0f}x real time per core), 2 workers {two:.2f} s '
          f'({rt2:.0f}x per core; rounds {", ".join(f"{r:.0f}" for r in per_core)}); '
          f'target 20000x per core ({"met" if rt2 >= 20000 else "NOT met"})')
    print(f'   2 over 1: {median(speedup):.2f}x (rounds {", ".join(f"{r:.2f}" for r in speedup)})'
          f'; target 1.8x ({"met" if median(speedup) >= 1.8 else "NOT met"}); the host\'s '
          f'ceiling in the same rounds, two plain processes (no Dask) against one: '
          f'{median(ceiling):.2f}x (rounds {", ".join(f"{r:.2f}" for r in ceiling)}; one '
          f'alone {median(walls["alone"]):.2f} s)')
    # the figure that this host can show: two workers as a share of its own two-process
    # ceiling, round by round (its vCPUs slow each other, and its speed drifts)
    share = [a / b for a, b in zip(speedup, ceiling)]
    print(f'   2 workers against the host\'s ceiling: {100 * median(share):.0f} % (rounds '
          f'{", ".join(f"{100 * r:.0f}" for r in share)} %)')

    plan = SweepPlan(params_files=('asrc1',), draws=250, perturb=PERTURB, seed=2)
    data, parts = plan.to_dict(), chunks(plan.runs(), 50)     # as a worker gets them
    run_chunk(data, parts[0], False)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    for part in parts[1:]:
        run_chunk(data, part, False)
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(f'4. RSS: max {rss1 / 1024:.0f} MB after 250 runs in chunks of 50, grew '
          f'{(rss1 - rss0) / 1024:.1f} MB over the last 200 (metrics kept, not the series)')

    exe = Path(sys.executable).parent / 'asrc_run'
    cold = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([str(exe), '--params-file', 'asrc1', '--json'], check=True,
                       capture_output=True)
        cold.append(time.perf_counter() - t0)
    print(f'5. cold asrc_run (60 s run, new process, compiled code from the cache): '
          f'{min(cold):.2f} s best, {max(cold):.2f} s worst of 3; target < 2 s')

    for lanes in (100, 1000, 10000):
        per = numpy_lanes_plant_s(lanes, 10.0) * 6.0          # 10 s timed, scaled to 60 s
        print(f'6. numpy across {lanes:5d} lanes, the plant\'s substeps alone: '
              f'{per * 1e3:.2f} ms per lane per 60 s (the whole compiled run: '
              f'{jit * 1e3:.1f} ms)')


if __name__ == '__main__':
    main()
