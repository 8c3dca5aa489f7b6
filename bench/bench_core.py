"""
Benchmark of the ROS-free core; prints figures, asserts nothing.

1. microseconds per control-law step (ASRC special / general, ASMC, PID), numpy on 2-element
   arrays beside the pure-Python law for scale;
2. the plant: microseconds per 20 ms period (20 RK4 steps at 1 kHz);
3. the 60 s paper run (ASRC1): wall time and real-time factor, best of N;
4. the same closed loop with the plant integrated by ``scipy.integrate.solve_ivp`` per 20 ms
   interval, at the accuracy of the core's fixed-step RK4 (tolerance chosen by measurement, on
   the open-loop replay of the run's torques), side by side, and the ratio.

Run: ``.venv/bin/python bench/bench_core.py [--repeat N]``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import timeit

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..'))

from asrc_ros.core.loop.experiment import Controller, run  # noqa: E402
from asrc_ros.core.laws.asmc import AsmcLaw  # noqa: E402
from asrc_ros.core.laws.asrc import AsrcLaw, AsrcParams  # noqa: E402
from asrc_ros.core.laws.pid import PidLaw  # noqa: E402
from asrc_ros.core.plants.pioneer3 import Pioneer3, PlantParams  # noqa: E402
from asrc_ros.core.config.schema import defaults  # noqa: E402

T = 0.02


def law_step_us(law, n=20000) -> float:
    e, e_dot = [0.1, -0.2], [0.3, 0.2]
    step = law.step
    timeit.repeat(lambda: step(e, e_dot, T), number=n, repeat=1)        # warm up
    t = min(timeit.repeat(lambda: step(e, e_dot, T), number=n, repeat=5))
    return 1e6 * t / n


def numpy_asrc_step_us(n=20000) -> float:
    """Return the same ASRC step written with numpy on 2-element arrays, for scale."""
    G = np.eye(2)
    Om = np.eye(2)
    th = np.array([20.0, 20.0])
    state = {'th': th, 'g': 20.0}

    def step(e, e_dot):
        e_f = e_dot + Om @ e
        nef = np.linalg.norm(e_f)
        nxi = math.sqrt(e @ e + e_dot @ e_dot)
        y = np.array([1.0, nxi])
        rho = y @ state['th'] + state['g']
        tau = -e - G @ e_f - rho * e_f / max(nef, 0.5)
        if nef >= 0.5:
            grow = (e @ e_dot > 0) or (state['th'] <= 0).any() or state['g'] <= 0.1
            sgn = 1.0 if grow else -1.0
            state['th'] = np.maximum(state['th'] + sgn * T * 10 * y * nef, 0.0)
            state['g'] = max(state['g'] + T * (10 * nef if grow else -100 * nxi ** 3), 0.1)
        return tau

    e, e_dot = np.array([0.1, -0.2]), np.array([0.3, 0.2])
    t = min(timeit.repeat(lambda: step(e, e_dot), number=n, repeat=5))
    return 1e6 * t / n


def plant_period_us(n=3000) -> float:
    best = math.inf
    for _ in range(3):
        plant = Pioneer3()
        t0 = time.perf_counter()
        for _ in range(n):
            plant.step([60.0, 50.0], T)
        best = min(best, time.perf_counter() - t0)
    return 1e6 * best / n


# --------------------------------------------------------------------- solve_ivp reference

class IvpPlant:
    """The core plant's model, integrated by solve_ivp per control interval."""

    def __init__(self, params: PlantParams, method: str, rtol: float, atol: float):
        from scipy.integrate import solve_ivp
        self.solve_ivp = solve_ivp
        self.p = params
        self.sched = Pioneer3(params)       # payload schedule, mass matrix, encoders
        self.z = np.zeros(7)                # q_r, q_l, w_r, w_l, x, y, phi
        self.method, self.rtol, self.atol = method, rtol, atol

    def rhs(self, t, z, u_r, u_l, m11, m12, gr, gl):
        p, s = self.p, self.sched
        wr, wl, phi = z[2], z[3], z[6]
        a_r, a_l = p.disturbance_amplitude
        f_r, f_l = p.disturbance_frequency
        pr = u_r - a_r * math.sin(2 * math.pi * f_r * t) - s.friction(wr)
        pl = u_l - a_l * math.cos(2 * math.pi * f_l * t) - s.friction(wl)
        r, b = p.wheel_radius, p.track_width
        v = 0.5 * r * (gr * wr + gl * wl)
        return [wr, wl, m11 * pr + m12 * pl, m12 * pr + m11 * pl, v * math.cos(phi),
                v * math.sin(phi), r * (gr * wr - gl * wl) / b]

    def step(self, tau, dt):
        p, s = self.p, self.sched
        u_r, u_l = float(tau[0]), float(tau[1])               # N m, as Pioneer3.step takes
        gr = 1.0 - min(p.slip_ratio + p.slip_per_nm * abs(u_r), p.slip_max)
        gl = 1.0 - min(p.slip_ratio + p.slip_per_nm * abs(u_l), p.slip_max)
        m11, m12 = s._minv
        t0 = s.t
        sol = self.solve_ivp(self.rhs, (t0, t0 + dt), self.z, method=self.method,
                             rtol=self.rtol, atol=self.atol,
                             args=(u_r, u_l, m11, m12, gr, gl))
        self.z = sol.y[:, -1]
        s.t = t0 + dt
        s.q = [self.z[0], self.z[1]]
        s.w = [self.z[2], self.z[3]]
        while s.t >= s._next_switch - 1e-9:
            s._switch_payload()

    def measure(self):
        return self.sched.measure()


def closed_loop(plant, ctrl: Controller, n: int) -> list:
    taus = []
    for k in range(n):
        q, q_dot = plant.measure()
        tau = ctrl.compute(k * T, q, q_dot)
        taus.append(tau)
        plant.step(tau, T)
    return taus


def replay(plant, taus) -> np.ndarray:
    for tau in taus:
        plant.step(tau, T)
    if isinstance(plant, IvpPlant):
        return np.array(plant.z[:4])
    return np.array(plant.q + plant.w)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--repeat', type=int, default=5, help='runs of the 60 s loop (best of)')
    args = ap.parse_args()

    print('control-law step [us]')
    print(f'  ASRC special (paper robot)  {law_step_us(AsrcLaw()):7.2f}')
    general = AsrcLaw(AsrcParams(structure='general'))
    print(f'  ASRC general (C != 0)       {law_step_us(general):7.2f}')
    print(f'  ASMC                        {law_step_us(AsmcLaw()):7.2f}')
    print(f'  PID                         {law_step_us(PidLaw()):7.2f}')
    print(f'  ASRC with numpy 2-vectors   {numpy_asrc_step_us():7.2f}   (for scale)')
    per = plant_period_us()
    print(f'plant: {per:.1f} us per 20 ms period, {per / 20:.2f} us per 1 kHz RK4 step')

    c, s = defaults('asrc_controller'), defaults('asrc_simulator')
    walls = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        run(c, s, 60.0)
        walls.append(time.perf_counter() - t0)
    wall = min(walls)
    print(f'60 s paper run (ASRC1, with logging and metrics): {wall * 1e3:.1f} ms, '
          f'{60.0 / wall:.0f}x real time (best of {args.repeat}, one core)')

    # accuracy: replay the run's torques open loop into each integrator
    params = PlantParams.from_values(s)
    n = 3000
    taus = closed_loop(Pioneer3(params), Controller(c), n)
    ref = replay(IvpPlant(params, 'DOP853', 1e-12, 1e-12), taus)
    err_rk4 = np.abs(replay(Pioneer3(params), taus) - ref).max()
    print(f'open-loop replay, 60 s: core RK4 @ 1 kHz max |error| {err_rk4:.2e} '
          f'(wheel angle rad / rate rad/s, vs DOP853 rtol 1e-12)')
    chosen = None
    for rtol in (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10):
        err = np.abs(replay(IvpPlant(params, 'RK45', rtol, rtol * 1e-2), taus) - ref).max()
        print(f'  solve_ivp RK45 rtol {rtol:.0e}: max |error| {err:.2e}')
        if err <= err_rk4:
            chosen = rtol
            break
    if chosen is None:
        chosen = 1e-10
    t0 = time.perf_counter()
    closed_loop(IvpPlant(params, 'RK45', chosen, chosen * 1e-2), Controller(c), n)
    ivp = time.perf_counter() - t0
    t0 = time.perf_counter()
    closed_loop(Pioneer3(params), Controller(c), n)
    core = time.perf_counter() - t0
    print(f'closed loop 60 s, same law: solve_ivp RK45 rtol {chosen:.0e} per 20 ms interval '
          f'{ivp:.2f} s vs core RK4 {core:.3f} s: core is {ivp / core:.0f}x faster')


if __name__ == '__main__':
    main()
