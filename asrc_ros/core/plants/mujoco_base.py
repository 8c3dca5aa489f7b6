"""
What the plants simulated in MuJoCo share: the model from an MJCF, the held command, faults.

A :class:`MujocoPlant` has the joints, encoders (:mod:`~asrc_ros.core.plants.encoders`), motor
limits, payload timer and signals of its analytic twin; only the dynamics are MuJoCo's. The
MJCF is a string its plant builds from its parameters, so they stay one source, and
``mujoco`` is imported when a plant is built, not when a module is. Both integrate with
MuJoCo's RK4 at ``integration_rate_hz``, the command held over the control period. A step
that leaves a state not finite (or that MuJoCo had to reset) is a
:class:`~asrc_ros.core.plants.base.PlantFault`: the plant stays where the step started, its
joints stopped.
"""

from __future__ import annotations

import math
from typing import Sequence

from ..params.errors import InputError, ParameterError
from .base import Plant, PlantFault
from .encoders import EncodedJoints, Encoders

__all__ = ['MujocoPlant', 'mjcf_number']


def mjcf_number(x: float) -> str:
    """Return ``x`` as an MJCF attribute: every digit of the double."""
    return f'{x:.17g}'


class MujocoPlant(EncodedJoints, Plant):
    """A plant in MuJoCo: the model, the held command, faults, the payload timer."""

    labels: tuple[str, ...] = ()
    _DOFS: tuple[str, ...] = ()          # the joints' names in the MJCF, in order

    def __init__(self, params) -> None:
        import mujoco                    # only here: the core imports without it
        self._mj = mujoco
        self.params = params
        self.model = mujoco.MjModel.from_xml_string(self.mjcf(params))
        self.data = mujoco.MjData(self.model)
        self._qadr = [int(self.model.jnt_qposadr[self.model.joint(n).id]) for n in self._DOFS]
        self._dadr = [int(self.model.jnt_dofadr[self.model.joint(n).id]) for n in self._DOFS]
        self._payload_id = self.model.body('payload').id
        self._scratch = mujoco.MjData(self.model)
        self.payload_on, self._payload_index = False, -1
        self._q0 = self._initial_qpos()
        self.reset()

    def _initial_qpos(self):
        return self.data.qpos.copy()

    def reset(self) -> None:
        """At rest at ``t = 0``, joints at 0, no payload."""
        p = self.params
        mujoco = self._mj
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self._q0
        self.t = 0.0
        self.tau_applied = [0.0, 0.0]
        self.saturated = False
        self.saturated_steps = 0
        self.faults = 0
        self.payload_on = False
        self._payload_index = -1
        self._next_switch = p.payload_first_on if p.payload_mass > 0.0 else math.inf
        self.encoders = Encoders(self._counts_per_turn(), p.velocity_window)
        self._write_model()
        mujoco.mj_forward(self.model, self.data)
        self._after_step()

    def _counts_per_turn(self) -> float:
        raise NotImplementedError

    def _write_model(self) -> None:
        """Write the parameters that may change while running (and the payload) into the model."""
        raise NotImplementedError

    def _forces(self, t: float, u: Sequence[float]) -> tuple[float, float]:
        """Return the joint torques over the next integration step: ``u - f(w) - d_s(t)``."""
        raise NotImplementedError

    def _after_step(self) -> None:
        """Update what the plant reports from MuJoCo's state (after every control period)."""

    @property
    def q(self) -> list[float]:
        """True joint angles [rad]."""
        return [float(self.data.qpos[a]) for a in self._qadr]

    @property
    def w(self) -> list[float]:
        """True joint rates [rad/s]."""
        return [float(self.data.qvel[a]) for a in self._dadr]

    def _switch_payload(self) -> None:
        p = self.params
        self.payload_on = not self.payload_on
        if self.payload_on:
            self._payload_index += 1
        self._next_switch += p.payload_on_time if self.payload_on else p.payload_off_time
        self._write_model()

    def _limit(self) -> tuple[float, float]:
        lim = self.params.torque_limit_nm
        return (lim, lim) if isinstance(lim, float) else tuple(lim)

    def step(self, tau: Sequence[float], dt: float) -> None:
        """
        Hold the joint torques ``tau`` [N m] for ``dt`` seconds and integrate (MuJoCo's RK4).

        Clipped to the motors' ``torque_limit_nm`` (``saturated``); ``dt`` split into the
        fewest equal steps not longer than ``1 / integration_rate_hz``, the payload switched
        at the first step due. Raises InputError (nothing changes) or PlantFault (the plant
        stays where the step started, joints stopped), as ``pioneer3`` and ``arm2``.
        """
        u = [float(x) for x in tau]
        if len(u) != 2 or not all(map(math.isfinite, u)):
            raise InputError(f'tau = {list(tau)}: must be 2 finite numbers')
        if not (dt > 0.0 and math.isfinite(dt)):
            raise InputError(f'dt = {dt!r}: must be a finite number > 0')
        clipped = [min(max(x, -m), m) for x, m in zip(u, self._limit())]
        self.saturated = clipped != u
        if self.saturated:
            self.saturated_steps += 1
        self.tau_applied = clipped
        mujoco, model, data = self._mj, self.model, self.data
        n_sub = max(1, math.ceil(dt * self.params.integration_rate_hz - 1e-9))
        h = dt / n_sub
        model.opt.timestep = h
        qpos0, t0 = data.qpos.copy(), self.t
        bad = [mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
               mujoco.mjtWarning.mjWARN_BADQACC]
        for i in bad:                    # MuJoCo resets the state on one, and counts it
            data.warning[i].number = 0
        r_adr, l_adr = self._dadr
        for i in range(n_sub):
            t = t0 + i * h
            while t >= self._next_switch - 1e-9:
                self._switch_payload()
            data.qfrc_applied[r_adr], data.qfrc_applied[l_adr] = self._forces(t, clipped)
            mujoco.mj_step(model, data)
        self.t = t0 + dt
        while self.t >= self._next_switch - 1e-9:     # a change due now shows from now on
            self._switch_payload()
        finite = all(map(math.isfinite, data.qpos)) and all(map(math.isfinite, data.qvel))
        if not finite or any(data.warning[i].number for i in bad):
            data.qpos[:] = qpos0
            data.qvel[:] = 0.0
            data.qacc_warmstart[:] = 0.0
            mujoco.mj_forward(model, data)
            self.tau_applied = [0.0, 0.0]
            self.faults += 1
            raise PlantFault(f'the step to t = {self.t:.3f} s gave a state that is not finite; '
                             'the joints are stopped where they were')
        self._after_step()

    def _check_fixed(self, params, names: Sequence[str]) -> None:
        for name in names:
            if getattr(params, name) != getattr(self.params, name):
                raise ParameterError(name, getattr(params, name), 'cannot change while running')
