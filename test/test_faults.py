"""
Faults a robot meets, over real DDS with both nodes as processes: each ends in normal tracking.

One test per fault sequence of issue 7. Every test asserts, for the whole run: every torque
(commanded and applied) finite and within ``torque_limit``, every adaptive gain finite and
within its projection bound, every published joint state finite, both nodes alive; and, after
the fault ends, **normal tracking within RECOVER seconds**: the RMS of ``||e||`` over the next
WINDOW seconds at most twice its fault-free value (the headless run of the same parameters).
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from asrc_ros.core.config import load_params
from asrc_ros.core.experiment import run
from asrc_ros.core.laws import GAMMA_MAX, K_MAX, THETA_HAT_MAX, TORQUE_LIMIT, TORQUE_LIMIT_NM

from rosutil import Loop, RosSession

CONFIG = Path(__file__).resolve().parents[1] / 'config'
RECOVER = 3.0          # seconds after a fault ends until tracking must be normal again
WINDOW = 2.0           # seconds over which "normal" is judged


def _fault_free() -> float:
    """RMS ||e|| of the fault-free paper run (headless, same code) over t in [2, 20] s."""
    params = load_params([CONFIG / 'pioneer3.yaml', CONFIG / 'asrc1.yaml'])
    s = run(params['asrc_controller'], params['asrc_simulator'], 20.0).signals
    e = s['norm_e'][s['t'] >= 2.0]
    return float(np.sqrt(np.mean(e ** 2)))


FAULT_FREE = _fault_free()
BOUND = 2.0 * FAULT_FREE


def assert_healthy(loop: Loop, gamma_max: float = GAMMA_MAX) -> None:
    """Every torque and gain bounded and finite, every joint state finite, both nodes alive."""
    problem = loop.problem()
    assert not problem, problem
    assert loop.states and loop.torques and loop.joints
    for _, s in loop.states:
        for name in ('tau_r', 'tau_l'):
            assert math.isfinite(s[name]) and abs(s[name]) <= TORQUE_LIMIT, (name, s[name])
        gains = [name for name in ('theta_hat_0', 'theta_hat_1', 'gamma', 'K') if name in s]
        assert gains or 'integral_0' in s, list(s)          # each law records its own gains
        for name, bound in (('theta_hat_0', THETA_HAT_MAX), ('theta_hat_1', THETA_HAT_MAX),
                            ('gamma', gamma_max), ('K', K_MAX)):
            if name in s:
                assert math.isfinite(s[name]) and s[name] <= bound, (name, s[name])
    for _, tau in loop.torques:                          # N m on the wire
        assert all(math.isfinite(x) and abs(x) <= TORQUE_LIMIT_NM for x in tau), tau
    for _, q, effort in loop.joints:
        assert all(map(math.isfinite, q + effort)), (q, effort)
        assert all(abs(x) <= TORQUE_LIMIT_NM for x in effort), effort


def assert_recovers(loop: Loop, t_end: float) -> float:
    """Normal tracking RECOVER s after ``t_end``: RMS ||e|| over WINDOW s within BOUND."""
    loop.ros.spin_for(max(0.0, t_end + RECOVER + WINDOW - time.monotonic()))
    rms = loop.rms_e(t_end + RECOVER, t_end + RECOVER + WINDOW)
    assert rms <= BOUND, f'RMS |e| {rms:.3f} rad {RECOVER:g} s after the fault, ' \
                         f'fault-free {FAULT_FREE:.3f}'
    return rms


def joint_state(t_ns: int, q=(0.0, 0.0), w=(0.0, 0.0),
                names=('right_wheel_joint', 'left_wheel_joint')) -> JointState:
    msg = JointState(name=list(names), position=list(q), velocity=list(w))
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    return msg


def services(ros):
    reset = ros.node.create_client(Trigger, 'asrc_controller/reset')
    enable = ros.node.create_client(SetBool, 'asrc_controller/enable')
    ros.spin_until(lambda: reset.service_is_ready() and enable.service_is_ready(), 10.0,
                   'the controller services')
    return reset, enable


def test_fault_free_reference_is_the_paper_robot_tracking():
    # the yardstick itself: the paper's robot settles to about 0.46 rad of wheel error
    assert 0.3 < FAULT_FREE < 0.7


# ----------------------------------------------------------------------------- the table rows

def test_reset_then_disabled_14_s_then_enabled_tracks_again(ros):
    loop = Loop(ros)
    loop.start()
    reset, enable = services(ros)
    before = loop.states[-1][1]['reanchors']  # a loaded machine may have paused the loop already
    assert ros.call(lambda: reset.call_async(Trigger.Request())).success
    assert ros.call(lambda: enable.call_async(SetBool.Request(data=False))).success
    t_off = time.monotonic()
    ros.spin_for(14.0)
    # disabled: zero torque, the robot stopped
    assert all(tau == [0.0, 0.0] for t, tau in loop.torques if t > t_off + 0.1)
    assert all(abs(e[0]) < 1e-9 for t, _, e in loop.joints if t > t_off + 0.3)
    assert ros.call(lambda: enable.call_async(SetBool.Request(data=True))).success
    t_on = time.monotonic()
    assert_recovers(loop, t_on)
    assert_healthy(loop)
    after = loop.since(t_on)
    assert after[-1]['reanchors'] >= before + 1.0 and after[-1]['enabled'] == 1.0
    # bumpless: the first command after the re-anchor is small, no jump to the limit
    assert max(abs(s['tau_r']) + abs(s['tau_l']) for s in after[:5]) < 300.0   # of 2 x 900


def test_simulator_killed_and_started_again_while_the_controller_runs(ros):
    loop = Loop(ros)
    loop.start()
    loop.sim.send_signal(signal.SIGKILL)
    loop.sim.wait()
    t_kill = time.monotonic()
    ros.spin_for(2.0)
    # the controller's watchdog zeroed the torque within sensor_timeout (+ one period)
    zeros = [t for t, tau in loop.torques if t > t_kill and tau == [0.0, 0.0]]
    assert zeros and zeros[0] - t_kill < 0.1 + 0.1
    n = len(loop.joints)
    loop.start_simulator()                     # the plant restarts at q = 0, t = 0
    ros.spin_until(lambda: len(loop.joints) > n, 15.0, 'the new simulator')
    t_back = time.monotonic()
    assert_recovers(loop, t_back)
    assert_healthy(loop)
    assert loop.since(t_back)[-1]['reanchors'] >= 1.0


def test_controller_started_27_s_before_the_simulator(ros):
    loop = Loop(ros)
    loop.start_controller()
    ros.spin_for(27.0)
    assert not loop.torques                    # nothing to command yet, nothing sent
    loop.start_simulator()
    ros.spin_until(lambda: loop.states, 15.0, 'the first command')
    t_first = time.monotonic()
    first = loop.states[0][1]
    assert first['t'] == 0.0 and first['norm_e'] == pytest.approx(math.pi / 10 * math.sqrt(2))
    assert_recovers(loop, t_first)
    assert_healthy(loop)


def test_one_joint_state_stamped_far_in_the_future(ros):
    loop = Loop(ros)
    loop.start()
    pub = ros.node.create_publisher(JointState, 'joint_states', 10)
    ros.spin_until(lambda: pub.get_subscription_count() >= 2, 10.0, 'the controller')
    far = 2 ** 31 - 1
    # the controller keeps only the newest sample: one that a simulator's sample overwrote
    # before the callback took it (a loaded machine, once) never reached the law; send the
    # fault again until the controller has answered it (its stamp is in ~/state)
    for _ in range(5):
        last = loop.states[-1][1]
        before = last['reanchors']          # a loaded machine may have paused the loop already
        pub.publish(joint_state(far * 1_000_000_000, q=(last['q_r'], last['q_l']),
                                w=(last['q_dot_r'], last['q_dot_l'])))
        t_bad = time.monotonic()
        ros.spin_for(1.0)
        if any(s['_stamp'] >= far for s in loop.since(t_bad)):
            break
    else:
        raise AssertionError('the far-future stamp never reached the controller in 5 tries')
    assert_recovers(loop, t_bad)
    assert_healthy(loop)
    after = loop.since(t_bad)
    # the far stamp and the first sample after it re-anchor; nothing is refused for good
    assert after[-1]['reanchors'] >= before + 2.0
    assert after[-1]['rejected_samples'] == 0.0
    assert len(after) > 40 * (RECOVER + WINDOW)        # still commanding at 50 Hz


def test_joint_states_faster_than_the_control_rate(ros):
    """The simulator at (up to) 5 kHz for 20 s, the controller at its 50 Hz."""
    loop = Loop(ros, simulator={'rate_hz': 5000.0, 'path_length': 0})
    loop.start(settle=0.0)
    t0 = time.monotonic()
    s0 = loop.states[-1][1]
    ros.spin_for(20.0)
    s1 = loop.states[-1][1]
    rate = sum(1 for t, _, _ in loop.joints if t >= t0) / 20.0
    # a flood: more than twice the control rate, so that samples come closer than T/2 (how
    # close depends on the host: its Python simulator reached 645 Hz when idle, 336 Hz in a
    # slow hour, 228 Hz beside two CPU burners)
    assert rate > 2 * 50.0, f'the simulator published only {rate:.0f} Hz'
    # the law integrates the true elapsed time: 20 s of adaptation in 20 s (not 830 s)
    wall = loop.states[-1][0] - loop.states[-len(loop.since(t0)) - 1][0]
    assert s1['t'] - s0['t'] == pytest.approx(wall, rel=0.1)
    # at most one law step per half period: the stamps it stepped on are >= T/2 = 10 ms apart,
    # and the samples between them were skipped, not stepped. How many reach the controller's
    # callback depends on the machine's load (1621 skipped beside 1249 steps on a slow host,
    # twice as many skipped on a quiet one), so the count is only asked to be more than none.
    after = loop.since(t0)
    steps = len(after)
    gaps = [b['_stamp'] - a['_stamp'] for a, b in zip(after, after[1:])]
    assert min(gaps) >= 0.010 - 1e-6, sorted(gaps)[:5]
    assert s1['skipped_samples'] - s0['skipped_samples'] > 0
    assert steps <= 2 * 50 * 20 * 1.1
    assert loop.rms_e(t0 + 10.0, t0 + 20.0) <= BOUND
    assert_healthy(loop)


def test_controller_stopped_for_a_second_acts_on_fresh_samples(ros):
    loop = Loop(ros)
    loop.start()
    gamma_before = loop.states[-1][1]['gamma']
    before = loop.states[-1][1]['reanchors']
    loop.ctrl.send_signal(signal.SIGSTOP)
    ros.spin_for(1.0)
    t_cont = time.time()                       # the simulator stamps with this clock
    loop.ctrl.send_signal(signal.SIGCONT)
    t_back = time.monotonic()
    assert_recovers(loop, t_back)
    assert_healthy(loop)
    after = loop.since(t_back)
    # only the newest sample is kept: at most the one held and one in flight are older than
    # the wake-up (not a backlog of 10), and the second-long stamp gap re-anchors the session
    stale = [s for s in after if s['_stamp'] < t_cont - 0.02]
    assert len(stale) <= 2, [round(t_cont - s['_stamp'], 3) for s in stale]
    assert after[-1]['reanchors'] >= before + 1.0
    assert abs(after[len(stale)]['gamma'] - gamma_before) < 1.0


def _set(ros, client, name, value):
    from rclpy.parameter import Parameter
    return ros.call(lambda: client.set_parameters([Parameter(name, value=value)])).results[0]


def _get(ros, client, name):
    from rclpy.parameter import parameter_value_to_python
    return parameter_value_to_python(ros.call(lambda: client.get_parameters([name])).values[0])


@pytest.mark.parametrize('law, names', [
    ('asrc', ('pid.kp', 'pid.ki', 'pid.kd', 'pid.i_clamp', 'asmc.K_bar', 'asmc.K0',
              'asmc.epsilon')),
    ('pid', ('asrc.G', 'asrc.Omega', 'asrc.theta_hat0', 'asrc.alpha', 'asrc.varpi',
             'asrc.gamma0')),
])
def test_gains_of_the_law_not_in_use_are_validated_too(ros, law, names):
    from rclpy.parameter_client import AsyncParameterClient
    loop = Loop(ros, controller={'controller': law})
    loop.start(settle=1.0)
    client = AsyncParameterClient(ros.node, 'asrc_controller')
    ros.spin_until(client.services_are_ready, 10.0, 'the parameter services')
    for name in names:
        before = _get(ros, client, name)
        array = isinstance(before, list)
        res = _set(ros, client, name, [1e308] * len(before) if array else 1e308)
        assert not res.successful and name in res.reason and '1e+308' in res.reason, \
            (law, name, res.reason)
        assert _get(ros, client, name) == before
    t = time.monotonic()
    ros.spin_for(1.0)
    assert loop.since(t), 'the controller stopped commanding'
    assert_healthy(loop)


def test_absurd_values_are_refused_and_the_running_loop_survives(ros):
    from rclpy.parameter_client import AsyncParameterClient
    loop = Loop(ros)
    loop.start(settle=1.0)
    ctrl = AsyncParameterClient(ros.node, 'asrc_controller')
    sim = AsyncParameterClient(ros.node, 'asrc_simulator')
    ros.spin_until(lambda: ctrl.services_are_ready() and sim.services_are_ready(), 10.0,
                   'the parameter services')
    cases = [(ctrl, 'asrc.varpi', 1e308), (ctrl, 'asrc.varpi', 1e-308),
             (ctrl, 'asrc.beta', 1e-308), (ctrl, 'asrc.gamma0', 1e308),
             (ctrl, 'sensor_timeout', 1e-9), (ctrl, 'sensor_timeout', 1e308),
             (ctrl, 'asrc.G', [1e308]), (ctrl, 'command_units_per_nm', 1e-308),
             (sim, 'pioneer3.base_mass', 1e308),
             (sim, 'pioneer3.disturbance_amplitude', [1e308, 1e308]),
             (sim, 'arm2.link_inertias', [1e308, 1e308])]
    for client, name, value in cases:
        before = _get(ros, client, name)
        res = _set(ros, client, name, value)
        assert not res.successful and name in res.reason, (name, value, res.reason)
        assert _get(ros, client, name) == before, name
    t = time.monotonic()
    ros.spin_for(2.0)
    assert loop.rms_e(t, t + 2.0) <= BOUND
    assert_healthy(loop)


@pytest.mark.parametrize('module, args, message', [
    ('asrc_ros.nodes.controller', ['-p', 'sensor_timeout:=-1.0'],
     'asrc_controller: error: sensor_timeout = -1.0: must be in [0.001, 5]'),
    ('asrc_ros.nodes.simulator', ['-p', 'command_timeout:=-1.0'],
     'asrc_simulator: error: command_timeout = -1.0: must be in [0.001, 5]'),
    ('asrc_ros.nodes.controller', ['--params-file', '/nonexistent/missing.yaml'],
     'asrc_controller: error: --params-file /nonexistent/missing.yaml: cannot read (No such '
     'file or directory)'),
    ('asrc_ros.nodes.simulator', ['--params-file', '/nonexistent/missing.yaml'],
     'asrc_simulator: error: --params-file /nonexistent/missing.yaml: cannot read (No such '
     'file or directory)'),
    ('asrc_ros.nodes.controller', ['--params-file', '{bad}'],
     "asrc_controller: error: --params-file {bad}: malformed YAML at line 3: expected ',' or "
     "']', but got '<stream end>'"),
    ('asrc_ros.nodes.simulator', ['--params-file', '{bad}'],
     "asrc_simulator: error: --params-file {bad}: malformed YAML at line 3: expected ',' or "
     "']', but got '<stream end>'"),
    ('asrc_ros.nodes.controller', ['-p', 'asrc.varpi:=0.5', '-r'],
     'asrc_controller: error: invalid ROS arguments: Failed to parse ROS arguments: '),
])
def test_a_bad_start_up_is_one_line_and_exit_2(tmp_path, module, args, message):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('asrc_controller:\n  ros__parameters: {asrc.varpi: [0.5\n')
    args = [a.replace('{bad}', str(bad)) for a in args]
    message = message.replace('{bad}', str(bad))
    env = dict(os.environ, ROS_DOMAIN_ID=str(RosSession.next_domain()))
    proc = subprocess.run([sys.executable, '-m', module, '--ros-args', *args],
                          capture_output=True, text=True, timeout=60, env=env,
                          stdin=subprocess.DEVNULL)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert proc.stderr.strip().startswith(message), proc.stderr


def test_asrc_run_an_hour_in_bounded_memory_and_refuses_what_cannot_fit(tmp_path):
    code = ('import resource, sys; from asrc_ros.cli.run import main; '
            'rc = main(["--params-file", "asrc1", "--duration", "3600", "--json", '
            f'"--out", "{tmp_path / "hour"}"]); '
            'print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr); '
            'sys.exit(rc)')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    import json
    assert json.loads(proc.stdout)['samples'] == 180_000
    rss_mb = int(proc.stderr.strip().splitlines()[-1]) / 1024
    assert rss_mb < 1024, f'{rss_mb:.0f} MB'
    rows = sum(1 for _ in (tmp_path / 'hour' / 'timeseries.csv').open()) - 1
    assert rows == 180_000
    proc = subprocess.run([sys.executable, '-m', 'asrc_ros.cli.run', '--params-file', 'asrc1',
                           '--duration', '1e9'], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    line = proc.stderr.strip()
    assert '\n' not in line and line.startswith('asrc_run: error: duration = 1000000000.0: '
                                                'needs 50,000,000,000 samples')
    assert 'fit in the memory available' in line


def test_duplicated_and_inexact_joint_names_are_refused_and_counted(ros):
    from rosbags.typesys import Stores, get_typestore
    ros.launch('asrc_ros.nodes.controller', {'asrc_controller': {'sensor_timeout': 5.0}})
    pub = ros.node.create_publisher(JointState, 'joint_states', 10)
    states = []
    ros.node.create_subscription(JointState, 'asrc_controller/state', lambda m: states.append(
        dict(zip(m.name, m.position))), 10)
    ros.spin_until(lambda: pub.get_subscription_count() > 0, 10.0, 'the controller')
    t = 0
    while not states:                          # valid samples until the state comes back
        pub.publish(joint_state(t))
        t += 20_000_000
        ros.spin_for(0.05)
        assert t < 10 * 10 ** 9, 'no state back'
    n0 = states[-1]['rejected_samples']
    names = ('right_wheel_joint', 'left_wheel_joint', 'right_wheel_joint')
    dup = JointState(name=list(names), position=[0.0, 0.0, 5.0], velocity=[0.0] * 3)
    dup.header.stamp.sec, dup.header.stamp.nanosec = divmod(t, 1_000_000_000)
    pub.publish(dup)
    ros.spin_for(0.1)
    # a name with an embedded NUL goes out as raw CDR: rclpy's own message type would cut it
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    nul = T['sensor_msgs/msg/JointState'](
        header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
            sec=t // 10 ** 9, nanosec=t % 10 ** 9 + 20_000_000), frame_id=''),
        name=['right_wheel_joint\x00x', 'left_wheel_joint'],
        position=np.zeros(2), velocity=np.zeros(2), effort=np.zeros(0))
    pub.publish(bytes(ts.serialize_cdr(nul, 'sensor_msgs/msg/JointState')))
    ros.spin_for(0.1)
    pub.publish(joint_state(t + 40_000_000))             # a good one: its state shows counts
    ros.spin_until(lambda: states[-1]['rejected_samples'] >= n0 + 2, 5.0, 'the counts')
    assert states[-1]['rejected_samples'] == n0 + 2


# ----------------------------------------------------------------------------- fuzz

def _fuzz_messages(n: int, seed: int = 7):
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


def drain(ros, received: list, quiet: float = 0.5, timeout: float = 30.0) -> None:
    """Spin until ``received`` has not grown for ``quiet`` seconds (a backlog delivered)."""
    deadline = time.monotonic() + timeout
    n = -1
    while len(received) != n:
        assert time.monotonic() < deadline, f'still receiving after {timeout:g} s'
        n = len(received)
        ros.spin_for(quiet)


def test_twelve_thousand_random_joint_states_then_the_simulator_tracking_recovers(ros):
    loop = Loop(ros)
    loop.start_controller()
    pub = ros.node.create_publisher(JointState, 'joint_states', 10)
    ros.spin_until(lambda: pub.get_subscription_count() >= 1, 10.0, 'the controller')
    raws = _fuzz_messages(12_000)
    for i, raw in enumerate(raws):   # paced, so the controller (keeping the newest) takes each
        pub.publish(raw)
        time.sleep(0.0008)
        if i % 20 == 0:
            ros.executor.spin_once(timeout_sec=0.0)
    drain(ros, loop.joints)                 # the monitor hears the fuzz too: all of it, first
    commands = len(loop.states)
    assert loop.ctrl.poll() is None
    for _, tau in loop.torques:
        assert all(math.isfinite(x) and abs(x) <= TORQUE_LIMIT_NM for x in tau), tau
    n = len(loop.states)
    loop.joints.clear()                       # the monitor heard the fuzz too: judge the robot
    loop.start_simulator()
    ros.spin_until(lambda: len(loop.states) > n, 15.0, 'the loop after the fuzz')
    t_sim = time.monotonic()
    assert_recovers(loop, t_sim)
    assert_healthy(loop)
    last = loop.states[-1][1]
    # the fuzz really reached the controller (which keeps only the newest sample, so a few
    # are dropped while it is busy, more on a loaded machine): much of it refused, much of it
    # stepped on
    taken = last['rejected_samples'] + last['skipped_samples'] + commands
    assert taken > 12_000 / 3, (last['rejected_samples'], last['skipped_samples'], commands)
    assert last['rejected_samples'] > 2000 and commands > 500 and last['reanchors'] > 50


def _bad_values(spec):
    """Values every parameter of this kind must refuse: wrong type, not finite, absurd,
    beyond its range."""
    from rclpy.parameter import Parameter
    if spec.kind == 'double':
        bad = [1, 'text', True, math.nan, math.inf, -math.inf, 1e308, -1e308,
               spec.lo - abs(spec.lo) - 1.0, spec.hi * 2.0 + 1.0]
        if spec.lo > 1e-308:
            bad.append(1e-308)
        return [Parameter(spec.name, value=v) for v in bad]
    if spec.kind == 'double_array':
        n = len(spec.default)
        bad = [[math.nan] * n, [math.inf] * n, [1e308] * n, [-1e308] * n, [spec.hi * 2 + 1] * n,
               [spec.lo - abs(spec.lo) - 1.0] * n, ['x'] * n, 1.0]
        if spec.lo > 1e-308:
            bad.append([1e-308] * n)
        out = [Parameter(spec.name, value=v) for v in bad]
        out.append(Parameter(spec.name, Parameter.Type.DOUBLE_ARRAY, []))
        if spec.name not in ('pioneer3.payload_positions',):
            out.append(Parameter(spec.name, value=[1.0] * 7))      # no law has 7 entries
        return out
    if spec.kind == 'integer':
        return [Parameter(spec.name, value=v) for v in (1.5, 'x', int(spec.lo) - 1,
                                                        int(spec.hi) + 1, -(2 ** 62))]
    if spec.kind == 'string':
        return [Parameter(spec.name, value=v) for v in
                ([1.0, 'no-such-choice'] if spec.choices else [1.0, ['a']])]
    if spec.kind == 'bool':
        return [Parameter(spec.name, value=v) for v in ('yes', 1)]
    if spec.kind == 'string_array':
        return [Parameter(spec.name, value=v) for v in (1.0, 'text', [1.0], ['a', 'a'])]
    raise AssertionError(spec)


#: sets that break a precondition of the whole parameter set (each value alone in range)
_BROKEN_SETS = {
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


@pytest.mark.parametrize('law', ['asrc', 'asmc', 'pid', 'slotine_li'])
def test_every_parameter_refuses_every_bad_value_while_the_loop_tracks(ros, law):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    from asrc_ros.core.schema import NODES
    file = 'asrc1' if law == 'asrc' else law
    params = load_params([CONFIG / 'pioneer3.yaml', CONFIG / f'{file}.yaml'])
    ref = run(params['asrc_controller'], params['asrc_simulator'], 120.0).signals
    loop = Loop(ros, controller=params['asrc_controller'])
    loop.start(settle=1.0)
    checked = 0
    for node in ('asrc_controller', 'asrc_simulator'):
        client = AsyncParameterClient(ros.node, node)
        ros.spin_until(client.services_are_ready, 10.0, f'{node} parameter services')
        for spec in NODES[node]:
            before = _get(ros, client, spec.name)
            for bad in _bad_values(spec):
                res = ros.call(lambda: client.set_parameters([bad])).results[0]
                assert not res.successful and res.reason, (node, spec.name, bad.value)
                checked += 1
            assert _get(ros, client, spec.name) == before, (node, spec.name)
        for values in _BROKEN_SETS[node]:
            names = list(values)
            before = [_get(ros, client, n) for n in names]
            res = ros.call(lambda: client.set_parameters_atomically(
                [Parameter(k, value=v) for k, v in values.items()])).result
            assert not res.successful and res.reason, (node, values)
            assert [_get(ros, client, n) for n in names] == before
            checked += 1
    assert checked > 600
    t = time.monotonic()
    ros.spin_for(2.5)
    # tracking as the fault-free run of this law tracks at the same trajectory time (ASMC's
    # error grows on its own as K decays: compare like with like)
    window = loop.since(t + 0.5, t + 2.5)
    t0, t1 = window[0]['t'], window[-1]['t']
    span = (ref['t'] >= t0) & (ref['t'] <= t1)
    fault_free = float(np.sqrt(np.mean(ref['norm_e'][span] ** 2)))
    assert loop.rms_e(t + 0.5, t + 2.5) <= 2.0 * fault_free
    assert_healthy(loop)
