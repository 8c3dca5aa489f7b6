"""asrc_player (a bag back on its topics, on time, with /clock) and asrc_whatif (other gains)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState


ROOT = Path(__file__).resolve().parents[1]
T0_NS = 1_000 * 10 ** 9                 # the synthetic bags' first log time: 1000 s
PERIOD_NS = 20_000_000                  # 50 Hz
VOLATILE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
KEEP_ALL = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE)
KEEP_ALL_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1000,
                              reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)


# -- synthetic bags ---------------------------------------------------------------------------

def _typestore():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def joint_state(ts, stamp_ns: int, q, q_dot=None, names=('right_wheel_joint',
                                                         'left_wheel_joint')) -> bytes:
    T = ts.types
    sec, nanosec = divmod(stamp_ns, 10 ** 9)
    msg = T['sensor_msgs/msg/JointState'](
        header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
            sec=sec, nanosec=nanosec), frame_id=''),
        name=list(names), position=np.array(q, dtype=float),
        velocity=np.array([] if q_dot is None else q_dot, dtype=float),
        effort=np.array([], dtype=float))
    return bytes(ts.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))


def write_bag(path: Path, topics: dict[str, tuple[QoSProfile, list[tuple[int, bytes]]]],
              simulator: dict | None = None):
    """A bag of JointState topics: topic -> (offered QoS, [(log time ns, raw)]).

    With ``simulator``, these recorded asrc_simulator parameters in metadata.yaml.
    """
    import yaml
    from rosbags.rosbag2 import StoragePlugin, Writer

    from asrc_ros.contract import PARAMETERS_KEY
    from asrc_ros.nodes.recorder import to_rosbags_qos
    ts = _typestore()
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if simulator is not None:
        writer.set_custom_data(PARAMETERS_KEY, yaml.safe_dump(
            {'asrc_simulator': {'ros__parameters': simulator}}))
    writer.open()
    conns = {topic: writer.add_connection(topic, 'sensor_msgs/msg/JointState', typestore=ts,
                                          offered_qos_profiles=[to_rosbags_qos(qos)])
             for topic, (qos, _) in topics.items()}
    rows = sorted((t, topic, raw) for topic, (_, msgs) in topics.items() for t, raw in msgs)
    for t, topic, raw in rows:
        writer.write(conns[topic], t, raw)
    writer.close()
    return path


def ramp(n: int, hz_period_ns: int = PERIOD_NS, start_ns: int = T0_NS):
    """``n`` JointStates, log time = stamp = start + k period."""
    ts = _typestore()
    return [(start_ns + k * hz_period_ns,
             joint_state(ts, start_ns + k * hz_period_ns, [0.01 * k, -0.01 * k], [0.5, -0.5]))
            for k in range(n)]


T_WALL_NS = 1_797_338_439 * 10 ** 9    # a lockstep bag's log times: the recorder's wall clock
LOCKSTEP_LOG_NS = 3_000_000             # a 20 ms sample every 3 ms of wall time: faster than real


def lockstep(path: Path, n: int = 50, simulator: dict | None = None):
    """A lockstep run as recorded: stamps k * 20 ms from 0, log times 3 ms apart at T_WALL_NS.

    /joint_states, and /asrc_controller/state 1 ms after each.
    """
    ts = _typestore()
    js = [(T_WALL_NS + k * LOCKSTEP_LOG_NS, joint_state(ts, k * PERIOD_NS, [0.01 * k, 0.0]))
          for k in range(n)]
    state = [(t + 1_000_000, joint_state(ts, k * PERIOD_NS, [1.0, 2.0], names=('t', 'e')))
             for k, (t, _) in enumerate(js)]
    write_bag(path, {'/joint_states': (VOLATILE, js), '/asrc_controller/state': (LATCHED, state)},
              simulator)
    return path, js, state


@pytest.fixture
def bag100(tmp_path):
    """/joint_states (volatile) and /asrc_controller/state (transient local), 100 each, 50 Hz."""
    js, state = ramp(100), ramp(100)
    write_bag(tmp_path / 'bag100', {'/joint_states': (VOLATILE, js),
                                    '/asrc_controller/state': (LATCHED, state)})
    return tmp_path / 'bag100', js, state


# -- running the player -----------------------------------------------------------------------

def launch_player(ros, *args) -> subprocess.Popen:
    log = open(Path(ros._tmp.name) / f'player.{len(ros.procs)}.log', 'w')
    proc = subprocess.Popen([sys.executable, '-m', 'asrc_ros.cli.player', *map(str, args)],
                            env=ros.env, stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL)
    proc.log_path = log.name  # type: ignore[attr-defined]
    ros.procs.append(proc)
    return proc


def listen(ros, topic: str, qos: QoSProfile = KEEP_ALL, msg_type=JointState, raw=True):
    """Every message on ``topic`` with its arrival time: [(monotonic s, data)]."""
    got: list[tuple[float, object]] = []
    ros.node.create_subscription(msg_type, topic, lambda m: got.append((time.monotonic(), m)),
                                 qos, raw=raw)
    return got


def finish(ros, proc, done, timeout: float = 30.0) -> str:
    """Spin until the player has exited and ``done()``; the player's output."""
    ros.spin_until(lambda: proc.poll() is not None and done(), timeout, 'the player')
    assert proc.returncode == 0, Path(proc.log_path).read_text()
    return Path(proc.log_path).read_text()


def clock_ns(msgs) -> list[int]:
    return [m.clock.sec * 10 ** 9 + m.clock.nanosec for _, m in msgs]


# -- asrc_player ------------------------------------------------------------------------------

def test_every_message_arrives_in_order_byte_identical_with_qos_and_clock(ros, bag100):
    bag, js, state = bag100
    got_js = listen(ros, '/joint_states')
    # a transient-local reader matches only a transient-local writer: the recorded QoS
    got_state = listen(ros, '/asrc_controller/state', KEEP_ALL_LATCHED)
    clocks = listen(ros, '/clock', KEEP_ALL, Clock, raw=False)
    proc = launch_player(ros, bag, '--wait-for-subscribers', 3)
    out = finish(ros, proc, lambda: len(got_js) == len(got_state) == 100)
    assert [raw for _, raw in got_js] == [raw for _, raw in js]          # order and bytes
    assert [raw for _, raw in got_state] == [raw for _, raw in state]
    span = got_js[-1][0] - got_js[0][0]
    assert 0.7 * 1.98 < span < 2.0 * 1.98                                 # the bag's 1.98 s
    ros.spin_until(lambda: len(clocks) >= 199, 10.0, '/clock')
    t = clock_ns(clocks)
    assert t[0] == T0_NS and t[-1] == T0_NS + 99 * PERIOD_NS              # the log times
    assert all(b > a for a, b in zip(t, t[1:])) and len(t) == 199         # 100 Hz, monotonic
    assert 'asrc_player: 200 messages on 2 topics and 199 on /clock, 1.980 s of bag' in out


def test_rate_2_plays_twice_as_fast_and_topics_and_no_clock_filter(ros, bag100):
    bag, js, _ = bag100
    got_js = listen(ros, '/joint_states')
    got_state = listen(ros, '/asrc_controller/state', KEEP_ALL_LATCHED)
    clocks = listen(ros, '/clock', KEEP_ALL, Clock, raw=False)
    proc = launch_player(ros, bag, '--rate', 2, '--topics', 'joint_states', '--no-clock',
                         '--wait-for-subscribers', 1)
    out = finish(ros, proc, lambda: len(got_js) == 100)
    span = got_js[-1][0] - got_js[0][0]
    assert 0.3 * 1.98 < span < 0.8 * 1.98                                 # about 0.99 s
    assert [raw for _, raw in got_js] == [raw for _, raw in js]
    assert got_state == [] and clocks == []
    assert 'asrc_player: 100 messages on 1 topic, 1.980 s of bag' in out and '(rate 2)' in out


def test_start_offset_skips_the_first_seconds(ros, bag100):
    bag, js, _ = bag100
    got_js = listen(ros, '/joint_states')
    clocks = listen(ros, '/clock', KEEP_ALL, Clock, raw=False)
    proc = launch_player(ros, bag, '--start-offset', 1.0, '--rate', 4, '--topics',
                         '/joint_states', '--wait-for-subscribers', 2)
    out = finish(ros, proc, lambda: len(got_js) >= 50)
    assert [raw for _, raw in got_js] == [raw for _, raw in js[50:]]      # k * 20 ms >= 1 s
    ros.spin_until(lambda: clocks and clock_ns(clocks)[-1] == T0_NS + 99 * PERIOD_NS, 10.0,
                   'the last /clock')
    assert clock_ns(clocks)[0] == T0_NS + 50 * PERIOD_NS
    assert 'asrc_player: 50 messages on 1 topic' in out


def test_loop_plays_again_and_clock_jumps_back_to_the_start_each_pass(ros, tmp_path):
    bag = write_bag(tmp_path / 'short', {'/joint_states': (VOLATILE, ramp(20))})
    got_js = listen(ros, '/joint_states')
    clocks = listen(ros, '/clock', KEEP_ALL, Clock, raw=False)
    proc = launch_player(ros, bag, '--loop', '--rate', 4, '--wait-for-subscribers', 2)
    ros.spin_until(lambda: len(got_js) >= 50, 20.0, 'three passes')
    proc.send_signal(signal.SIGINT)
    out = finish(ros, proc, lambda: True)
    firsts = [raw for _, raw in got_js[::20]]
    assert firsts[:3] == [got_js[0][1]] * 3                               # each pass restarts
    t = clock_ns(clocks)
    backs = [k for k in range(1, len(t)) if t[k] <= t[k - 1]]
    assert len(backs) >= 2 and all(t[k] == T0_NS for k in backs)          # back to the start
    for a, b in zip([0, *backs], [*backs, len(t)]):
        assert all(y > x for x, y in zip(t[a:b], t[a + 1:b]))             # monotonic in a pass
    assert 'passes' in out and '(stopped)' in out and 'jumps back' in out


def test_a_use_sim_time_controller_follows_the_players_clock(ros, tmp_path):
    # 8 s of bag: the controller's readers may match the player's writers up to 2.5 s late
    # (discovery), and what they miss is gone (volatile)
    bag = tmp_path / 'bag400'
    write_bag(bag, {'/joint_states': (VOLATILE, ramp(400))})
    ctrl = ros.launch('asrc_ros.nodes.controller', {'asrc_controller': {
        'use_sim_time': True, 'publish_on': 'timer', 'sensor_timeout': 0.5}})
    states = listen(ros, '/asrc_controller/state', KEEP_ALL_LATCHED, JointState, raw=False)
    # the controller's joint_states and (use_sim_time) /clock subscriptions
    proc = launch_player(ros, bag, '--topics', '/joint_states', '--wait-for-subscribers', 2)
    finish(ros, proc, lambda: len(states) >= 20)
    # the timer commands are stamped with the controller's clock: the bag's log time, 1000 s
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in states]
    assert all(1000.0 <= s <= 1008.0 for s in stamps), stamps[:5]
    assert ctrl.poll() is None


def test_a_lockstep_bag_plays_on_its_stamps_and_a_use_sim_time_node_sees_their_times(
        ros, tmp_path):
    """/clock from the stamps (0 .. 0.98 s), not the log times (1.797e9 s), and on their pace."""
    from rclpy.parameter import Parameter
    bag, _, _ = lockstep(tmp_path / 'lockstep',
                         simulator={'lockstep': True, 'publish_clock': False})
    clocks = listen(ros, '/clock', KEEP_ALL, Clock, raw=False)
    got_js = listen(ros, '/joint_states')
    node = rclpy.create_node('sim_time_reader', context=ros.context, parameter_overrides=[
        Parameter('use_sim_time', Parameter.Type.BOOL, True)])
    ros.executor.add_node(node)
    seen: list[tuple[int, int]] = []            # (the node's time, the message's stamp) [ns]

    def on_message(m):
        seen.append((node.get_clock().now().nanoseconds,
                     m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec))
    for topic in ('/joint_states', '/asrc_controller/state'):
        node.create_subscription(JointState, topic, on_message, KEEP_ALL)
    try:
        # ros.node: /clock, /joint_states; node: both topics and its time source's /clock
        proc = launch_player(ros, bag, '--wait-for-subscribers', 5)
        out = finish(ros, proc, lambda: len(got_js) == 50 and len(seen) == 100)
        ros.spin_until(lambda: clocks and clock_ns(clocks)[-1] == 49 * PERIOD_NS, 10.0,
                       'the last /clock')
    finally:
        ros.executor.remove_node(node)
        node.destroy_node()
    t = clock_ns(clocks)
    assert t[0] == 0 and t[-1] == 49 * PERIOD_NS                          # the stamps' time
    assert all(b > a for a, b in zip(t, t[1:]))
    assert {k * PERIOD_NS for k in range(50)} <= set(t)                   # each stamp's own
    span = got_js[-1][0] - got_js[0][0]
    assert 0.7 * 0.98 < span < 2.0 * 0.98         # on the stamps' pace, not the log's 0.147 s
    # the node's time is the stamps' (0 .. 0.98 s), not the log's 1.797e9 s; how far it trails a
    # message is the host's load, so only the time base is checked
    lag = sorted(abs(now - stamp) for now, stamp in seen)
    assert lag[-1] < 1_000_000_000, lag[-5:]
    assert 'bag time and /clock: the stamps of /joint_states (recorded simulator parameters)' \
        in out
    assert 'asrc_player: 100 messages on 2 topics and ' in out and '0.980 s of bag' in out


def test_the_bag_time_is_told_by_the_parameters_else_by_the_stamps(tmp_path, bag100, capsys):
    from rosbags.highlevel import AnyReader
    from asrc_ros.cli.player import main, timeline_of

    def timeline(bag):
        with AnyReader([bag]) as reader:
            return timeline_of(reader, bag)
    told = timeline(lockstep(tmp_path / 'no_params')[0])          # stamps 1.8e9 s from the log
    assert told.stamps and 'stamps far from the log times' in told.source
    assert [told.play_ns(T_WALL_NS + k * LOCKSTEP_LOG_NS) for k in (0, 1, 49)] == \
        [0, PERIOD_NS, 49 * PERIOD_NS]
    assert told.play_ns(T_WALL_NS + LOCKSTEP_LOG_NS // 2) == PERIOD_NS // 2   # interpolated
    assert told.play_ns(T_WALL_NS - 10 ** 9) == 0                             # held
    assert told.play_ns(T_WALL_NS + 10 ** 9) == 49 * PERIOD_NS
    assert not timeline(bag100[0]).stamps                         # wall stamps: the log time
    free = lockstep(tmp_path / 'free', simulator={'lockstep': False, 'publish_clock': False})
    assert not timeline(free[0]).stamps                           # the parameters say wall
    # --start-offset is bag time: the stamps' 0.98 s, not the 0.15 s of log
    from asrc_ros.cli.player import _parser, _prepare
    with AnyReader([tmp_path / 'no_params']) as reader:
        _, opts = _prepare(_parser().parse_args([str(tmp_path / 'no_params'),
                                                 '--start-offset', '0.5']), reader)
    assert opts.start_offset_ns == 500_000_000 and opts.timeline.stamps
    assert main([str(tmp_path / 'no_params'), '--start-offset', '1']) == 2
    assert capsys.readouterr().err.splitlines()[-1] == \
        "asrc_player: error: --start-offset 1: must be <= the bag's length, 0.980 s"


@pytest.mark.parametrize('args, message', [
    (['--rate', '0'], '--rate 0: must be a finite number > 0'),
    (['--rate', '-1'], '--rate -1: must be a finite number > 0'),
    (['--start-offset', '-0.5'], '--start-offset -0.5: must be a number of seconds >= 0'),
    (['--start-offset', '5'], "--start-offset 5: must be <= the bag's length, 1.980 s"),
    (['--topics', '/odom', '/joint_states'],
     '--topics /odom: not in the bag (its topics: /asrc_controller/state /joint_states)'),
    (['--clock-hz', '0'], '--clock-hz 0: must be a finite number > 0'),
])
def test_player_refuses_bad_options_in_one_line(bag100, capsys, args, message):
    from asrc_ros.cli.player import main
    assert main([str(bag100[0]), *args]) == 2
    assert capsys.readouterr().err == f'asrc_player: error: {message}\n'


def test_player_refuses_a_missing_path_and_a_non_bag(tmp_path, capsys):
    from asrc_ros.cli.player import main
    assert main([str(tmp_path / 'nope')]) == 2
    (tmp_path / 'file.txt').write_text('hello')
    assert main([str(tmp_path / 'file.txt')]) == 2
    assert main([str(tmp_path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0] == f'asrc_player: error: {tmp_path}/nope: no such bag'
    assert err[1].startswith(f'asrc_player: error: {tmp_path}/file.txt: not a readable bag')
    assert err[2] == f'asrc_player: error: {tmp_path}: no metadata.yaml, not a finished bag'
    assert len(err) == 3


# -- asrc_whatif ------------------------------------------------------------------------------

def read_bag(bag: Path) -> dict[str, list]:
    """topic -> [(log time, raw, message)]."""
    from rosbags.highlevel import AnyReader
    out: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t, raw, reader.deserialize(raw, conn.msgtype)))
    return out


def answered(msgs) -> dict[str, list[float]]:
    """label -> [tau_r, tau_l] of the commands that answer a sample (watchdog zeros left out)."""
    return {m.layout.dim[0].label: list(m.data) for _, _, m in msgs
            if m.layout.dim[0].label != 'wheel'}


def by_stamp(msgs) -> dict[int, np.ndarray]:
    return {m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec: np.asarray(m.position)
            for _, _, m in msgs}


def ep_of(bag: dict[str, list]):
    from asrc_ros.core.loop.experiment import result_from_arrays
    from asrc_ros.core.plants.pioneer3 import PlantParams
    msgs = bag['/asrc_controller/state']
    states = by_stamp(msgs)
    return result_from_arrays(np.array(list(states)), list(msgs[0][2].name),
                              np.array(list(states.values())), PlantParams()).metrics


def whatif(*args) -> dict:
    proc = subprocess.run([sys.executable, '-m', 'asrc_ros.cli.whatif', *map(str, args),
                           '--json'], capture_output=True, text=True, timeout=60,
                          stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_whatif_with_the_recorded_gains_reproduces_a_recorded_lockstep_run(ros, tmp_path):
    from asrc_ros.core.config.files import load_params
    from asrc_ros.core.loop.session import ControlSession
    files = [ROOT / 'config' / 'pioneer3.yaml', ROOT / 'config' / 'asrc1.yaml']
    params = load_params(files)
    names = list(ControlSession(params['asrc_controller']).signal_names)
    bag = tmp_path / 'asrc1'
    rec = ros.launch('asrc_ros.nodes.recorder', {'asrc_recorder': {'bag': str(bag)}})
    sim = ros.launch('asrc_ros.nodes.simulator', {'asrc_simulator': {
        **params['asrc_simulator'], 'lockstep': True, 'duration': 5.0,
        'wait_for_subscribers': 2}})
    ctrl = ros.launch('asrc_ros.nodes.controller', {'asrc_controller':
                                                    params['asrc_controller']})
    ros.spin_until(lambda: 'duration reached' in Path(sim.log_path).read_text(), 60.0,
                   'the lockstep run')
    for proc in (ctrl, sim, rec):
        proc.send_signal(signal.SIGINT)
        assert proc.wait(20) == 0

    same = whatif(bag, '--params-file', files[0], '--params-file', 'asrc1',
                  '--out', tmp_path / 'same')
    recorded, replay = read_bag(bag), read_bag(tmp_path / 'same')
    assert same['samples'] == 250 and same['rejected'] == 0
    assert same['max_tau_difference'] == 0.0 and same['matched'] == 250
    assert same['rms_tau_whatif'] == same['rms_tau_recorded']
    # every command the controller sent for a sample, to the bit
    want, got = answered(recorded['/wheel_torques']), answered(replay['/wheel_torques'])
    assert len(want) > 200 and all(got[label] == tau for label, tau in want.items())
    # the state the node published, sample for sample, with the same names
    assert [list(m.name) for _, _, m in replay['/asrc_controller/state']] == [names] * 250
    assert [list(m.name) for _, _, m in recorded['/asrc_controller/state']] == [names] * 250
    want_s, got_s = by_stamp(recorded['/asrc_controller/state']), \
        by_stamp(replay['/asrc_controller/state'])
    assert list(got_s) == sorted(want_s)
    for stamp, values in want_s.items():
        np.testing.assert_array_equal(got_s[stamp], values)
    # the recorded motion and ground truth are copied as they were
    for topic in ('/joint_states', '/ground_truth'):
        assert [(t, raw) for t, raw, _ in replay[topic]] == \
            [(t, raw) for t, raw, _ in recorded[topic]]

    # without --params-file: the recorded run's own parameters, the same answers
    own = whatif(bag, '--out', tmp_path / 'own')
    assert own['max_tau_difference'] == 0.0 and own['matched'] == 250
    other = whatif(bag, '--set', 'asrc.varpi=0.1', '--out', tmp_path / 'varpi01')
    asmc = whatif(bag, '--params-file', 'asmc', '--out', tmp_path / 'asmc')
    assert other['max_tau_difference'] > 1.0 and asmc['max_tau_difference'] > 1.0
    assert asmc['controller'] == 'asmc'
    assert other['rms_tau_whatif'] != pytest.approx(same['rms_tau_whatif'], rel=1e-3)
    # open loop: the what-if torques do not move the robot, E_p is the recorded run's
    ep = ep_of(recorded)['rms_ep_m']
    assert ep_of(read_bag(tmp_path / 'varpi01'))['rms_ep_m'] == pytest.approx(ep, abs=1e-12)
    # asrc_analyze reads a what-if bag as a run of the what-if controller
    from asrc_ros.analysis.bag import read_run
    analysed = read_run(tmp_path / 'varpi01')
    assert analysed.controller['asrc.varpi'] == 0.1 and analysed.kind == 'asrc'
    assert analysed.result.metrics['rms_ep_m'] == pytest.approx(ep, abs=1e-12)
    assert analysed.result.metrics['rms_tau'] == pytest.approx(other['rms_tau_whatif'],
                                                               rel=1e-12)


def test_whatif_answers_a_resent_sample_again_and_refuses_what_the_node_refuses(tmp_path):
    from asrc_ros.core.config.files import load_params
    from asrc_ros.core.loop.session import ControlSession
    ts = _typestore()
    period = PERIOD_NS
    samples = [(k * period, [0.08 * k, 0.06 * k], [4.0 - 0.01 * k, 3.0]) for k in range(30)]
    rows, t = [], T0_NS
    for k, (stamp, q, q_dot) in enumerate(samples):
        rows.append((t, joint_state(ts, stamp, q, q_dot)))
        t += 1000
        if k == 10:                         # lockstep resends the sample: the same answer
            rows.append((t, joint_state(ts, stamp, q, q_dot)))
            t += 1000
        if k == 20:                         # a stale stamp and a wrong joint: refused
            rows.append((t, joint_state(ts, stamp - period, q, q_dot)))
            rows.append((t + 1, joint_state(ts, stamp + 1, q, q_dot, names=('a', 'b'))))
            t += 1000
    bag = write_bag(tmp_path / 'synthetic', {'/joint_states': (VOLATILE, rows)})
    out = whatif(bag, '--params-file', 'asrc1', '--out', tmp_path / 'out')
    assert (out['samples'], out['repeats'], out['rejected']) == (30, 1, 2)
    assert out['rms_tau_recorded'] is None and out['matched'] == 0
    # the session the node runs, fed the good samples only
    session = ControlSession(load_params([ROOT / 'config' / 'asrc1.yaml'])['asrc_controller'])
    want = [list(session.on_sample(stamp, q, q_dot).tau) for stamp, q, q_dot in samples]
    torques = [list(m.data) for _, _, m in read_bag(tmp_path / 'out')['/wheel_torques']]
    assert torques == want[:11] + [want[10]] + want[11:]
    states = read_bag(tmp_path / 'out')['/asrc_controller/state']
    rejected = session.signal_names.index('rejected_samples')
    assert [m.position[rejected] for _, _, m in states] == [0.0] * 21 + [2.0] * 9


def test_whatif_refuses_bad_input_in_one_line(tmp_path, bag100, capsys):
    from asrc_ros.cli.whatif import main
    bag = str(bag100[0])
    cases = [
        ([bag, '--out', str(tmp_path / 'o')],
         f'{bag}: no recorded asrc_controller parameters; give --params-file FILE (e.g. '
         'asrc1)'),
        ([str(tmp_path / 'nope'), '--params-file', 'asrc1', '--out', str(tmp_path / 'o')],
         f'{tmp_path}/nope: no such bag'),
        ([bag, '--params-file', 'asrc1', '--set', 'asrc.varpi=-1', '--out',
          str(tmp_path / 'o')], 'asrc.varpi = -1.0: must be in [0.001, 10]'),
        ([bag, '--params-file', 'asrc1', '--set', 'asrc.varpo=1', '--out', str(tmp_path / 'o')],
         "--set 'asrc.varpo=1': unknown parameter 'asrc.varpo'; did you mean 'asrc.varpi'?"),
        ([bag, '--params-file', 'asrc1', '--out', str(tmp_path)],
         f'--out {tmp_path}: exists already, not overwriting'),
        ([bag, '--params-file', 'asrc1', '--set', 'joints=[r, left_wheel_joint]',
          '--set', 'right_wheel_names=[r]', '--out', str(tmp_path / 'o')],
         f"{bag}: no usable /joint_states sample (100 refused; the last: missing joint: need "
         "['r', 'left_wheel_joint'], got ['right_wheel_joint', 'left_wheel_joint'])"),
    ]
    for args, message in cases:
        assert main(args) == 2, args
        assert capsys.readouterr().err == f'asrc_whatif: error: {message}\n'
    assert not (tmp_path / 'o').exists()
    nojs = write_bag(tmp_path / 'nojs', {'/odom_like': (VOLATILE, ramp(3))})
    assert main([str(nojs), '--params-file', 'asrc1', '--out', str(tmp_path / 'o')]) == 2
    assert capsys.readouterr().err == \
        f'asrc_whatif: error: {nojs}: need one .../joint_states topic, the bag has none ' \
        '(topics: /odom_like)\n'
    assert not (tmp_path / 'o').exists()
