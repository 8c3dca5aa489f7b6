"""
The faults of issue 7, deterministically: the controller's session and the plant in simulated time.

Each fault sequence of ``test_faults.py`` (which keeps, over real DDS, only what is about
processes and DDS) is driven here through what ``asrc_controller`` does with each JointState
(:class:`~asrc_ros.core.loop.session.ControlSession`: ``on_message``, ``reset``, ``set_enabled``,
``check_update``, ``update``) and what ``asrc_simulator`` does with each command (the plant
of :func:`~asrc_ros.core.plants.base.make_plant` holding the last one, zero after
``command_timeout``), in a Python loop on a simulated clock: a 27 s wait or a 14 s disable
costs nothing, and every run gives the same floats. Two parts of the nodes are not in the
core and are restated by :class:`Bench` (a few lines each): the controller's wall-clock
watchdog (``sensor_timeout`` without a valid sample: zero torque) and the simulator's
``command_timeout``.

The assertions are those of the ROS tests: every torque (commanded and applied) finite and
within ``torque_limit``, every adaptive gain finite and within its projection bound, every
joint state finite; and, after the fault ends, normal tracking within RECOVER seconds: the
RMS of ``||e||`` over the next WINDOW seconds at most twice its fault-free value.
"""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from asrc_ros.core.config.files import check_value, load_params
from asrc_ros.core.params.errors import AsrcError
from asrc_ros.core.loop.experiment import run
from asrc_ros.core.laws.asrc import GAMMA_MAX, THETA_HAT_MAX
from asrc_ros.core.laws.asmc import K_MAX
from asrc_ros.core.params.paper import TORQUE_LIMIT, TORQUE_LIMIT_NM
from asrc_ros.core.plants.base import make_plant
from asrc_ros.core.config.schema import NODES, validate
from asrc_ros.core.loop.session import ControlSession

CONFIG = Path(__file__).resolve().parents[1] / 'config'
RECOVER = 3.0          # seconds after a fault ends until tracking must be normal again
WINDOW = 2.0           # seconds over which "normal" is judged
NS = 1_000_000_000
#: the simulator stamps with the wall clock: a run starts at some large, odd time
EPOCH_NS = 1_718_000_000 * NS + 123_456_789


def paper_params(law: str = 'asrc') -> dict:
    """The parameters of both nodes for ``law`` on the paper's robot (config/*.yaml)."""
    return load_params([CONFIG / 'pioneer3.yaml',
                        CONFIG / f"{'asrc1' if law == 'asrc' else law}.yaml"])


def _fault_free() -> float:
    """RMS ||e|| of the fault-free paper run (headless, same code) over t in [2, 20] s."""
    params = paper_params()
    s = run(params['asrc_controller'], params['asrc_simulator'], 20.0).signals
    e = s['norm_e'][s['t'] >= 2.0]
    return float(np.sqrt(np.mean(e ** 2)))


FAULT_FREE = _fault_free()
BOUND = 2.0 * FAULT_FREE


def joint_state(stamp_ns: int, q, w=None, names=('right_wheel_joint', 'left_wheel_joint')):
    """A sensor_msgs/JointState as the session reads it (name, position, velocity, stamp)."""
    sec, nanosec = divmod(stamp_ns, NS)
    return SimpleNamespace(name=list(names), position=list(q),
                           velocity=list(w) if w is not None else [], effort=[],
                           header=SimpleNamespace(stamp=SimpleNamespace(sec=sec,
                                                                        nanosec=nanosec)))


class Bench:
    """
    Both nodes' logic on one simulated clock: the session as the controller node drives it,
    the plant as the simulator steps it.

    Each :meth:`tick` is one simulator period: the plant is measured and its JointState
    delivered to the controller (unless it is stopped, when the newest one waits, as the
    node's depth-1 reader keeps it), the controller answers (the command is on the wire at
    once), its watchdog looks at the age of the last valid sample, and the plant steps one
    period with the command it holds. Records, with their simulated times: every state the
    controller publishes (a dict by signal name, with ``_stamp``), every command, every joint
    state.
    """

    def __init__(self, params: dict, simulator: bool = True, sim_rate_hz: float | None = None):
        self.ctrl_values = dict(params['asrc_controller'])
        self.sim_values = dict(params['asrc_simulator'])
        if sim_rate_hz is not None:
            self.sim_values['rate_hz'] = sim_rate_hz
        self.session = ControlSession(validate('asrc_controller', self.ctrl_values))
        self.sim_config = validate('asrc_simulator', self.sim_values)
        self.names = self.session.signal_names
        s = self.session.config.session
        self.n = s.n
        self.units = s.command_units_per_nm
        self.now = 0                            # simulated wall time [ns]
        self.cmd = (0.0,) * self.n              # the simulator's last command [N m]
        self.cmd_at: int | None = None
        self.last_valid: int | None = None      # the controller's last valid sample
        self.stale = False
        self.stopped = False                    # the controller process SIGSTOPped
        self.held = None                        # the newest sample its reader keeps
        self.states: list[tuple[float, dict]] = []
        self.torques: list[tuple[float, tuple[float, ...]]] = []
        self.joints: list[tuple[float, list[float], list[float]]] = []
        self.outcomes: list[str] = []
        self.plant = None
        self.faults = 0
        if simulator:
            self.start_simulator()

    # -- the simulator ---------------------------------------------------------------------

    @property
    def sim_period_ns(self) -> int:
        return int(round(NS / self.sim_config.node.rate_hz))

    def start_simulator(self) -> None:
        """A new simulator process: the plant at rest at q = 0, no command yet."""
        if self.plant is not None:
            self.faults += self.plant.faults
        self.plant = make_plant(self.sim_config.plant)
        self.cmd, self.cmd_at = (0.0,) * self.n, None

    def kill_simulator(self) -> None:
        """SIGKILL: the plant stops publishing at once."""
        self.faults += self.plant.faults
        self.plant = None

    def _applied(self) -> tuple[float, ...]:
        """The simulator's command: the last one, zero after command_timeout without one."""
        timeout = int(round(self.sim_config.node.command_timeout * NS))
        if self.cmd_at is None or self.now - self.cmd_at > timeout:
            return (0.0,) * self.n
        return self.cmd

    # -- the controller node ---------------------------------------------------------------

    def deliver(self, msg) -> str:
        """One JointState arriving at the controller node (``_on_joint_state``)."""
        if self.stopped:
            self.held = msg                     # depth 1: the newest replaces the one held
            return 'held'
        reanchors = self.session.reanchors
        out = self.session.on_message(msg)
        self.outcomes.append(out.kind)
        if out.kind == 'rejected':
            return out.kind
        self.last_valid, self.stale = self.now, False
        if out.kind in ('repeat', 'disabled', 'command'):
            self.send(out.tau)
        if out.kind == 'command':
            state = dict(zip(self.names, self.session.record(self.stale)))
            state['_stamp'] = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
            state['_reanchored'] = self.session.reanchors != reanchors
            self.states.append((self.now / NS, state))
        return out.kind

    def send(self, tau) -> None:
        """A command on the wire, taken by the simulator (if one runs) at once."""
        tau = tuple(float(x) for x in tau)
        self.torques.append((self.now / NS, tau))
        self.cmd, self.cmd_at = tau, self.now

    def watchdog(self) -> None:
        """The node's ``_on_watchdog``: no valid sample for sensor_timeout -> zero torque."""
        if self.last_valid is None or self.stopped:
            return                              # nothing commanded yet (or not running)
        timeout = self.session.config.session.sensor_timeout
        if self.now - self.last_valid > int(round(timeout * NS)):
            self.stale = True
            self.send((0.0,) * self.n)

    def stop_controller(self) -> None:
        """SIGSTOP: the controller takes nothing, sends nothing; its reader keeps the newest."""
        self.stopped = True

    def continue_controller(self) -> None:
        """SIGCONT: the one sample held is taken first."""
        self.stopped = False
        held, self.held = self.held, None
        if held is not None:
            self.deliver(held)

    # -- the loop --------------------------------------------------------------------------

    def tick(self) -> None:
        """One period of the simulator (of the controller when no simulator runs)."""
        period = self.sim_period_ns if self.plant is not None else self.session.period_ns
        if self.plant is not None:
            q, w = self.plant.measure()
            self.deliver(joint_state(EPOCH_NS + self.now, q, w))
        self.watchdog()
        if self.plant is not None:
            tau = self._applied()
            self.plant.step(tau, period / NS)
            q, w = self.plant.measure()
            self.joints.append((self.now / NS, list(q) + list(w), list(self.plant.tau_applied)))
        self.now += period

    def run(self, seconds: float) -> None:
        """Run ``seconds`` of simulated time."""
        end = self.now + int(round(seconds * NS))
        while self.now < end:
            self.tick()

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return self.now / NS

    def since(self, t0: float, t1: float = math.inf) -> list[dict]:
        """Return the controller states published in ``[t0, t1)`` (simulated seconds)."""
        return [s for t, s in self.states if t0 <= t < t1]

    def rms_e(self, t0: float, t1: float) -> float:
        """RMS of ``||e||`` over the states published in ``[t0, t1)``."""
        window = self.since(t0, t1)
        assert window, f'no controller state between {t0:.2f} and {t1:.2f}'
        return math.sqrt(sum(s['norm_e'] ** 2 for s in window) / len(window))

    # -- parameters ------------------------------------------------------------------------

    def set_parameters(self, node: str, changes: dict) -> str:
        """
        A parameter change as the node takes it: '' if accepted, else the refusal's reason.

        rclpy refuses a value of the wrong ROS type and a read-only parameter before the
        node's callback (here: the core's statement of the ROS types, ``check_value``, and the
        schema's read-only flag); the callback then validates the whole set as at start-up
        (``validate``) and, for the controller, whether it may replace the running one
        (``check_update``), for the simulator whether the plant takes it (``set_params``).
        """
        specs = {s.name: s for s in NODES[node]}
        for name, value in changes.items():
            spec = specs.get(name)
            if spec is None:
                return f'{name}: no such parameter'
            reason = ros_type_refusal(spec, value)
            if reason:
                return reason
            if spec.read_only:
                return f'{name}: read-only'
        return self.core_refusal(node, changes)

    def core_refusal(self, node: str, changes: dict, apply: bool = True) -> str:
        """The node's callback alone: '' if it takes ``changes`` (then applied), else why not."""
        values = self.ctrl_values if node == 'asrc_controller' else self.sim_values
        candidate = {**values, **changes}
        try:
            config = validate(node, candidate)
            if node == 'asrc_controller':
                self.session.check_update(config)
            elif apply and self.plant is not None:
                self.plant.set_params(config.plant)
        except AsrcError as exc:
            return str(exc)
        if apply:
            values.update(changes)
            if node == 'asrc_controller':
                self.session.update(config)
            else:
                self.sim_config = config
        return ''


def ros_type_refusal(spec, value) -> str:
    """Why ROS refuses ``value`` for ``spec``'s declared type ('' if the type is right)."""
    if isinstance(value, list) and not value and spec.kind.endswith('_array'):
        return ''                               # an empty array of the declared type
    try:
        check_value(spec, value)
    except ValueError as exc:
        return str(exc)
    return ''


def assert_bounded(states, torques, joints, gamma_max: float = GAMMA_MAX) -> None:
    """Every torque and gain bounded and finite, every joint state finite (both tests')."""
    assert states and torques and joints
    for _, s in states:
        for label in ('r', 'l'):
            tau = s[f'tau_{label}']
            assert math.isfinite(tau) and abs(tau) <= TORQUE_LIMIT, (label, tau)
        gains = [name for name in ('theta_hat_0', 'theta_hat_1', 'gamma', 'K') if name in s]
        assert gains or 'integral_0' in s, list(s)          # each law records its own gains
        for name, bound in (('theta_hat_0', THETA_HAT_MAX), ('theta_hat_1', THETA_HAT_MAX),
                            ('gamma', gamma_max), ('K', K_MAX)):
            if name in s:
                assert math.isfinite(s[name]) and s[name] <= bound, (name, s[name])
    for _, tau in torques:                              # N m on the wire
        assert all(math.isfinite(x) and abs(x) <= TORQUE_LIMIT_NM for x in tau), tau
    for _, qw, effort in joints:
        assert all(map(math.isfinite, qw + effort)), (qw, effort)
        assert all(abs(x) <= TORQUE_LIMIT_NM for x in effort), effort


def assert_healthy(bench: Bench, gamma_max: float = GAMMA_MAX) -> None:
    """Every torque and gain bounded and finite, every joint state finite, no plant fault."""
    assert_bounded(bench.states, bench.torques, bench.joints, gamma_max)
    assert bench.faults + (bench.plant.faults if bench.plant is not None else 0) == 0


def assert_recovers(bench: Bench, t_end: float) -> float:
    """Normal tracking RECOVER s after ``t_end``: RMS ||e|| over WINDOW s within BOUND."""
    bench.run(max(0.0, t_end + RECOVER + WINDOW - bench.t))
    rms = bench.rms_e(t_end + RECOVER, t_end + RECOVER + WINDOW)
    assert rms <= BOUND, f'RMS |e| {rms:.3f} rad {RECOVER:g} s after the fault, ' \
                         f'fault-free {FAULT_FREE:.3f}'
    return rms


# ----------------------------------------------------------------------------- the bench

def test_fault_free_reference_is_the_paper_robot_tracking():
    # the yardstick itself: the paper's robot settles to about 0.46 rad of wheel error
    assert 0.3 < FAULT_FREE < 0.7


def test_the_bench_without_a_fault_is_the_headless_run():
    # the bench is the loop asrc_run runs (measure, answer, step): the same record, so any
    # difference in the fault tests below is the fault's
    params = paper_params()
    bench = Bench(params)
    bench.run(20.0)
    ref = run(params['asrc_controller'], params['asrc_simulator'], 20.0, compiled=False).signals
    got = np.array([s['norm_e'] for _, s in bench.states])
    assert len(got) == len(ref['norm_e']) == 1000
    np.testing.assert_allclose(got, ref['norm_e'], rtol=1e-12, atol=1e-12)
    assert bench.states[0][1]['norm_e'] == pytest.approx(math.pi / 10 * math.sqrt(2))
    assert bench.rms_e(2.0, 20.0) == pytest.approx(FAULT_FREE, rel=1e-6)
    assert_healthy(bench)


# ----------------------------------------------------------------------------- the table rows

def test_reset_then_disabled_14_s_then_enabled_tracks_again():
    params = paper_params()
    bench = Bench(params)
    bench.run(3.0)
    before = bench.session.reanchors
    bench.session.reset()                      # ~/reset
    bench.tick()
    # the adaptive state back at its initial values (the record shows the gains the command
    # used, before its update): gamma(t0), theta_hat(t0) of config/asrc1.yaml
    first = bench.states[-1][1]
    assert (first['gamma'], first['theta_hat_0'], first['theta_hat_1']) == (20.0, 20.0, 20.0)
    n = len(bench.states)
    bench.session.set_enabled(False)           # ~/enable false: the node sends a zero at once
    bench.send((0.0, 0.0))
    t_off = bench.t
    bench.run(14.0)
    # disabled: zero torque answers every sample, nothing is stepped, the motors get zero
    assert len(bench.states) == n
    assert all(tau == (0.0, 0.0) for t, tau in bench.torques if t >= t_off)
    assert all(abs(e[0]) < 1e-9 and abs(e[1]) < 1e-9 for t, _, e in bench.joints if t >= t_off)
    assert bench.outcomes[-700:] == ['disabled'] * 700
    bench.session.set_enabled(True)
    t_on = bench.t
    assert_recovers(bench, t_on)
    assert_healthy(bench)
    after = bench.since(t_on)
    assert after[0]['_reanchored'] and bench.session.reanchors == before + 1
    assert after[-1]['enabled'] == 1.0
    # bumpless: the first command after the re-anchor is small, no jump to the limit
    assert max(abs(s['tau_r']) + abs(s['tau_l']) for s in after[:5]) < 300.0   # of 2 x 900


def test_simulator_killed_and_started_again_while_the_controller_runs():
    bench = Bench(paper_params())
    bench.run(3.0)
    last_valid = bench.last_valid / NS
    bench.kill_simulator()
    t_kill = bench.t
    bench.run(2.0)
    # the watchdog zeroes the torque at its first look after sensor_timeout without a valid
    # sample (a look every period), and goes on zeroing it: nothing else is sent meanwhile
    timeout, period = 0.1, 0.02
    sent = [(t, tau) for t, tau in bench.torques if t >= t_kill]
    assert sent and all(tau == (0.0, 0.0) for _, tau in sent)
    assert timeout < sent[0][0] - last_valid <= timeout + period + 1e-9
    assert len(sent) == pytest.approx((bench.t - sent[0][0]) / period, abs=1)
    assert bench.stale
    bench.start_simulator()                    # the plant restarts at q = 0, the clock runs on
    t_back = bench.t
    assert_recovers(bench, t_back)
    assert_healthy(bench)
    after = bench.since(t_back)
    assert after[0]['_reanchored'] and not bench.stale and after[0]['stale'] == 0.0
    assert bench.session.reanchors == 1
    assert 'after the last one' in bench.session.reason


def test_controller_started_27_s_before_the_simulator():
    params = paper_params()
    bench = Bench(params, simulator=False)
    bench.run(27.0)
    assert not bench.torques                   # nothing to command yet, nothing sent
    bench.start_simulator()
    t_first = bench.t
    bench.tick()
    first = bench.states[0][1]
    assert first['t'] == 0.0 and first['norm_e'] == pytest.approx(math.pi / 10 * math.sqrt(2))
    assert_recovers(bench, t_first)
    assert_healthy(bench)
    # the first sample anchors the session: from then on, the fault-free run exactly
    ref = run(params['asrc_controller'], params['asrc_simulator'], 5.0, compiled=False).signals
    got = np.array([s['norm_e'] for s in bench.since(t_first)][:250])
    np.testing.assert_allclose(got, ref['norm_e'], rtol=1e-12, atol=1e-12)


def test_one_joint_state_stamped_far_in_the_future():
    bench = Bench(paper_params())
    bench.run(3.0)
    before = bench.session.reanchors
    far = (2 ** 31 - 1) * NS
    q, w = bench.plant.measure()
    t_bad = bench.t
    assert bench.deliver(joint_state(far, q, w)) == 'command'
    assert bench.states[-1][1]['_stamp'] == far and bench.states[-1][1]['_reanchored']
    assert_recovers(bench, t_bad)
    assert_healthy(bench)
    after = bench.since(t_bad)
    # the far stamp and the first sample after it (far before it: a restarted source)
    # re-anchor; nothing is refused for good, every sample after it is answered
    assert bench.session.reanchors == before + 2 and after[1]['_reanchored']
    assert bench.session.rejected == 0
    assert len(after) == 1 + 50 * (RECOVER + WINDOW)


@pytest.mark.parametrize('delivered, span', [(1.0, 10.0), (0.3, 4.0)])
def test_joint_states_faster_than_the_control_rate(delivered, span):
    """The simulator at 5 kHz for ``span`` s, the controller at its 50 Hz.

    ``delivered``: the share of the samples that reach the controller's callback (its reader
    keeps the newest only: on a loaded host most are overwritten before it takes them).
    """
    bench = Bench(paper_params(), sim_rate_hz=5000.0)
    rng = np.random.default_rng(3)
    deliver = bench.deliver
    bench.deliver = lambda msg: deliver(msg) if rng.random() < delivered else 'dropped'
    bench.run(0.5)
    t0 = bench.t
    s0 = bench.states[-1][1]
    bench.run(span)
    s1 = bench.states[-1][1]
    # the law integrates the true elapsed time: 20 s of adaptation in 20 s (not 830 s)
    assert s1['t'] - s0['t'] == pytest.approx(span, abs=0.011)
    # at most one law step per half period: the stamps it stepped on are >= T/2 = 10 ms
    # apart, and the samples between them were skipped, not stepped
    after = bench.since(t0)
    gaps = [b['_stamp'] - a['_stamp'] for a, b in zip(after, after[1:])]
    assert min(gaps) >= 10_000_000, sorted(gaps)[:5]
    steps = len(after)
    if delivered == 1.0:                       # every sample: a step exactly every 10 ms
        assert set(gaps) == {10_000_000} and steps == 100 * span
        assert s1['skipped_samples'] - s0['skipped_samples'] == 5000 * span - steps
    assert s1['skipped_samples'] - s0['skipped_samples'] > 0
    assert steps <= 2 * 50 * span * 1.1
    assert bench.session.rejected == 0 and bench.session.reanchors == 0
    assert bench.rms_e(t0 + span / 2, t0 + span) <= BOUND
    assert_healthy(bench)


def test_controller_stopped_for_a_second_acts_on_fresh_samples():
    bench = Bench(paper_params())
    bench.run(3.0)
    gamma_before = bench.states[-1][1]['gamma']
    before = bench.session.reanchors
    held = bench.cmd
    bench.stop_controller()                    # SIGSTOP
    t_stop = bench.t
    bench.run(1.0)
    # nothing sent; the simulator holds the last command for command_timeout, then zero
    assert not [t for t, _ in bench.torques if t >= t_stop]
    applied = [(t, e) for t, _, e in bench.joints if t >= t_stop]
    assert all(e == pytest.approx(list(held)) for t, e in applied if t <= t_stop + 0.2 - 0.02)
    assert all(e == [0.0, 0.0] for t, e in applied if t > t_stop + 0.2)
    t_cont = bench.t
    bench.continue_controller()                # SIGCONT: the sample held is taken first
    assert_recovers(bench, t_cont)
    assert_healthy(bench)
    after = bench.since(t_cont)
    # only the newest sample is kept (not a backlog of 50): the one held is the only one
    # older than the wake-up, and the second-long stamp gap re-anchors the session
    stale = [s for s in after if s['_stamp'] < EPOCH_NS + t_cont * NS]
    assert len(stale) == 1 and stale[0]['_stamp'] == EPOCH_NS + int(t_cont * NS) - 20_000_000
    assert after[0]['_reanchored'] and bench.session.reanchors == before + 1
    assert abs(after[1]['gamma'] - gamma_before) < 1.0


# ----------------------------------------------------------------------------- fuzz

def fuzz_messages(n: int, seed: int = 7) -> list[bytes]:
    """``n`` random JointStates as raw CDR (so any name, length or stamp goes on the wire)."""
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    rng = np.random.default_rng(seed)
    specials = np.array([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -5e-324,
                         1e-308, 0.0, 1e154, 3.0])
    names_pool = [['right_wheel_joint', 'left_wheel_joint'],
                  ['left_wheel_joint', 'right_wheel_joint', 'caster'],
                  ['right_wheel_joint', 'left_wheel_joint', 'right_wheel_joint'],
                  ['right_wheel_joint\x00x', 'left_wheel_joint'], ['right_wheel_joint'], [],
                  ['a', 'b'], ['right_wheel_joint', 'left_wheel_joint', '']]
    t_ns = 10 ** 9
    out = []
    for _ in range(n):
        names = names_pool[rng.integers(len(names_pool))] if rng.random() < 0.4 \
            else names_pool[0]
        size = len(names) if rng.random() < 0.8 else int(rng.integers(0, 5))

        def values(k):
            v = rng.normal(0.0, 5.0, k)
            mask = rng.random(k) < 0.2
            v[mask] = rng.choice(specials, mask.sum())
            return v
        jump = rng.random()
        if jump < 0.05:
            t_ns -= int(rng.integers(1, 10 ** 10))                   # backward
        elif jump < 0.08:
            t_ns += int(rng.integers(10 ** 9, 10 ** 17))             # far forward
        elif jump < 0.5:
            t_ns += int(rng.integers(0, 2_000_000))                  # a burst
        else:
            t_ns += 20_000_000
        sec, nanosec = divmod(max(t_ns, 0), 10 ** 9)
        if rng.random() < 0.02:
            nanosec = 2 ** 32 - 1                                    # not a valid Time
        sec = min(sec, 2 ** 31 - 1)
        m = T['sensor_msgs/msg/JointState'](
            header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
                sec=int(sec), nanosec=int(nanosec)), frame_id=''),
            name=list(names), position=values(size),
            velocity=values(size if rng.random() < 0.8 else int(rng.integers(0, 4))),
            effort=values(0))
        out.append(bytes(ts.serialize_cdr(m, 'sensor_msgs/msg/JointState')))
    return out


def decoder():
    """The controller node's decoding of joint_states: rosbags', which keeps an embedded NUL."""
    from rosbags.typesys import Stores, get_typestore
    deserialize = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr
    return lambda raw: deserialize(raw, 'sensor_msgs/msg/JointState')


def test_twelve_thousand_random_joint_states_then_the_simulator_tracking_recovers():
    bench = Bench(paper_params(), simulator=False)
    decode = decoder()
    raws = fuzz_messages(12_000)
    for raw in raws:                         # paced as the ROS test paced them, 0.8 ms apart
        bench.deliver(decode(raw))
        bench.watchdog()
        bench.now += 800_000
    for _, tau in bench.torques:
        assert all(math.isfinite(x) and abs(x) <= TORQUE_LIMIT_NM for x in tau), tau
    s = bench.session
    commands = len(bench.states)
    # every message was answered or refused for a reason, none lost (the node's reader took
    # each: here nothing is overwritten)
    assert len(bench.outcomes) == 12_000
    assert s.rejected + s.skipped + s.repeats + commands == 12_000
    assert s.rejected > 2000 and commands > 500 and s.reanchors > 50
    assert {'command', 'rejected', 'skipped'} <= set(bench.outcomes)
    bench.start_simulator()
    t_sim = bench.t
    assert_recovers(bench, t_sim)
    assert_healthy(bench)


def test_random_joint_states_among_the_simulator_s_and_tracking_recovers():
    # random messages (hypothesis) interleaved with a running loop's samples: never a
    # non-finite or excessive command, every message accounted for, then normal tracking
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st
    decode = decoder()
    pool = fuzz_messages(2000, seed=11)

    @settings(max_examples=40, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(st.lists(st.tuples(st.integers(0, len(pool) - 1), st.integers(0, 3)),
                    min_size=1, max_size=60))
    def check(draws):
        bench = Bench(paper_params())
        bench.run(0.5)
        for i, ticks in draws:
            bench.deliver(decode(pool[i]))
            for _ in range(ticks):
                bench.tick()
        s = bench.session
        assert s.rejected + s.skipped + s.repeats + len(bench.states) == len(bench.outcomes)
        t_end = bench.t
        assert_recovers(bench, t_end)
        assert_healthy(bench)
    check()


# ----------------------------------------------------------------------------- parameters

def bad_values(spec) -> list:
    """Values every parameter of this kind must refuse: wrong type, not finite, absurd,
    beyond its range."""
    if spec.kind == 'double':
        bad = [1, 'text', True, math.nan, math.inf, -math.inf, 1e308, -1e308,
               spec.lo - abs(spec.lo) - 1.0, spec.hi * 2.0 + 1.0]
        if spec.lo > 1e-308:
            bad.append(1e-308)
        return bad
    if spec.kind == 'double_array':
        n = len(spec.default)
        bad = [[math.nan] * n, [math.inf] * n, [1e308] * n, [-1e308] * n, [spec.hi * 2 + 1] * n,
               [spec.lo - abs(spec.lo) - 1.0] * n, ['x'] * n, 1.0, []]
        if spec.lo > 1e-308:
            bad.append([1e-308] * n)
        if spec.name not in ('pioneer3.payload_positions',):
            bad.append([1.0] * 7)                                    # no law has 7 entries
        return bad
    if spec.kind == 'integer':
        return [1.5, 'x', int(spec.lo) - 1, int(spec.hi) + 1, -(2 ** 62)]
    if spec.kind == 'string':
        return [1.0, 'no-such-choice'] if spec.choices else [1.0, ['a']]
    if spec.kind == 'bool':
        return ['yes', 1]
    if spec.kind == 'string_array':
        return [1.0, 'text', [1.0], ['a', 'a']]
    raise AssertionError(spec)


#: sets that break a precondition of the whole parameter set (each value alone in range)
BROKEN_SETS = {
    'asrc_controller': [{'asrc.gamma0': 150.0}, {'asrc.beta': 25.0}, {'asmc.K0': 400.0},
                        {'asrc.theta_hat0': [160.0, 20.0]}, {'asrc.gamma_max': 10.0},
                        {'sensor_timeout': 0.01}, {'trajectory.lawnmower_ramp_time': 2.0},
                        {'asrc.G': [1.0, 2.0, 2.0, 1.0]},
                        {'asmc.Omega': [1.0, 0.5, 0.0, 1.0]}, {'asmc.beta': 50.0},
                        {'torque_limit': [1.0, 2.0, 3.0]}],
    'asrc_simulator': [{'pioneer3.slip_ratio': 0.5}, {'command_timeout': 0.01},
                       {'pioneer3.payload_on_time': 0.0, 'pioneer3.payload_off_time': 0.0},
                       {'arm2.com_distances': [0.1, 0.3]}],
}


def assert_nothing_taken(bench: Bench, params: dict, config, sim_config) -> None:
    """No refused change reached the session or the simulator; the loop ran on as before."""
    assert bench.session.config is config and bench.sim_config is sim_config
    assert bench.ctrl_values == params['asrc_controller']
    assert bench.sim_values == params['asrc_simulator']
    # the run is the fault-free run of these parameters, float for float
    ref = run(params['asrc_controller'], params['asrc_simulator'], bench.t,
              compiled=False).signals
    got = np.array([s['norm_e'] for _, s in bench.states])
    np.testing.assert_allclose(got, ref['norm_e'][:len(got)], rtol=1e-12, atol=1e-12)
    assert len(got) == len(ref['norm_e'])


@pytest.mark.parametrize('law', ['asrc', 'asmc', 'pid', 'slotine_li'])
def test_every_parameter_refuses_every_bad_value_while_the_loop_tracks(law):
    params = paper_params(law)
    bench = Bench(params)
    bench.run(1.0)
    config, sim_config = bench.session.config, bench.sim_config
    checked = by_core = 0
    for node in NODES:
        for spec in NODES[node]:
            for bad in bad_values(spec):
                reason = bench.set_parameters(node, {spec.name: bad})
                assert reason and spec.name in reason, (node, spec.name, bad, reason)
                if not ros_type_refusal(spec, bad):
                    # of the declared type, it reaches the node's callback: the core refuses
                    # it on its own, read-only or not (rclpy need not have)
                    reason = bench.core_refusal(node, {spec.name: bad})
                    assert reason and spec.name in reason, (node, spec.name, bad, reason)
                    by_core += 1
                checked += 1
            bench.tick()                            # the loop runs on between parameters
        for values in BROKEN_SETS[node]:
            assert bench.set_parameters(node, values), (node, values)
            checked += 1
    assert checked > 1500 and by_core > 1000, (checked, by_core)
    bench.run(2.5)
    assert_nothing_taken(bench, params, config, sim_config)
    assert_healthy(bench)


@pytest.mark.parametrize('law, names', [
    ('asrc', ('pid.kp', 'pid.ki', 'pid.kd', 'pid.i_clamp', 'asmc.K_bar', 'asmc.K0',
              'asmc.epsilon')),
    ('pid', ('asrc.G', 'asrc.Omega', 'asrc.theta_hat0', 'asrc.alpha', 'asrc.varpi',
             'asrc.gamma0')),
])
def test_gains_of_the_law_not_in_use_are_validated_too(law, names):
    params = paper_params(law)
    params['asrc_controller']['controller'] = law
    bench = Bench(params)
    bench.run(1.0)
    config, sim_config = bench.session.config, bench.sim_config
    for name in names:
        before = params['asrc_controller'][name]
        value = [1e308] * len(before) if isinstance(before, list) else 1e308
        reason = bench.set_parameters('asrc_controller', {name: value})
        assert name in reason and '1e+308' in reason, (law, name, reason)
        bench.tick()
    bench.run(1.0)
    assert_nothing_taken(bench, params, config, sim_config)
    assert_healthy(bench)


def test_absurd_values_are_refused_and_the_running_loop_survives():
    params = paper_params()
    bench = Bench(params)
    bench.run(1.0)
    config, sim_config = bench.session.config, bench.sim_config
    cases = [('asrc_controller', 'asrc.varpi', 1e308), ('asrc_controller', 'asrc.varpi', 1e-308),
             ('asrc_controller', 'asrc.beta', 1e-308), ('asrc_controller', 'asrc.gamma0', 1e308),
             ('asrc_controller', 'sensor_timeout', 1e-9),
             ('asrc_controller', 'sensor_timeout', 1e308),
             ('asrc_controller', 'asrc.G', [1e308]),
             ('asrc_controller', 'command_units_per_nm', 1e-308),
             ('asrc_simulator', 'pioneer3.base_mass', 1e308),
             ('asrc_simulator', 'pioneer3.disturbance_amplitude', [1e308, 1e308]),
             ('asrc_simulator', 'arm2.link_inertias', [1e308, 1e308])]
    for node, name, value in cases:
        reason = bench.set_parameters(node, {name: value})
        assert name in reason, (name, value, reason)
        bench.tick()
    t = bench.t
    bench.run(2.0)
    assert bench.rms_e(t, t + 2.0) <= BOUND
    assert_nothing_taken(bench, params, config, sim_config)
    assert_healthy(bench)
    # and a value in range is taken, from the next sample on (the refusals above were not
    # all of everything)
    assert bench.set_parameters('asrc_controller', {'asrc.varpi': 0.3}) == ''
    assert bench.session.config is config
    bench.tick()
    assert bench.session.config.law_params.varpi == 0.3
