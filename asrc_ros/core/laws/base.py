"""
The control laws of the paper, ROS-free: ASRC (general and special case), ASMC and PID.

Notation follows the paper (Roy, Basu Roy, Kar: *Theory and Application on Adaptive-Robust
Control of Euler-Lagrange Systems with Linearly Parametrizable Uncertainty Bound*):

- tracking error ``e = q - q^d``, its rate ``e_dot``, ``xi = [e; e_dot]``;
- filtered error ``e_f = e_dot + Omega e``                                    eq. (r)
- ASRC input ``tau = -e - G e_f - delta_tau`` with the boundary ``varpi``     eq. (input)
- switching gain ``rho_hat = Y(xi)^T theta_hat + gamma``                      eq. (rho) / (rho1)
- adaptive laws for ``theta_hat`` and ``gamma``          eqs. (gain 11), (gain 222), (gain 22)
  or, for the special case C = 0,                        eqs. (gain 13), (gain 223), (gain 23)
- ASMC baseline, switching gain ``K``                                         eq. (asmc 1)

Usage, one call per sample::

    law = AsrcLaw(AsrcParams())          # the paper's gains, special case (wheeled robot)
    for k in range(n):
        tau = law.step(e, e_dot, dt)     # e, e_dot: sequences of n floats; dt: sample period
        law.state.theta_hat, law.state.gamma, law.state.rho_hat, law.state.branch

The gains are integrated by forward Euler over ``dt`` after the input was computed from the
gains of the sample (the input uses the gains the controller had when the sample arrived). The
invariants ``theta_hat_i >= 0`` and ``gamma >= beta`` (eq. low bound) hold after *every* sample:
a decreasing step that would cross a bound stops on it (``state.clipped``). A gain that sits on
its bound then satisfies the growth condition ``{theta_hat_i <= 0} U {gamma <= beta}`` at the next
sample, exactly as the law is written.

Each law's equations are one plain function on sequences (``_asrc_update``,
``_asmc_update``, ``_pid_update``): the classes call it on float lists, for the 2-DOF robot
several times faster than numpy on 2-element arrays (``bench/bench_core.py``), and the
headless loop compiles the very same function with numba (:mod:`asrc_ros.core.loop.fastloop`), so
there is one source of the equations. numpy is used only to validate matrices when a law is
built.

The registry :data:`LAWS` (kind -> class) holds these three and every law a ``law_*`` module
of this package registers (:func:`register`; ``law_slotine_li``: Slotine-Li adaptive
control). A law's class describes itself (its parameter group ``kind``, parameters, signals,
settling band, final gains, whether it needs the torque limit or the joint state, its
compiled branch): the controller's choices, the parameter groups, the metrics' columns and
the bag reader derive from it, and no other module names a law (docs/design.md).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field, fields
from enum import IntEnum
from typing import Literal, Sequence

from ..params.checks import GainMatrix, number, param, validate_fields
from ..params.errors import InputError, ParameterError

__all__ = [
    'Branch', 'GainMatrix', 'AsrcParams', 'AsrcState', 'AsrcLaw', 'AsmcParams', 'AsmcState',
    'AsmcLaw', 'PidParams', 'PidState', 'PidLaw', 'Law', 'make_law', 'law_params',
    'THETA_HAT_MAX', 'GAMMA_MAX', 'K_MAX', 'TORQUE_LIMIT', 'TORQUE_LIMIT_NM',
    'COMMAND_UNITS_PER_NM', 'LAW_PARAMS', 'make_law_from_params', 'LAWS', 'DEFAULT_LAW',
    'register', 'final_gains', 'law_of_signals',
]


class Branch(IntEnum):
    """Which branch of an adaptive law fired at a sample (published as an integer)."""

    #: ASRC: ``||e_f|| < varpi``, gains held, eq. (gain 22)/(gain 23).
    HOLD = 0
    #: ASRC: growth condition true, gains increase; ASMC: ``||s|| > epsilon``.
    GROW = 1
    #: ASRC: the 'otherwise' branch, gains decrease; ASMC: ``||s|| < epsilon``.
    DECAY = -1
    #: ASMC: ``K <= beta``, ``K_dot = beta``.
    FLOOR = 2
    #: PID: no adaptive gain.
    NONE = 3


# ---------------------------------------------------------------------------------------------
# small helpers

def _dof(n) -> int:
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ParameterError('n', n, 'must be an integer >= 1')
    return n


def _read_errors(e: Sequence[float], e_dot: Sequence[float], dt: float,
                 n: int) -> tuple[list[float], list[float]]:
    """Validate one sample's inputs; return them as float lists."""
    e = [float(x) for x in e]
    e_dot = [float(x) for x in e_dot]
    if len(e) != n or len(e_dot) != n:
        raise InputError(f'e and e_dot must have {n} entries, got {len(e)} and {len(e_dot)}')
    for x in e + e_dot:
        if not math.isfinite(x):
            raise InputError(f'e = {e}, e_dot = {e_dot}: every entry must be finite')
    if not (dt > 0.0 and math.isfinite(dt)):
        raise InputError(f'dt = {dt!r}: must be a finite number > 0')
    return e, e_dot


def _check_output(tau: list[float], e: list[float], e_dot: list[float]) -> None:
    """Refuse a sample whose input is not finite, before any state changes."""
    if not all(map(math.isfinite, tau)):
        raise InputError(f'e = {e}, e_dot = {e_dot}: too large, the input is not finite')


# ---------------------------------------------------------------------------------------------
# the equations, once: plain Python on sequences, also compiled into the headless loop
# (asrc_ros.core.loop.fastloop). Index loops in the order of the formulas, so both give the same
# floats; outputs go to the caller's buffers, the state is never touched here.

def _filtered_error(Omega, e, e_dot, e_f):
    """Write ``e_f = e_dot + Omega e``, eq. (r); return ``||e_f||``."""
    n = len(e)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += Omega[i][j] * e[j]
        e_f[i] = e_dot[i] + acc
    ss = 0.0
    for i in range(n):
        ss += e_f[i] * e_f[i]
    return math.sqrt(ss)


def _error_norms(e, e_dot):
    """Return ``(||e||, ||xi||)`` with ``xi = [e; e_dot]``."""
    ss = 0.0
    for i in range(len(e)):
        ss += e[i] * e[i]
    norm_e = math.sqrt(ss)
    ss = 0.0
    for i in range(len(e_dot)):
        ss += e_dot[i] * e_dot[i]
    return norm_e, math.sqrt(norm_e * norm_e + ss)


def _asrc_update(e, e_dot, dt, theta_hat, gamma, G, Omega, varpi, alpha, alpha3, varsigma,
                 beta, theta_max, gamma_max, n_theta, xi_power, tau, e_f, theta_new):
    """
    One ASRC sample: writes ``tau``, ``e_f`` and the updated ``theta_new``.

    Returns ``(gamma_new, rho_hat, norm_e, norm_e_f, norm_xi, e_dot_e, branch, trigger_e,
    trigger_theta, trigger_gamma, clipped)``.
    """
    n = len(e)
    norm_e_f = _filtered_error(Omega, e, e_dot, e_f)                  # eq. (r)
    norm_e, norm_xi = _error_norms(e, e_dot)
    # Y(xi) = [1, ||xi||(, ||xi||^2)]; rho_hat = Y^T theta_hat + gamma     eq. (rho1)/(rho)
    xi2 = norm_xi * norm_xi             # products, not **: they overflow to inf, not raise
    rho_hat = 0.0
    for i in range(n_theta):
        rho_hat += theta_hat[i] * (1.0 if i == 0 else (norm_xi if i == 1 else xi2))
    rho_hat += gamma
    # delta_tau = rho_hat e_f / max(||e_f||, varpi)                       eq. (input)
    scale = rho_hat / (norm_e_f if norm_e_f >= varpi else varpi)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += G[i][j] * e_f[j]
        tau[i] = -e[i] - acc - scale * e_f[i]                          # eq. (input)
    e_dot_e = 0.0
    for i in range(n):
        e_dot_e += e[i] * e_dot[i]
    trig_e = e_dot_e > 0.0
    trig_theta = False
    for i in range(n_theta):
        if theta_hat[i] <= 0.0:
            trig_theta = True
    trig_gamma = gamma <= beta
    clipped = False
    gamma_new = gamma
    if norm_e_f >= varpi:
        if trig_e or trig_theta or trig_gamma:                         # eq. (gain 13)/(gain 11)
            branch = 1
            for i in range(n_theta):
                yi = 1.0 if i == 0 else (norm_xi if i == 1 else xi2)
                new = theta_hat[i] + dt * alpha[i] * yi * norm_e_f
                # projection (not in the paper): a growing step stops on its upper bound
                if new <= theta_max[i]:
                    theta_new[i] = new
                else:
                    theta_new[i] = theta_max[i]
                    clipped = True
            new = gamma + dt * alpha3 * norm_e_f                        # eq. (gain 223)/(222)
            if new <= gamma_max:
                gamma_new = new
            else:
                gamma_new, clipped = gamma_max, True
        else:
            branch = -1
            for i in range(n_theta):
                yi = 1.0 if i == 0 else (norm_xi if i == 1 else xi2)
                new = theta_hat[i] - dt * alpha[i] * yi * norm_e_f
                # eq. (low bound): a decreasing step stops on its bound
                if new >= 0.0:
                    theta_new[i] = new
                else:
                    theta_new[i] = 0.0
                    clipped = True
            xi_pow = xi2 * norm_xi if xi_power == 3 else xi2 * xi2
            new = gamma - dt * varsigma * alpha3 * xi_pow
            if new >= beta:
                gamma_new = new
            else:
                gamma_new, clipped = beta, True
    else:
        branch = 0                                                     # eq. (gain 23)/(gain 22)
        for i in range(n_theta):
            theta_new[i] = theta_hat[i]
    return (gamma_new, rho_hat, norm_e, norm_e_f, norm_xi, e_dot_e, branch, trig_e,
            trig_theta, trig_gamma, clipped)


def _asmc_update(e, e_dot, dt, K, Omega, K_bar, K_max, epsilon, beta, u, s):
    """
    One ASMC sample, eq. (asmc 1): writes ``u`` and ``s = e_f``.

    Returns ``(K_new, norm_s, norm_e, norm_xi, branch, clipped)``.
    """
    n = len(e)
    norm_s = _filtered_error(Omega, e, e_dot, s)                      # s = e_f, eq. (r)
    scale = K / (norm_s if norm_s >= epsilon else epsilon)
    for i in range(n):
        u[i] = -scale * s[i]
    clipped = False
    if K > beta:                                                     # eq. (asmc 1)
        sgn = (norm_s > epsilon) - (norm_s < epsilon)
        branch = 1 if sgn >= 0 else -1
        K_new = K + dt * K_bar * norm_s * sgn
        if K_new < beta:
            K_new, clipped = beta, True
    else:
        branch = 2
        K_new = K + dt * beta
    if K_new > K_max:                                                # projection
        K_new, clipped = K_max, True
    norm_e, norm_xi = _error_norms(e, e_dot)
    return K_new, norm_s, norm_e, norm_xi, branch, clipped


def _pid_update(e, e_dot, dt, integral, kp, ki, kd, i_clamp, torque_limit, tau, integral_new,
                e_f):
    """
    One PID sample: writes ``tau``, the new integral and ``e_f = e_dot + e``.

    Returns ``(norm_e, norm_xi, saturated)``.
    """
    n = len(e)
    saturated = False
    for i in range(n):
        acc = integral[i] + dt * e[i]
        if ki[i] > 0.0:
            bound = i_clamp[i] / ki[i]
            acc = min(max(acc, -bound), bound)
        u = -(kp[i] * e[i] + ki[i] * acc + kd[i] * e_dot[i])
        if abs(u) > torque_limit:
            saturated = True
            # conditional integration: keep the old integral if it pushes further out
            if (u > 0.0) == (-e[i] > 0.0):
                acc = integral[i]
                u = -(kp[i] * e[i] + ki[i] * acc + kd[i] * e_dot[i])
        integral_new[i] = acc
        tau[i] = u
        e_f[i] = e_dot[i] + e[i]
    norm_e, norm_xi = _error_norms(e, e_dot)
    return norm_e, norm_xi, saturated


class _LawBase:
    """Construction and live parameter changes shared by the laws."""

    #: the law's name: its ``controller`` value and its parameter group (``asrc.varpi``)
    kind = ''
    _params_type: type = object
    #: parameters that fix the shape of the adaptive state; they cannot change while running
    FIXED: tuple[str, ...] = ('n',)
    #: the signals whose last value a run's metrics report (``final_<name>``), of those the
    #: record has
    FINAL_GAINS: tuple[str, ...] = ()
    #: the parameter (of the law's group) whose value is the ball ``||e_f|| < band`` the
    #: run's settling time is measured into; '' : no band
    BAND = ''
    #: the parameters get the controller's torque limit in the law's units (``torque_limit``)
    NEEDS_TORQUE_LIMIT = False
    #: ``step`` takes the joint state and the reference's acceleration too (``q``, ``q_dot``,
    #: ``qd_ddot``: keywords), as a regressor of the dynamics needs them
    NEEDS_STATE = False
    #: the law's branch in the compiled headless loop (:mod:`~asrc_ros.core.loop.fastloop`), None:
    #: its runs take the Python loop
    COMPILED: int | None = None
    #: the group had flat parameter names in asrc_ros 0.1 (``config.upgrade`` reads them)
    LEGACY_NAMES = False
    #: fields whose 0.1 flat name was not the field's own: field -> that name
    LEGACY_RENAMED: dict[str, str] = {}
    #: signals only this law records: a record without parameters (a recovered bag) names
    #: its law by them (:func:`law_of_signals`)
    SIGNATURE: tuple[str, ...] = ()

    def __init__(self, params=None) -> None:
        self.params = params if params is not None else self._params_type()
        self.reset()

    def reset(self) -> None:  # pragma: no cover - every law overrides it
        raise NotImplementedError

    def set_params(self, params) -> None:
        """Take new parameters from the next sample on, keeping the adaptive state."""
        for name in self.FIXED:
            if getattr(params, name) != getattr(self.params, name):
                raise ParameterError(name, getattr(params, name),
                                     'cannot change while running; build a new law')
        self.params = params

    @property
    def e_f(self) -> list[float]:
        """The last sample's filtered error ``e_f = e_dot + Omega e``, eq. (r).

        ASMC: ``s``; PID: ``e_dot + e``.
        """
        return self.state.e_f

    @classmethod
    def settling_band(cls, values: dict) -> float | None:
        """Return the band of :attr:`BAND` from a controller's flat parameters (None: none)."""
        value = values.get(f'{cls.kind}.{cls.BAND}') if cls.BAND else None
        return float(value) if isinstance(value, (int, float)) and \
            not isinstance(value, bool) and value > 0 else None


# ---------------------------------------------------------------------------------------------
# ASRC

Structure = Literal['special', 'general']


#: Default upper bounds of the adaptive gains (projection; see :class:`AsrcParams`). Inside
#: B_varpi the input is the gain ``rho_hat / varpi`` on ``e_f``, and the 20 ms sampled loop
#: is stable while ``(rho_hat / varpi) T / lambda_min(M) < 2`` (docs/calibration.md,
#: 'Calibration'). For the default Pioneer profile (``lambda_min(M_R)`` = 14.0 in command
#: units) at the paper's ``varpi = 0.5`` that is ``rho_hat < 700``; these bounds keep
#: ``rho_hat`` at ``||xi|| = varpi`` within 325 (special) / 363 (general), about half of it,
#: while the paper's runs stay far below them (largest theta_hat 92.5, gamma 38.2).
THETA_HAT_MAX = 150.0
GAMMA_MAX = 100.0
#: ASMC's ``K / epsilon`` gain has the same limit, ``K < 700`` at ``epsilon = 0.5``; half of
#: it (the paper's ASMC run reaches 194.7).
K_MAX = 350.0


@dataclass(frozen=True)
class AsrcParams:
    """
    Parameters of ASRC; the defaults are the paper's experiment (Section III-A).

    Parameters
    ----------
    structure : {'special', 'general'}
        ``'special'``: C(q, q_dot) = 0 (the reduced-order wheeled robot), ``Y = [1, ||xi||]``,
        gamma decays with ``||xi||^3``, eqs. (rho1), (gain 13) - (init 1).
        ``'general'``: C != 0, ``Y = [1, ||xi||, ||xi||^2]``, gamma decays with ``||xi||^4``,
        eqs. (rho), (gain 11) - (init).
    n : int
        Degrees of freedom (2 for the robot's wheels).
    G, Omega : scalar, diagonal or full matrix
        Positive definite gains of eq. (input) and eq. (r).
    varpi : float
        Boundary of eq. (input), > 0.
    theta_hat0 : float or sequence
        ``theta_hat_i(t0) > 0``, eq. (init); 2 entries (special) or 3 (general), or one scalar.
    theta_hat_max, gamma_max : float or sequence, float
        Upper bounds of the projection that keeps the gains bounded (not in the paper; see
        :data:`THETA_HAT_MAX`): ``theta_hat_i <= theta_hat_max_i``, ``gamma <= gamma_max``.
    gamma0 : float
        ``gamma(t0) > beta``, eq. (init).
    alpha : float or sequence
        ``alpha_i > 0`` of eq. (gain 11)/(gain 13).
    alpha3, beta, varsigma : float
        Positive scalars of eq. (gain 222)/(gain 223).

    """

    structure: Structure = param(
        'special', 'string', "Uncertainty structure: 'special' (C = 0, Y = [1, |xi|], eqs. "
        "rho1, gain 13-23) or 'general' (Y = [1, |xi|, |xi|^2], eqs. rho, gain 11-22).",
        choices=('special', 'general'), read_only=True)
    n: int = 2
    G: GainMatrix = param(1.0, 'double_array', 'ASRC gain G of eq. (input).', lo=1e-3,
                          hi=1e4, gain_matrix=True, size='n')
    Omega: GainMatrix = param(1.0, 'double_array', 'Omega of e_f = e_dot + Omega e, eq. (r); '
                              'ASRC and ASMC.', lo=1e-3, hi=1e4, gain_matrix=True, size='n')
    varpi: float = param(0.5, 'double', 'ASRC boundary varpi of eq. (input).', lo=1e-3,
                         hi=10.0)
    theta_hat0: float | Sequence[float] = param(
        20.0, 'double_array', 'theta_hat_i(t0) > 0, eq. (init): 1 value for all, or one per '
        'entry (2 special, 3 general).', lo=1e-6, hi=1e4, size='n_theta')
    theta_hat_max: float | Sequence[float] = param(
        THETA_HAT_MAX, 'double_array', 'Projection: theta_hat_i <= theta_hat_max_i (not in the '
        'paper: bounds the adaptation below the sampled loop\'s stability limit).', lo=1e-3,
        hi=1e5, size='n_theta')
    gamma0: float = param(20.0, 'double', 'gamma(t0) > beta, eq. (init).', lo=1e-6, hi=1e4)
    gamma_max: float = param(GAMMA_MAX, 'double', 'Projection: gamma <= gamma_max (not in the '
                             'paper; see theta_hat_max).', lo=1e-3, hi=1e5)
    alpha: float | Sequence[float] = param(10.0, 'double_array', 'alpha_i > 0 of eq. (gain '
                                           '13)/(gain 11).', lo=1e-6, hi=1e4, size='n_theta')
    alpha3: float = param(10.0, 'double', 'alpha_3 of eq. (gain 223)/(gain 222).', lo=1e-6,
                          hi=1e4)
    beta: float = param(0.1, 'double', 'beta: lower bound of gamma, eq. (low bound).',
                        lo=1e-6, hi=1e3)
    varsigma: float = param(10.0, 'double', 'varsigma: decay weight of gamma, eq. (gain 223).',
                            lo=1e-6, hi=1e4)

    def __post_init__(self) -> None:
        if self.structure not in ('special', 'general'):
            raise ParameterError('structure', self.structure, "must be 'special' or 'general'")
        _dof(self.n)
        validate_fields(self)
        if self.gamma0 <= self.beta:
            raise ParameterError('gamma0', self.gamma0,
                                 f'must be > beta = {self.beta:g} (eq. init)')
        if self.gamma0 > self.gamma_max:
            raise ParameterError('gamma0', self.gamma0,
                                 f'must be <= gamma_max = {self.gamma_max:g}')
        for i, (t0, t_max) in enumerate(zip(self.theta_hat0, self.theta_hat_max)):
            if t0 > t_max:
                raise ParameterError('theta_hat0', list(self.theta_hat0),
                                     f'entry {i} must be <= theta_hat_max = '
                                     f'{list(self.theta_hat_max)}')

    @property
    def n_theta(self) -> int:
        """Number of entries of ``theta_hat``: 2 (special case) or 3 (general)."""
        return 2 if self.structure == 'special' else 3

    @property
    def xi_power(self) -> int:
        """Power of ``||xi||`` in the decay of gamma: 3 (gain 223) or 4 (gain 222)."""
        return 3 if self.structure == 'special' else 4


@dataclass
class AsrcState:
    """ASRC's adaptive state and the signals of the last sample."""

    theta_hat: list[float]
    gamma: float
    rho_hat: float = 0.0
    e_f: list[float] = field(default_factory=list)
    norm_e: float = 0.0
    norm_e_f: float = 0.0
    norm_xi: float = 0.0
    e_dot_e: float = 0.0
    branch: Branch = Branch.HOLD
    #: the three parts of the growth condition: e^T e_dot > 0, any theta_hat_i <= 0, gamma <= beta
    triggers: tuple[bool, bool, bool] = (False, False, False)
    #: a step stopped on a bound: eq. (low bound) or the projection's upper bounds
    clipped: bool = False
    #: the gains the last input was computed with (before their update)
    theta_hat_used: list[float] = field(default_factory=list)
    gamma_used: float = math.nan


class AsrcLaw(_LawBase):
    """Adaptive Switching-gain based Robust Control, eqs. (input) - (init) / (init 1)."""

    kind = 'asrc'
    _params_type = AsrcParams
    FIXED = ('n', 'structure')
    FINAL_GAINS = ('theta_hat_0', 'theta_hat_1', 'theta_hat_2', 'gamma')
    BAND = 'varpi'                      # B_varpi, where the gains are held
    SIGNATURE = ('gamma', 'rho_hat')
    COMPILED = 0
    LEGACY_NAMES = True
    params: AsrcParams

    def reset(self) -> None:
        """Restore the initial gains ``theta_hat(t0)``, ``gamma(t0)``."""
        p = self.params
        self.state = AsrcState(theta_hat=list(p.theta_hat0), gamma=p.gamma0)

    def signal_names(self) -> tuple[str, ...]:
        """Return the names of :meth:`signals`."""
        return (*(f'theta_hat_{i}' for i in range(self.params.n_theta)), 'gamma', 'rho_hat',
                'branch', 'trigger_e_dot_e', 'trigger_theta', 'trigger_gamma', 'clipped')

    def signals(self) -> list[float]:
        """Return the last sample's gains (as the input used them) and branch.

        The gains are those before the update.
        """
        s = self.state
        trig = s.triggers
        return [*s.theta_hat_used, s.gamma_used, s.rho_hat, float(int(s.branch)),
                float(trig[0]), float(trig[1]), float(trig[2]), float(s.clipped)]

    def set_params(self, params: AsrcParams) -> None:
        """Take new parameters from the next sample on; gains projected onto the bounds."""
        super().set_params(params)
        s = self.state
        s.theta_hat = [min(max(t, 0.0), t_max)
                       for t, t_max in zip(s.theta_hat, params.theta_hat_max)]
        s.gamma = min(max(s.gamma, params.beta), params.gamma_max)

    def step(self, e: Sequence[float], e_dot: Sequence[float], dt: float) -> list[float]:
        """
        Compute the input of one sample and advance the gains by ``dt``.

        Parameters
        ----------
        e, e_dot : sequence of float
            Tracking error ``q - q^d`` and its rate.
        dt : float
            Sample period in seconds (> 0).

        Returns
        -------
        list of float
            ``tau``, one entry per degree of freedom.

        """
        p = self.params
        s = self.state
        e, e_dot = _read_errors(e, e_dot, dt, p.n)
        tau, e_f, theta_hat = [0.0] * p.n, [0.0] * p.n, [0.0] * p.n_theta
        gamma, rho_hat, norm_e, norm_e_f, norm_xi, e_dot_e, branch, t_e, t_theta, t_gamma, \
            clipped = _asrc_update(e, e_dot, dt, s.theta_hat, s.gamma, p.G, p.Omega, p.varpi,
                                   p.alpha, p.alpha3, p.varsigma, p.beta, p.theta_hat_max,
                                   p.gamma_max, p.n_theta, p.xi_power, tau, e_f, theta_hat)
        _check_output(tau, e, e_dot)
        s.theta_hat_used, s.gamma_used = s.theta_hat, s.gamma
        s.theta_hat = theta_hat
        s.gamma = gamma
        s.rho_hat = rho_hat
        s.e_f = e_f
        s.norm_e = norm_e
        s.norm_e_f = norm_e_f
        s.norm_xi = norm_xi
        s.e_dot_e = e_dot_e
        s.branch = Branch(branch)
        s.triggers = (t_e, t_theta, t_gamma)
        s.clipped = clipped
        return tau


# ---------------------------------------------------------------------------------------------
# ASMC

@dataclass(frozen=True)
class AsmcParams:
    """
    Parameters of the ASMC baseline, eq. (asmc 1); defaults are the paper's (Section III-A).

    Parameters
    ----------
    n : int
        Degrees of freedom.
    Omega : scalar, diagonal or full matrix
        Sliding surface ``s = e_f = e_dot + Omega e``.
    K_bar : float
        Adaptation rate ``K_bar > 0``.
    K0 : float
        ``K(t0) > beta``.
    K_max : float
        Upper bound of ``K`` (projection, not in the paper; see :data:`K_MAX`).
    epsilon : float
        Boundary ``epsilon > 0`` of both the input and the adaptive law.
    beta : float
        The law's lower threshold ``beta > 0`` (the paper does not give ASMC's value).

    """

    n: int = 2
    Omega: GainMatrix = param(1.0, 'double_array', 'Omega of e_f = e_dot + Omega e, eq. (r); '
                              'ASRC and ASMC.', lo=1e-3, hi=1e4, gain_matrix=True, size='n')
    K_bar: float = param(10.0, 'double', 'ASMC adaptation rate K_bar, eq. (asmc 1).',
                         lo=1e-6, hi=1e4)
    K0: float = param(35.0, 'double', 'ASMC K(t0) > beta.', lo=1e-6, hi=1e5)
    K_max: float = param(K_MAX, 'double', 'ASMC projection: K <= K_max (not in the paper).',
                         lo=1e-3, hi=1e5)
    epsilon: float = param(0.5, 'double', 'ASMC boundary epsilon, eq. (asmc 1).', lo=1e-3,
                           hi=10.0)
    beta: float = param(0.1, 'double', 'ASMC threshold beta of eq. (asmc 1).', lo=1e-6,
                        hi=1e3)

    def __post_init__(self) -> None:
        _dof(self.n)
        validate_fields(self)
        if self.K0 <= self.beta:
            raise ParameterError('K0', self.K0, f'must be > beta = {self.beta:g}')
        if self.K0 > self.K_max:
            raise ParameterError('K0', self.K0, f'must be <= K_max = {self.K_max:g}')


@dataclass
class AsmcState:
    """ASMC's switching gain and the signals of the last sample."""

    K: float
    s: list[float] = field(default_factory=list)
    norm_s: float = 0.0
    norm_e: float = 0.0
    norm_xi: float = 0.0
    branch: Branch = Branch.DECAY
    clipped: bool = False
    K_used: float = math.nan


class AsmcLaw(_LawBase):
    """
    Adaptive sliding mode control: ``u = -K s / max(||s||, epsilon)`` with ``s = e_f``.

    Gain law, eq. (asmc 1): ``K_dot = K_bar ||s|| sgn(||s|| - epsilon)`` while ``K > beta``,
    ``K_dot = beta`` otherwise. A decreasing step stops on ``beta``, so ``K >= beta`` after every
    sample, as in continuous time; a growing one stops on ``K_max`` (projection, not in the
    paper).
    """

    kind = 'asmc'
    _params_type = AsmcParams
    FINAL_GAINS = ('K',)
    BAND = 'epsilon'                    # ||s|| < epsilon, where K decays
    SIGNATURE = ('K',)
    COMPILED = 1
    LEGACY_NAMES = True
    LEGACY_RENAMED = {'beta': 'asmc_beta'}     # ASRC's beta kept the flat name
    params: AsmcParams

    @property
    def e_f(self) -> list[float]:
        """The last sample's sliding variable ``s = e_f``, eq. (r)."""
        return self.state.s

    def reset(self) -> None:
        """Restore ``K(t0)``."""
        self.state = AsmcState(K=self.params.K0)

    def signal_names(self) -> tuple[str, ...]:
        """Return the names of :meth:`signals`."""
        return ('K', 'branch', 'clipped')

    def signals(self) -> list[float]:
        """Return the last sample's ``K`` (as the input used it) and branch."""
        s = self.state
        return [s.K_used, float(int(s.branch)), float(s.clipped)]

    def set_params(self, params: AsmcParams) -> None:
        """Take new parameters from the next sample on; ``K`` projected onto ``K_max``."""
        super().set_params(params)
        self.state.K = min(self.state.K, params.K_max)

    def step(self, e: Sequence[float], e_dot: Sequence[float], dt: float) -> list[float]:
        """One sample's input; ``K`` advances by ``dt`` (see :meth:`AsrcLaw.step`)."""
        p = self.params
        st = self.state
        e, e_dot = _read_errors(e, e_dot, dt, p.n)
        u, s = [0.0] * p.n, [0.0] * p.n
        K_new, norm_s, norm_e, norm_xi, branch, clipped = _asmc_update(
            e, e_dot, dt, st.K, p.Omega, p.K_bar, p.K_max, p.epsilon, p.beta, u, s)
        _check_output(u, e, e_dot)
        st.K_used = st.K
        st.K = K_new
        st.s = s
        st.norm_s = norm_s
        st.norm_e = norm_e
        st.norm_xi = norm_xi
        st.branch = Branch(branch)
        st.clipped = clipped
        return u


# ---------------------------------------------------------------------------------------------
# PID

#: The paper's torque is a command unit: its gains command tens to hundreds of them, while the
#: robot's wheels need well under 1 N m. The controller's ``command_units_per_nm`` maps them to
#: N m at its output (docs/calibration.md, 'Calibration').
COMMAND_UNITS_PER_NM = 300.0
#: The actuators' limit: 3.0 N m per wheel (the Pioneer's motors, ``config/pioneer3.yaml``,
#: ``torque_limit_nm``); in command units, 900.
TORQUE_LIMIT_NM = 3.0
TORQUE_LIMIT = TORQUE_LIMIT_NM * COMMAND_UNITS_PER_NM


@dataclass(frozen=True)
class PidParams:
    """
    Independent PID per joint: ``tau_i = -(kp_i e_i + ki_i int e_i + kd_i e_dot_i)``.

    Anti-windup: the integral term ``ki_i int e_i`` is clamped to ``+-i_clamp_i``, and the integral
    does not grow while the output is saturated at ``torque_limit`` in the direction it would
    push (conditional integration).
    """

    n: int = 2
    kp: float | Sequence[float] = param(150.0, 'double_array', 'PID proportional gain per '
                                        'joint (1 or n values).', lo=0.0, hi=1e5, size='n')
    ki: float | Sequence[float] = param(30.0, 'double_array', 'PID integral gain per joint.',
                                        lo=0.0, hi=1e5, size='n')
    kd: float | Sequence[float] = param(60.0, 'double_array', 'PID derivative gain per joint.',
                                        lo=0.0, hi=1e5, size='n')
    i_clamp: float | Sequence[float] = param(60.0, 'double_array', 'PID anti-windup: |ki * '
                                             'integral| <= i_clamp.', lo=0.0, hi=1e5,
                                             size='n')
    #: the limit of the command in the law's units (the controller's ``torque_limit`` times
    #: ``command_units_per_nm``; not a parameter of its own)
    torque_limit: float = TORQUE_LIMIT

    def __post_init__(self) -> None:
        _dof(self.n)
        validate_fields(self)
        object.__setattr__(self, 'torque_limit',
                           number('torque_limit', self.torque_limit, positive=True))


@dataclass
class PidState:
    """PID's integral and the signals of the last sample."""

    integral: list[float]
    norm_e: float = 0.0
    norm_xi: float = 0.0
    saturated: bool = False
    branch: Branch = Branch.NONE
    #: e_dot + e (Omega = I), the filtered error recorded with every law
    e_f: list[float] = field(default_factory=list)


class PidLaw(_LawBase):
    """Per-joint PID with a clamped, conditionally integrated integral term."""

    kind = 'pid'
    _params_type = PidParams
    NEEDS_TORQUE_LIMIT = True           # the anti-windup's conditional integration
    SIGNATURE = ('integral_0',)
    COMPILED = 2
    LEGACY_NAMES = True
    params: PidParams

    def reset(self) -> None:
        """Clear the integral."""
        self.state = PidState(integral=[0.0] * self.params.n)

    def signal_names(self) -> tuple[str, ...]:
        """Return the names of :meth:`signals`."""
        return (*(f'integral_{i}' for i in range(self.params.n)), 'branch', 'clipped')

    def signals(self) -> list[float]:
        """Return the integral after the sample and whether the output was saturated."""
        s = self.state
        return [*s.integral, float(int(s.branch)), float(s.saturated)]

    def step(self, e: Sequence[float], e_dot: Sequence[float], dt: float) -> list[float]:
        """Compute the input of one sample and advance the integral; see :meth:`AsrcLaw.step`."""
        p = self.params
        st = self.state
        e, e_dot = _read_errors(e, e_dot, dt, p.n)
        tau, integral, e_f = [0.0] * p.n, [0.0] * p.n, [0.0] * p.n
        norm_e, norm_xi, saturated = _pid_update(e, e_dot, dt, st.integral, p.kp, p.ki, p.kd,
                                                 p.i_clamp, p.torque_limit, tau, integral, e_f)
        _check_output(tau, e, e_dot)
        st.integral = integral
        st.norm_e = norm_e
        st.norm_xi = norm_xi
        st.saturated = saturated
        st.e_f = e_f
        return tau


#: the law a controller runs unless its ``controller`` parameter names another
DEFAULT_LAW = AsrcLaw.kind

#: kind -> the law's class (its parameters: ``cls._params_type``), in the order of
#: registration: the three laws of this module, then every ``law_*`` module of this package
LAWS: dict[str, type] = {}


def register(cls: type) -> type:
    """Add the law class ``cls`` to :data:`LAWS` under its ``kind`` (a class decorator).

    The kind is its parameter group: a lower-case name of letters, digits and _.
    """
    import re
    if not re.fullmatch(r'[a-z][a-z0-9_]*', cls.kind) or \
            (cls.kind in LAWS and LAWS[cls.kind] is not cls):
        raise ValueError(f'law {cls.__name__}: kind {cls.kind!r} is not a group name or taken')
    LAWS[cls.kind] = cls
    LAW_PARAMS[cls.kind] = cls._params_type
    return cls


#: kind -> the parameter dataclass of that law
LAW_PARAMS: dict[str, type] = {}
for _cls in (AsrcLaw, AsmcLaw, PidLaw):
    register(_cls)

Law = _LawBase


def final_gains() -> tuple[str, ...]:
    """Return every law's :attr:`~_LawBase.FINAL_GAINS`, in the registry's order, once each."""
    return tuple(dict.fromkeys(g for cls in LAWS.values() for g in cls.FINAL_GAINS))


def law_of_signals(names) -> str:
    """Return the law whose :attr:`~_LawBase.SIGNATURE` ``names`` hold ('' : none)."""
    have = set(names)
    for kind, cls in LAWS.items():
        if cls.SIGNATURE and have.issuperset(cls.SIGNATURE):
            return kind
    return ''


def law_params(kind: str, values: dict):
    """
    Build the validated parameters of law ``kind`` from a flat name -> value mapping.

    ``values`` are the law's own field names (``varpi``, ``G`` ...); any other name is refused
    (a typo must not run with the default). A node's parameters go through
    :class:`~asrc_ros.core.loop.session.ControllerConfig` instead (``asrc.varpi`` ...).
    """
    if kind not in LAWS:
        raise ParameterError('controller', kind, f'must be one of {sorted(LAWS)}')
    cls = LAW_PARAMS[kind]
    names = [f.name for f in fields(cls)]
    for name, value in values.items():
        if name not in names:
            close = difflib.get_close_matches(str(name), names, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ''
            raise ParameterError(name, value, f'is not a parameter of {kind} '
                                              f'({", ".join(names)}){hint}')
    return cls(**values)


def make_law_from_params(kind: str, params) -> Law:
    """Build law ``kind`` from its validated parameter dataclass."""
    return LAWS[kind](params)


def make_law(kind: str, values: dict | None = None) -> Law:
    """Build law ``kind`` (a key of :data:`LAWS`) from a flat parameter mapping."""
    params = law_params(kind, values or {})
    return LAWS[kind](params)


def _discover() -> None:
    """Import every module of this package but this one: each registers its law(s)."""
    import importlib
    import os
    import pkgutil
    here = [os.path.dirname(os.path.abspath(__file__))]
    for info in sorted(pkgutil.iter_modules(here), key=lambda m: m.name):
        if info.name != __name__.rsplit('.', 1)[-1]:
            importlib.import_module(f'{__package__}.{info.name}')


_discover()
