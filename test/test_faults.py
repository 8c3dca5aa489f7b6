"""
Faults a robot meets that are about processes and DDS: both nodes as processes, real DDS.

The logic of every fault sequence of issue 7 (reset, disable, a late simulator, far stamps, a
flood of samples, random joint states, every bad parameter of every law ...) is tested in
simulated time, without DDS, in ``test_fault_logic.py``. What stays here needs the processes:
a simulator SIGKILLed and started again (the controller's wall-clock watchdog), a controller
SIGSTOPped and SIGCONTed (its depth-1 reader), random CDR over the wire, parameter refusals
through rclpy's parameter services, one-line start-up errors, and asrc_run's memory.

Every ROS test asserts, for the whole run: every torque (commanded and applied) finite and
within ``torque_limit``, every adaptive gain finite and within its projection bound, every
published joint state finite, both nodes alive; and, after the fault ends, normal tracking
within RECOVER seconds of *stamped* (simulator) time: the RMS of ``||e||`` over the next WINDOW
seconds at most twice its fault-free value. Waits are conditions with timeouts; no assertion
is on how soon something happens in wall time (a loaded host only makes the waits longer).
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from sensor_msgs.msg import JointState

from asrc_ros.core.laws.asrc import GAMMA_MAX
from asrc_ros.core.params.paper import TORQUE_LIMIT_NM

from rosutil import Loop, RosSession
from test_fault_logic import BOUND, FAULT_FREE, RECOVER, WINDOW, assert_bounded, fuzz_messages

CONFIG = Path(__file__).resolve().parents[1] / 'config'
#: generous waits for what DDS and process start-up take on a loaded host (discovery >= 5 s)
START = 30.0


def assert_healthy(loop: Loop, gamma_max: float = GAMMA_MAX) -> None:
    """Every torque and gain bounded and finite, every joint state finite, both nodes alive."""
    problem = loop.problem()
    assert not problem, problem
    assert_bounded(loop.states, loop.torques, loop.joints, gamma_max)


def stamped(loop: Loop, t0: float, t1: float = math.inf) -> list[dict]:
    """Return the controller states answering samples stamped in ``[t0, t1)`` (the sim's clock)."""
    return [s for _, s in loop.states if t0 <= s['_stamp'] < t1]


def assert_recovers(loop: Loop, t_end: float) -> float:
    """Normal tracking RECOVER s of stamps after ``t_end``: RMS ||e|| over WINDOW s in BOUND."""
    t1 = t_end + RECOVER + WINDOW
    loop.ros.spin_until(lambda: loop.states and loop.states[-1][1]['_stamp'] >= t1, START,
                        'the states of the recovery window')
    window = stamped(loop, t_end + RECOVER, t1)
    assert window, 'no controller state in the recovery window'
    rms = math.sqrt(sum(s['norm_e'] ** 2 for s in window) / len(window))
    assert rms <= BOUND, f'RMS |e| {rms:.3f} rad {RECOVER:g} s after the fault, ' \
                         f'fault-free {FAULT_FREE:.3f}'
    return rms


def joint_state(t_ns: int, q=(0.0, 0.0), w=(0.0, 0.0),
                names=('right_wheel_joint', 'left_wheel_joint')) -> JointState:
    msg = JointState(name=list(names), position=list(q), velocity=list(w))
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    return msg


# ----------------------------------------------------------------------------- processes

def test_simulator_killed_and_started_again_while_the_controller_runs(ros):
    loop = Loop(ros)
    loop.start(settle=1.0)
    loop.sim.send_signal(signal.SIGKILL)
    loop.sim.wait()
    t_kill = time.monotonic()
    # the controller's watchdog (wall clock: only the node has it) zeroes the torque once
    # sensor_timeout passes without a sample; how soon is test_fault_logic's (simulated time)
    ros.spin_until(lambda: any(t > t_kill and tau == [0.0, 0.0] for t, tau in loop.torques),
                   START, "the watchdog's zero torque")
    first_zero = next(t for t, tau in loop.torques if t > t_kill and tau == [0.0, 0.0])
    ros.spin_for(0.5)                          # the watchdog goes on zeroing: several zeros
    zeros = [tau for t, tau in loop.torques if t >= first_zero]
    assert len(zeros) >= 2 and all(tau == [0.0, 0.0] for tau in zeros), zeros
    n = len(loop.states)
    loop.start_simulator()                     # the plant restarts at q = 0, the clock runs on
    ros.spin_until(lambda: len(loop.states) > n, START, 'the loop with the new simulator')
    t_back = loop.states[n][1]['_stamp']
    assert_recovers(loop, t_back)
    assert_healthy(loop)
    assert loop.states[-1][1]['reanchors'] >= 1.0


def test_controller_stopped_for_a_second_acts_on_fresh_samples(ros):
    loop = Loop(ros)
    loop.start(settle=1.0)
    gamma_before = loop.states[-1][1]['gamma']
    before = loop.states[-1][1]['reanchors']
    loop.ctrl.send_signal(signal.SIGSTOP)
    ros.spin_for(1.0)                          # any pause beyond sensor_timeout (0.1 s) will do
    t_cont = time.time()                       # the simulator stamps with this clock
    loop.ctrl.send_signal(signal.SIGCONT)
    assert_recovers(loop, t_cont)
    assert_healthy(loop)
    t_back = next(t for t, s in loop.states if s['_stamp'] >= t_cont - 1.0)
    after = loop.since(t_back)
    # only the newest sample is kept: at most the one held and one in flight are older than
    # the wake-up (not a backlog of 10), and the second-long stamp gap re-anchors the session
    stale = [s for s in after if s['_stamp'] < t_cont - 0.02]
    assert len(stale) <= 2, [round(t_cont - s['_stamp'], 3) for s in stale]
    assert after[-1]['reanchors'] >= before + 1.0
    assert abs(after[len(stale)]['gamma'] - gamma_before) < 1.0


def answered(ros, loop: Loop, pub) -> None:
    """Send valid samples, stamped now on, until the controller answers one."""
    t0 = t_ns = time.time_ns()                 # later than any of the fuzz's stamps
    deadline = time.monotonic() + START
    while not any(s['_stamp'] >= t0 * 1e-9 for _, s in loop.states):
        assert time.monotonic() < deadline, 'no answer to a valid sample'
        pub.publish(joint_state(t_ns))
        t_ns += 20_000_000
        ros.spin_for(0.02)


def test_random_joint_states_over_dds_leave_the_controller_answering(ros):
    # the wiring of the fuzz: raw CDR (any name, even one with a NUL, any length or stamp)
    # through the node's reader and decoder; test_fault_logic sends 12,000 through the
    # session itself, and the recovery after them
    loop = Loop(ros)
    loop.start_controller()
    pub = ros.node.create_publisher(JointState, 'joint_states', 10)
    ros.spin_until(lambda: pub.get_subscription_count() >= 1, START, 'the controller')
    answered(ros, loop, pub)                   # commanding (its writers matched) before the fuzz
    n0, r0 = len(loop.states), loop.states[-1][1]['rejected_samples']
    for raw in fuzz_messages(300):             # paced: the controller keeps the newest
        pub.publish(raw)
        ros.spin_for(0.002)
    answered(ros, loop, pub)                   # and still answering after it
    assert loop.ctrl.poll() is None
    for _, tau in loop.torques:
        assert all(math.isfinite(x) and abs(x) <= TORQUE_LIMIT_NM for x in tau), tau
    for _, s in loop.states:
        assert math.isfinite(s['tau_r']) and math.isfinite(s['tau_l']), s
    # the fuzz reached the session: some of it refused, some of it answered
    rejected, commands = loop.states[-1][1]['rejected_samples'] - r0, len(loop.states) - n0
    assert rejected > 10 and commands > 10, (rejected, commands)


# ----------------------------------------------------------------------------- parameters

def _set(ros, client, name, value):
    from rclpy.parameter import Parameter
    return ros.call(lambda: client.set_parameters([Parameter(name, value=value)])).results[0]


def _get(ros, client, name):
    from rclpy.parameter import parameter_value_to_python
    return parameter_value_to_python(ros.call(lambda: client.get_parameters([name])).values[0])


def test_bad_parameters_over_the_parameter_services_are_refused_and_the_loop_tracks(ros):
    # one value per kind of refusal, through rclpy's services as ros2 param sends them; every
    # bad value of every parameter of every law is test_fault_logic's (the same callback)
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    loop = Loop(ros)
    loop.start(settle=1.0)
    ctrl = AsyncParameterClient(ros.node, 'asrc_controller')
    sim = AsyncParameterClient(ros.node, 'asrc_simulator')
    ros.spin_until(lambda: ctrl.services_are_ready() and sim.services_are_ready(), START,
                   'the parameter services')
    cases = [  # (client, name, value, what the reason must say)
        (ctrl, 'asrc.varpi', 1, 'type'),                     # rclpy: the declared type
        (ctrl, 'asrc.varpi', 1e308, 'asrc.varpi'),           # rclpy: the descriptor's range
        (ctrl, 'rate_hz', 100.0, 'read-only'),               # rclpy: read-only
        (ctrl, 'asrc.theta_hat0', [1e308, 1e308], 'asrc.theta_hat0'),   # the core: entries
        (ctrl, 'asrc.varpy', 0.3, 'asrc.varpi'),             # the node: did you mean
        (sim, 'pioneer3.disturbance_amplitude', [1e308, 1e308],
         'pioneer3.disturbance_amplitude'),                  # the simulator's core
    ]
    for client, name, value, says in cases:
        before = _get(ros, client, name) if not name.endswith('varpy') else None
        res = _set(ros, client, name, value)
        assert not res.successful and says in res.reason, (name, value, res.reason)
        if before is not None:
            assert _get(ros, client, name) == before, name
    # the core: the whole set (gamma(t0) above gamma_max), each value in range alone
    before = _get(ros, ctrl, 'asrc.gamma0')
    res = ros.call(lambda: ctrl.set_parameters_atomically(
        [Parameter('asrc.gamma0', value=150.0)])).result
    assert not res.successful and 'asrc.gamma0' in res.reason, res.reason
    assert _get(ros, ctrl, 'asrc.gamma0') == before
    t = time.time()                            # the simulator stamps with this clock
    ros.spin_until(lambda: loop.states[-1][1]['_stamp'] >= t + WINDOW, START,
                   'the states after the refusals')
    window = stamped(loop, t, t + WINDOW)      # tracking as before, over the next WINDOW s
    assert window and math.sqrt(sum(x['norm_e'] ** 2 for x in window) / len(window)) <= BOUND
    assert_healthy(loop)


# ----------------------------------------------------------------------------- start-up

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
     "asrc_controller: error: --params-file {bad}: malformed YAML at line 3: "),
    ('asrc_ros.nodes.simulator', ['--params-file', '{bad}'],
     "asrc_simulator: error: --params-file {bad}: malformed YAML at line 3: "),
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
    if 'malformed' in message:                  # the parser's own words (libyaml's or PyYAML's)
        assert "expected ',' or ']'" in proc.stderr, proc.stderr


def test_asrc_run_memory_is_its_record_alone_and_what_cannot_fit_is_refused(tmp_path, capsys):
    import json

    from asrc_ros.cli.run import main
    from asrc_ros.core.config.files import load_params
    from asrc_ros.core.loop.experiment import BYTES_PER_SAMPLE, run
    params = load_params([CONFIG / 'pioneer3.yaml', CONFIG / 'asrc1.yaml'])
    run(params['asrc_controller'], params['asrc_simulator'], 1.0)     # compiled, imported
    # an hour took 40 s; the subject is that memory grows with the record alone: the peak
    # allocated per sample is the same for 1 and 5 minutes, and within the budget by which
    # asrc_run refuses a run (so an hour, 180,000 samples, fits in 216 MB)
    per_sample = []
    for seconds in (60.0, 300.0):
        tracemalloc.start()
        result = run(params['asrc_controller'], params['asrc_simulator'], seconds)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert len(result.signals['t']) == 50 * seconds
        del result
        per_sample.append(peak / (50 * seconds))
    assert per_sample[1] == pytest.approx(per_sample[0], rel=0.1), per_sample
    assert max(per_sample) <= BYTES_PER_SAMPLE, per_sample
    # the command itself: every sample in the summary and the CSV
    assert main(['--params-file', 'asrc1', '--duration', '60', '--json',
                 '--out', str(tmp_path / 'minute')]) == 0
    assert json.loads(capsys.readouterr().out)['samples'] == 3000
    assert sum(1 for _ in (tmp_path / 'minute' / 'timeseries.csv').open()) - 1 == 3000
    assert main(['--params-file', 'asrc1', '--duration', '1e9']) == 2
    line = capsys.readouterr().err.strip()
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
