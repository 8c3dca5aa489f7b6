"""
Where on the plant profile each of the paper's claims holds: the calibration map.

Sweeps the profile (kappa = ``command_units_per_nm``, the Coulomb friction, the wheel
inertia) with ``asrc_sweep``'s library, running the paper's five runs (ASRC1 at varpi 0.5 /
0.3 / 0.1, ASRC2, ASMC, 60 s) on every profile, and judges on each profile:

- C1 ASRC tracks better than ASMC: RMS E_p of ASRC1 (varpi 0.5) < ASMC's;
- C2 Table 3's E_p order: RMS E_p at varpi 0.1 <= 0.3 <= 0.5;
- C3 Table 3's torque order: RMS ||tau|| at varpi 0.1 < 0.3 < 0.5;
- C4 ASMC's over- then underestimation (Fig. 3), as ``test_paper`` checks it on the default
  profile: K rises for >= 0.5 s while ||s|| falls from its peak, then falls at every sample
  while ||s|| < epsilon for more than 20 s;
- C5 ASRC2 reaches ASRC1's accuracy: RMS E_p over the last 30 s within 20 %;
- bounded: every run finished with max ||e|| below asrc_sweep's bound (50 rad).

Writes ``docs/calibration_map/``: the sweep (runs.parquet, summary.json, report.md),
``map.csv`` (one row per profile, each claim and its margin), ``map.md`` and ``map.png``.

Run: ``.venv/bin/python bench/calibration_map.py [--workers 2] [--out docs/calibration_map]``.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..'))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from asrc_ros.core.loop.experiment import run  # noqa: E402
from asrc_ros.core.laws.asmc import AsmcLaw  # noqa: E402
from asrc_ros.core.plants.base import DEFAULT_PLANT  # noqa: E402
from asrc_ros.sweep.execute import Executor  # noqa: E402
from asrc_ros.sweep.plan import Axis, SweepPlan  # noqa: E402
from asrc_ros.sweep.report import label  # noqa: E402
from asrc_ros.sweep.steps import finish  # noqa: E402
import paper_claims  # noqa: E402
from asrc_ros.sweep.store import SweepStore  # noqa: E402

KAPPA = (150.0, 200.0, 300.0, 400.0, 600.0)
COULOMB = (0.05, 0.1, 0.2)
INERTIA = (0.006, 0.012, 0.024)
RUNS = ('asrc1', 'asrc1@asrc.varpi=0.3', 'asrc1@asrc.varpi=0.1', 'asrc2', AsmcLaw.kind)
#: the robot's simulator file (named by its plant) and the swept names of its parameters
ROBOT = DEFAULT_PLANT
COULOMB_NAME, INERTIA_NAME = f'{ROBOT}.coulomb_friction', f'{ROBOT}.wheel_inertia'
CLAIMS = {'C1': 'ASRC1 < ASMC (RMS E_p)', 'C2': 'E_p order 0.1 <= 0.3 <= 0.5',
          'C3': 'torque order 0.1 < 0.3 < 0.5', 'C4': 'ASMC over- then underestimation',
          'C5': 'ASRC2 within 20 % of ASRC1 (last 30 s)', 'bounded': 'every run bounded'}


def asmc_phases(kappa: float, coulomb: float, inertia: float) -> tuple[bool, float, float]:
    """Return (C4 holds, overestimation [s], underestimation [s]) of ASMC on one profile."""
    plan = SweepPlan(params_files=(ROBOT,), compare=(AsmcLaw.kind,), axes=(
        Axis('command_units_per_nm', (kappa,)), Axis(COULOMB_NAME, (coulomb,)),
        Axis(INERTIA_NAME, (inertia,))))
    params, _ = plan.params_of(plan.runs()[0])
    r = run(params['asrc_controller'], params['asrc_simulator'], 60.0)
    holds, over, t_in, t_out = paper_claims.asmc_phases(
        r.signals, params['asrc_controller']['asmc.epsilon'])
    return holds, over, t_out - t_in


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--workers', type=int, default=2)
    ap.add_argument('--out', default=str(Path(__file__).resolve().parents[1] / 'docs' /
                                         'calibration_map'))
    args = ap.parse_args()
    out = Path(args.out)
    plan = SweepPlan(params_files=(ROBOT,), compare=RUNS, axes=(
        Axis('command_units_per_nm', KAPPA), Axis(COULOMB_NAME, COULOMB),
        Axis(INERTIA_NAME, INERTIA)), duration=60.0)
    store = SweepStore(out / 'sweep')
    store.open(plan)
    t0 = time.perf_counter()
    specs = [s for s in plan.runs() if s.run not in store.done()]
    with Executor(workers=args.workers) as ex:
        ex.run(plan, specs, store.write_part)
    finish(store, plan, len(plan.runs()), 'parquet', figures=False)
    series = store.series()
    rows = store.rows()
    wall = time.perf_counter() - t0
    profiles = [(k, c, i) for k in KAPPA for c in COULOMB for i in INERTIA]
    with ProcessPoolExecutor(args.workers) as pool:
        phases = dict(zip(profiles, pool.map(asmc_phases, *zip(*profiles))))

    def at(law: str, k: float, c: float, i: float) -> dict:
        return next(r for r in rows if label(r) == label({'config': law}) and
                    r['grid.command_units_per_nm'] == k and
                    r[f'grid.{COULOMB_NAME}'] == c and r[f'grid.{INERTIA_NAME}'] == i)

    def late(row: dict) -> float:
        s = series[row['run']]
        keep = s['t'] >= 30.0
        return float(np.sqrt(np.mean(s['error'][keep].astype(float) ** 2)))

    table = []
    for k, c, i in profiles:
        r5, r3, r1, a2, sm = (at(law, k, c, i) for law in RUNS)
        ep = [r['rms_ep_m'] for r in (r1, r3, r5)]
        tau = [r['rms_tau'] for r in (r1, r3, r5)]
        c4, over, under = phases[(k, c, i)]
        l1, l2 = late(r5), late(a2)
        table.append({
            'kappa': k, 'coulomb_friction': c, 'wheel_inertia': i,
            'C1': r5['rms_ep_m'] < sm['rms_ep_m'], 'asrc1_rms_ep_m': r5['rms_ep_m'],
            'asmc_rms_ep_m': sm['rms_ep_m'],
            'C2': ep[0] <= ep[1] <= ep[2], 'rms_ep_0.1/0.3/0.5': ' '.join(f'{x:.4f}' for x in ep),
            'C3': tau[0] < tau[1] < tau[2], 'rms_tau_0.1/0.3/0.5': ' '.join(f'{x:.2f}'
                                                                            for x in tau),
            'C4': c4, 'asmc_over_s': over, 'asmc_under_s': under,
            'C5': abs(l2 - l1) <= 0.2 * l1, 'asrc2_over_asrc1_last30': l2 / l1,
            'bounded': all(r['bounded'] for r in (r1, r3, r5, a2, sm))})
    with (out / 'map.csv').open('w', newline='') as fh:
        w = csv.DictWriter(fh, list(table[0]))
        w.writeheader()
        w.writerows(table)
    _figure(table, out / 'map.png')
    _markdown(table, out / 'map.md', wall, len(plan.runs()))
    print((out / 'map.md').read_text())


def _figure(table: list, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    claims = [c for c in CLAIMS if c != 'bounded']
    size = (3.2 * len(claims), 2.6 * len(INERTIA))
    fig, axes = plt.subplots(len(INERTIA), len(claims), figsize=size, squeeze=False)
    for row, inertia in enumerate(INERTIA):
        for col, claim in enumerate(claims):
            ax = axes[row][col]
            grid = np.array([[next(t[claim] for t in table if t['kappa'] == k and
                                   t['coulomb_friction'] == c and t['wheel_inertia'] == inertia)
                              for k in KAPPA] for c in COULOMB], dtype=float)
            ax.imshow(grid, origin='lower', cmap='RdYlGn', vmin=0, vmax=1, aspect='auto')
            ax.set_xticks(range(len(KAPPA)), [f'{k:g}' for k in KAPPA], fontsize=7)
            ax.set_yticks(range(len(COULOMB)), [f'{c:g}' for c in COULOMB], fontsize=7)
            for (y, x), v in np.ndenumerate(grid):
                ax.text(x, y, 'yes' if v else 'no', ha='center', va='center', fontsize=7)
            if row == 0:
                ax.set_title(f'{claim}: {CLAIMS[claim]}', fontsize=8)
            if col == 0:
                ax.set_ylabel(f'I_w {inertia:g}\nCoulomb [N m]', fontsize=8)
            if row == len(INERTIA) - 1:
                ax.set_xlabel('kappa [units / N m]', fontsize=8)
            if inertia == 0.012:                          # the default profile
                ax.add_patch(plt.Rectangle((KAPPA.index(300.0) - 0.5, COULOMB.index(0.1) - 0.5),
                                           1, 1, fill=False, lw=2, ec='k'))
    fig.suptitle('Where the paper\'s claims hold (default profile boxed: kappa 300, '
                 'Coulomb 0.1, I_w 0.012)', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _markdown(table: list, path: Path, wall: float, runs: int) -> None:
    n = len(table)
    lines = ['# Calibration map: where the paper\'s claims hold', '',
             f'{n} plant profiles (kappa {", ".join(f"{k:g}" for k in KAPPA)} x Coulomb '
             f'friction {", ".join(f"{c:g}" for c in COULOMB)} N m x wheel inertia '
             f'{", ".join(f"{i:g}" for i in INERTIA)} kg m^2), the paper\'s five 60 s runs on '
             f'each ({runs} runs, {wall:.0f} s on 2 workers), by `bench/calibration_map.py`. '
             'Every other parameter is the default profile (`config/pioneer3.yaml`).', '',
             '| claim | holds on | on the default profile |', '|---|---:|---|']
    default = next(t for t in table if (t['kappa'], t['coulomb_friction'],
                                        t['wheel_inertia']) == (300.0, 0.1, 0.012))
    for claim, text in CLAIMS.items():
        held = sum(bool(t[claim]) for t in table)
        lines.append(f'| {claim} {text} | {held} of {n} | {"yes" if default[claim] else "no"} |')
    lines += ['', '![map](map.png)', '', 'Per profile: `map.csv`; every run: `sweep/`.', '']
    path.write_text('\n'.join(lines))


if __name__ == '__main__':
    main()
