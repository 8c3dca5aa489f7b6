"""
The paper's claims on the two-link arm (C != 0, the general law): ASRC vs ASMC, varpi swept.

Prints, per run of 60 s (config/arm2.yaml and config/arm2_asmc.yaml, one parameter changed):
RMS and max ||e|| [rad], RMS ||tau|| [N m], the chattering index, the samples clipped at
the motors' limits and the final gains. docs/calibration.md's table of the arm is this output.

    python bench/arm_varpi.py [--duration 60]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

CONFIG = Path(__file__).resolve().parents[1] / 'config'
VARPI = (0.1, 0.2, 0.3, 0.5, 1.0)
EPSILON = (0.3, 0.5, 1.0, 2.0)
RUNS = [*((f'ASRC varpi={v}', 'arm2.yaml', f'asrc.varpi={v}') for v in VARPI),
        *((f'ASMC epsilon={e}', 'arm2_asmc.yaml', f'asmc.epsilon={e}') for e in EPSILON)]


def one(args):
    name, file, override, duration = args
    from asrc_ros.core.config.files import apply_override, load_params
    from asrc_ros.core.loop.experiment import run
    params = load_params([CONFIG / file])
    apply_override(params, override)
    r = run(params['asrc_controller'], params['asrc_simulator'], duration)
    m = r.metrics
    gains = ', '.join(f'{k} {v:.2f}' for k, v in m.final_gains.items())
    return (f'{name:18s} {m.rms_e_rad:9.4f} {m.max_e_rad:9.4f} {m.rms_tau:10.2f} '
            f'{m.chatter_hz:9.1f} {int(r.signals["saturated"].sum()):8d}  {gains}')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--duration', type=float, default=60.0)
    args = ap.parse_args()
    print(f'{"run":18s} {"RMS |e|":>9s} {"max |e|":>9s} {"RMS |tau|":>10s} {"chatter":>9s} '
          f'{"clipped":>8s}  final gains')
    with ProcessPoolExecutor(2) as pool:
        for line in pool.map(one, [(*r, args.duration) for r in RUNS]):
            print(line, flush=True)


if __name__ == '__main__':
    main()
