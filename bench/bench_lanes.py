"""
The design 20,000x per core needs, measured: the plant's substeps with SIMD across lanes.

The package integrates one run at a time: ``plant._integrate`` (compiled, the one source of
the plant's equations) is bound by the arithmetic of one lane, about 42 ns a substep, 2.5 ms
of a 60 s run's 3.1 ms kernel. Here the same substep is written once more in lane form:
``LANES`` runs side by side, a compile-time constant, so that LLVM can prove the lanes' state
rows apart and vectorize the loop over them; the friction's saturated branch becomes a
select, the heading's half-turn its series. Run on ``LANES`` drawn plants for 60 s at 1 kHz
(a command that moves every period), every lane's final state is compared bit for bit with
the package's compiled ``_integrate`` run lane by lane on the same inputs, and both are timed.
A lane that leaves the fast path in a period (a wheel rate within the friction's saturation
speed at some stage, or a half-turn of 0.02 rad or more) runs that period again from its
start through the scalar ``_integrate``: the lanes start at rest, so the first periods do.
The law, the encoders and the record are not part of this: a lower bound of the plant's
share, not a sweep run. Asserts nothing.

Run: ``.venv/bin/python bench/bench_lanes.py``.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time

# compiled afresh (not from numba's cache), so that the vector code can be inspected
os.environ['NUMBA_CACHE_DIR'] = tempfile.mkdtemp(prefix='asrc_bench_lanes_')
import numba  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..'))

from asrc_ros.core import plant as plant_module  # noqa: E402
from asrc_ros.core.kernels import Kernel  # noqa: E402
from asrc_ros.core.plant import (Pioneer3, PlantParams, _accel, _friction,  # noqa: E402
                                 _half_turn, _half_turn_series, _saturated_friction, _substep,
                                 _wheel_friction)

LANES = 8            #: lanes per vector loop: a constant, so that LLVM vectorizes it
PERIODS, N_SUB, H = 3000, 20, 1e-3
INTEGRATE = plant_module.INTEGRATE.ready()
jit = numba.njit(nogil=True, error_model='numpy')


@jit
def _command(k, u0):
    """Return the torque of period ``k``: moving every period, the same in both forms."""
    return u0 + 0.02 * math.sin(0.01 * k), 0.9 * u0 + 0.02 * math.cos(0.013 * k)


@jit
def scalar(u0, m11, m12, c, out):
    """Every lane in turn through the package's compiled ``_integrate``, one period a call."""
    cv, fc, fs, inv_vs, inv_ve, sat, gr, gl, r, b, a_r, a_l, om_r, om_l = c
    for ln in range(len(u0)):
        wr, wl, qr, ql, x, y, phi = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0      # at rest
        for k in range(PERIODS):
            t0 = k * (N_SUB * H)
            u_r, u_l = _command(k, u0[ln])
            pr1, pl1 = u_r - a_r * math.sin(om_r * t0), u_l - a_l * math.cos(om_l * t0)
            wr, wl, qr, ql, x, y, phi, pr1, pl1 = INTEGRATE(
                0, N_SUB, t0, H, wr, wl, qr, ql, x, y, phi, pr1, pl1, u_r, u_l, a_r, a_l,
                om_r, om_l, m11[ln], m12[ln], cv, fc, fs, inv_vs, inv_ve, sat, gr, gl, r, b)
        out[ln, 0], out[ln, 1], out[ln, 2], out[ln, 3] = wr, wl, qr, ql
        out[ln, 4], out[ln, 5], out[ln, 6] = x, y, phi


def _lanes(u0, m11, m12, c, out, off_path):
    """``LANES`` lanes at once: the package's ``_substep``, its loop over the lanes vectorized."""
    cv, fc, fs, inv_vs, inv_ve, sat, gr, gl, r, b, a_r, a_l, om_r, om_l = c
    h2, r_b = 0.5 * H, r / b
    ds_r, dc_r = math.sin(om_r * h2), math.cos(om_r * h2)
    ds_l, dc_l = math.sin(om_l * h2), math.cos(om_l * h2)
    for g in range(0, len(u0), LANES):
        # wr wl qr ql x y phi pr1 pl1, s_r c_r s_l c_l, cos sin phi, u_r u_l, m11 m12, the
        # smallest |w| and the largest half-turn of the period (all lanes at rest at first)
        s = np.zeros((21, LANES))
        start = np.zeros((9, LANES))
        bad = np.zeros(LANES, dtype=np.int64)
        for k in range(PERIODS):
            t0 = k * (N_SUB * H)
            for ln in range(LANES):          # the period's set-up, as _integrate's, per lane
                u_r, u_l = _command(k, u0[g + ln])
                s[15, ln], s[16, ln] = u_r, u_l
                s[17, ln], s[18, ln] = m11[g + ln], m12[g + ln]
                s[7, ln] = u_r - a_r * math.sin(om_r * t0)
                s[8, ln] = u_l - a_l * math.cos(om_l * t0)
                s[9, ln], s[10, ln] = math.sin(om_r * t0), math.cos(om_r * t0)
                s[11, ln], s[12, ln] = math.sin(om_l * t0), math.cos(om_l * t0)
                s[13, ln], s[14, ln] = math.cos(s[6, ln]), math.sin(s[6, ln])
                s[19, ln], s[20, ln] = math.inf, 0.0
                for v in range(9):
                    start[v, ln] = s[v, ln]
            for _ in range(N_SUB):
                for ln in range(LANES):      # vectorized: the package's substep, fast forms
                    st = (s[0, ln], s[1, ln], s[2, ln], s[3, ln], s[4, ln], s[5, ln], s[6, ln],
                          s[7, ln], s[8, ln], s[9, ln], s[10, ln], s[11, ln], s[12, ln],
                          s[13, ln], s[14, ln])
                    prm = (H, s[15, ln], s[16, ln], a_r, a_l, ds_r, dc_r, ds_l, dc_l,
                           s[17, ln], s[18, ln], cv, fc, fs, inv_vs, inv_ve, sat, gr, gl, r, r_b)
                    st, slowest, half = _substep(st, prm, _saturated_friction,
                                                 _half_turn_series)
                    (s[0, ln], s[1, ln], s[2, ln], s[3, ln], s[4, ln], s[5, ln], s[6, ln],
                     s[7, ln], s[8, ln], s[9, ln], s[10, ln], s[11, ln], s[12, ln], s[13, ln],
                     s[14, ln]) = st
                    s[19, ln] = min(s[19, ln], slowest)
                    s[20, ln] = max(s[20, ln], half)
            for ln in range(LANES):    # a lane off the fast path: the period again, as scalar
                if s[19, ln] <= sat or s[20, ln] >= 0.02:
                    bad[ln] += 1
                    (s[0, ln], s[1, ln], s[2, ln], s[3, ln], s[4, ln], s[5, ln], s[6, ln],
                     s[7, ln], s[8, ln]) = INTEGRATE(
                        0, N_SUB, t0, H, start[0, ln], start[1, ln], start[2, ln],
                        start[3, ln], start[4, ln], start[5, ln], start[6, ln], start[7, ln],
                        start[8, ln], s[15, ln], s[16, ln], a_r, a_l, om_r, om_l,
                        m11[g + ln], m12[g + ln], cv, fc, fs, inv_vs, inv_ve, sat, gr, gl, r, b)
        for ln in range(LANES):
            for v in range(7):
                out[g + ln, v] = s[v, ln]
            off_path[g + ln] = bad[ln]


#: compiled as the package's kernels are, the package's substep and its helpers inlined
LANES_LOOP = Kernel(_lanes, helpers=(_friction, _saturated_friction, _wheel_friction, _accel,
                                     _half_turn_series, _half_turn, _substep))


def best(fn, *args, repeat=5):
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(*args)
        walls.append(time.perf_counter() - t0)
    return min(walls)


def main() -> None:
    rng = np.random.default_rng(1)
    n = 64
    m11, m12, consts = np.zeros(n), np.zeros(n), None
    for i in range(n):
        p = PlantParams(base_mass=9.0 * (0.8 + 0.4 * rng.random()),
                        wheel_inertia=0.012 * (0.7 + 0.6 * rng.random()))
        robot = Pioneer3(p)
        m11[i], m12[i] = robot._minv
        if consts is None:      # the friction of the first plant for all (no payload)
            f = 2.0 * math.pi
            consts = (p.viscous_friction, robot._coulomb, p.stribeck_friction,
                      1.0 / p.stribeck_velocity, 1.0 / p.friction_smoothing_velocity,
                      robot._w_sat, 1.0 - p.slip_ratio, 1.0 - p.slip_ratio, p.wheel_radius,
                      p.track_width, p.disturbance_amplitude[0], p.disturbance_amplitude[1],
                      f * p.disturbance_frequency[0], f * p.disturbance_frequency[1])
    u0 = 0.16 + 0.04 * rng.random(n)
    a, b = np.zeros((n, 7)), np.zeros((n, 7))
    off = np.zeros(n, dtype=np.int64)
    scalar(u0[:LANES], m11[:LANES], m12[:LANES], consts, a[:LANES])          # compile
    lanes = LANES_LOOP.ready()
    lanes(u0[:LANES], m11[:LANES], m12[:LANES], consts, b[:LANES], off[:LANES])
    t_scalar = best(scalar, u0, m11, m12, consts, a) / n
    t_lanes = best(lanes, u0, m11, m12, consts, b, off) / n
    asm = next(iter(lanes.inspect_asm().values()))
    print(f'the plant, 60 s at 1 kHz ({PERIODS * N_SUB:,} substeps), {n} drawn plants:')
    print(f'  the package\'s _integrate, lane by lane: {t_scalar * 1e3:.2f} ms a lane')
    print(f'  {LANES} lanes at once, vectorized:      {t_lanes * 1e3:.2f} ms a lane: '
          f'{t_scalar / t_lanes:.2f}x ({asm.count("vmulpd")} packed multiplies in its code)')
    print(f'  every lane\'s final state bit for bit equal: {np.array_equal(a, b)}; periods '
          f'run again as scalar: {int(off.sum())} of {n * PERIODS:,}')


if __name__ == '__main__':
    main()
