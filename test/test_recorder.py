"""asrc_recorder: bags that both readers read message for message; SIGINT and SIGKILL."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray


QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1000,
                 reliability=ReliabilityPolicy.RELIABLE)
JS_DIR = Path(__file__).resolve().parent / 'js'


def start_recorder(ros, bag: Path, **params):
    rec = ros.launch('asrc_ros.nodes.recorder',
                     {'asrc_recorder': {'bag': str(bag), **params,
                                        'topics': ['/joint_states', '/wheel_torques']}})
    js = ros.node.create_publisher(JointState, 'joint_states', QOS)
    tq = ros.node.create_publisher(Float64MultiArray, 'wheel_torques', QOS)
    ros.spin_until(lambda: js.get_subscription_count() > 0 and tq.get_subscription_count() > 0,
                   10.0, 'the recorder to subscribe')
    return rec, js, tq


def publish(ros, js, tq, n: int, start: int = 0, stamp0_ns: int = 0):
    """``n`` JointStates stamped ``stamp0_ns + k * 20 ms`` and as many torques."""
    for k in range(start, start + n):
        msg = JointState(name=['right_wheel_joint', 'left_wheel_joint'],
                         position=[0.001 * k, -0.001 * k], velocity=[4.0, 3.0])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp0_ns + k * 20_000_000,
                                                                10 ** 9)
        js.publish(msg)
        tq.publish(Float64MultiArray(data=[float(k), -float(k)]))
        if k % 200 == 0:
            ros.spin_for(0.001)
    for pub in (js, tq):
        assert pub.wait_for_all_acked(Duration(seconds=30))   # a loaded machine: slow acks


def read_rosbags(bag: Path):
    from rosbags.highlevel import AnyReader
    out = {}
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            out.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    return out


def file_order(bag: Path) -> list[tuple[str, int, int | None]]:
    """Every message's (topic, log time, stamp or None) [ns] as written (mcap's reader)."""
    from mcap.reader import make_reader

    from asrc_ros.nodes.recorder import leading_stamp
    with next(bag.glob('*.mcap')).open('rb') as fh:
        return [(channel.topic, message.log_time, leading_stamp(message.data))
                for _, channel, message in make_reader(fh).iter_messages(log_time_order=False)]


def log_times(bag: Path) -> dict[str, list[tuple[int, int | None]]]:
    """Per topic, every message's (log time, stamp) [ns] as written."""
    out: dict[str, list[tuple[int, int | None]]] = {}
    for topic, t, stamp in file_order(bag):
        out.setdefault(topic, []).append((t, stamp))
    return out


def custom_data(bag: Path) -> dict[str, str]:
    import yaml
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return meta['custom_data']


def mcap_summary(bag: Path) -> dict:
    """The bag's MCAP summary as @mcap/core's McapIndexedReader reads it (under node)."""
    node = shutil.which('node')
    if node is None:
        pytest.skip('node is not installed: the MCAP summary is read by @mcap/core under node')
    proc = subprocess.run([node, str(JS_DIR / 'mcap_summary.js'), str(next(bag.glob('*.mcap')))],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, f'{proc.stderr} (npm ci --prefix test/js installs @mcap/core)'
    return json.loads(proc.stdout)


@pytest.mark.parametrize('run', ['asrc1_varpi0.5', 'asrc1_varpi0.3', 'asrc1_varpi0.1', 'asrc2',
                                 'asmc'])
def test_the_committed_lockstep_bags_span_their_60_s_in_mcaps_own_reader(run):
    # ./scripts/run records them in lockstep, many times faster than real time
    bag = Path(__file__).resolve().parents[1] / 'bags' / 'paper' / run
    summary = mcap_summary(bag)
    assert int(summary['messageStartTime']) == 0
    assert 60e9 - 20e6 <= int(summary['messageEndTime']) <= 60e9
    assert summary['channels']['/joint_states'] == '3000'
    assert int(summary['channels']['/live/tracking']) == 3000
    assert custom_data(bag)['asrc_ros.log_time'] == 'sim'


def recorder_counts(ros) -> dict[str, int]:
    """The messages the recorder says it wrote per topic (its /diagnostics, 2 Hz), as they come."""
    from diagnostic_msgs.msg import DiagnosticArray
    written: dict[str, int] = {}

    def on_diagnostics(msg):
        for status in msg.status:
            if status.name == 'asrc_recorder':
                written.update({kv.key: int(kv.value) for kv in status.values})
    ros.node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    return written


def read_mcap(bag: Path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    out = {}
    with next(bag.glob('*.mcap')).open('rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append(msg)
    return out


@pytest.mark.parametrize('compression', ['none', 'zstd'])
def test_sigint_finalizes_every_message_readable_by_both_readers(ros, tmp_path, compression):
    bag = tmp_path / 'run'
    rec, js, tq = start_recorder(ros, bag, compression=compression)
    t0 = time.time_ns()
    publish(ros, js, tq, 500, stamp0_ns=t0)                 # stamped by the wall clock
    rec.send_signal(signal.SIGINT)
    assert rec.wait(20) == 0
    t1 = time.time_ns()
    # ... so logged at receipt, in the wall clock's time
    assert custom_data(bag)['asrc_ros.log_time'] == 'receipt'
    times = [t for topic in log_times(bag).values() for t, _ in topic]
    assert len(times) == 1000 and t0 <= min(times) and max(times) <= t1
    assert (bag / 'metadata.yaml').is_file()
    a, b = read_rosbags(bag), read_mcap(bag)
    assert len(a['/joint_states']) == len(b['/joint_states']) == 500
    assert len(a['/wheel_torques']) == len(b['/wheel_torques']) == 500
    for x, y in zip(a['/joint_states'], b['/joint_states']):
        assert list(x.position) == list(y.position) and x.name == list(y.name)
        assert x.header.stamp.nanosec == y.header.stamp.nanosec
    assert [list(m.data) for m in a['/wheel_torques']] == \
        [[float(k), -float(k)] for k in range(500)]
    import yaml
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap'
    assert meta['message_count'] == 1000
    topics = {t['topic_metadata']['name']: t['topic_metadata']
              for t in meta['topics_with_message_count']}
    assert topics['/joint_states']['offered_qos_profiles']        # the publisher's QoS
    if compression != 'none':
        from mcap.reader import make_reader
        with next(bag.glob('*.mcap')).open('rb') as fh:
            chunks = make_reader(fh).get_summary().chunk_indexes
        assert chunks and {c.compression for c in chunks} == {compression}


def test_stopping_writes_what_the_readers_hold_but_the_executor_has_not_taken(ros, tmp_path):
    # SIGINT right after the publishers' acks: the executor may not have taken them all (a CI
    # run kept 277 of 500). Here it takes none: the recorder is never spun
    from rclpy.parameter import Parameter

    from asrc_ros.nodes.recorder import AsrcRecorder
    bag = tmp_path / 'held'
    rec = AsrcRecorder(context=ros.context, parameter_overrides=[
        Parameter('bag', value=str(bag)),
        Parameter('topics', value=['/joint_states', '/wheel_torques']),
        Parameter('parameters_of', Parameter.Type.STRING_ARRAY, [''])])
    js = ros.node.create_publisher(JointState, 'joint_states', QOS)
    tq = ros.node.create_publisher(Float64MultiArray, 'wheel_torques', QOS)
    try:
        ros.spin_until(lambda: (rec._discover(), js.get_subscription_count() > 0
                                and tq.get_subscription_count() > 0)[1],
                       10.0, 'the recorder to subscribe')
        publish(ros, js, tq, 300)
        assert rec.counts == {'/wheel_torques': 0, '/joint_states': 0}
    finally:
        rec.destroy_node()
    assert rec.counts == {'/wheel_torques': 300, '/joint_states': 300}
    # no simulator to ask; stamps from 0 are simulated time: the log times are the stamps,
    # and the torques, all taken on one side of the JointStates, held and written at 0 or
    # taken after them, at the newest stamp
    assert custom_data(bag)['asrc_ros.log_time'] == 'sim'
    times = log_times(bag)
    assert [t for t, _ in times['/joint_states']] == [k * 20_000_000 for k in range(300)]
    assert [t for t, _ in times['/joint_states']] == [s for _, s in times['/joint_states']]
    assert len({t for t, _ in times['/wheel_torques']} & {0, 299 * 20_000_000}) == 1
    msgs = read_mcap(bag)
    assert [m.position[0] for m in msgs['/joint_states']] == \
        pytest.approx([0.001 * k for k in range(300)])
    assert [m.data[0] for m in msgs['/wheel_torques']] == [float(k) for k in range(300)]


def test_sigkill_then_recover_keeps_every_complete_chunk(ros, tmp_path):
    bag = tmp_path / 'killed'
    rec, js, tq = start_recorder(ros, bag)
    publish(ros, js, tq, 9000)                  # > 1 MiB: rosbags closes a chunk per MiB
    mcap = bag / 'killed.mcap'
    # acked is not yet written: kill once the first chunk is on disk, not before
    ros.spin_until(lambda: mcap.is_file() and mcap.stat().st_size > 2 ** 20, 30.0,
                   'the first 1 MiB chunk on disk')
    rec.send_signal(signal.SIGKILL)
    rec.wait(10)
    assert not (bag / 'metadata.yaml').exists()
    proc = subprocess.run([sys.executable, '-m', 'asrc_ros.cli.recover', str(bag)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    out = bag.with_name('killed.recovered')
    msgs = read_rosbags(out)
    n = len(msgs['/joint_states'])
    assert 1000 < n < 9000                      # the complete chunks, not the pending one
    assert [m.position[0] for m in msgs['/joint_states']] == \
        pytest.approx([0.001 * k for k in range(n)])           # a prefix, in order
    assert len(read_mcap(out)['/joint_states']) == n


def test_recover_refuses_a_non_bag(tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'asrc_ros.cli.recover', str(tmp_path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f'asrc_recover: error: {tmp_path}: no .mcap file to recover'


def test_recover_refuses_a_file_that_is_not_mcap(tmp_path):
    (tmp_path / 'run').mkdir()
    (tmp_path / 'run' / 'run.mcap').write_text('hello')
    proc = subprocess.run([sys.executable, '-m', 'asrc_ros.cli.recover', str(tmp_path / 'run')],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().endswith('run.mcap: not an MCAP file')
    assert not (tmp_path / 'run.recovered').exists()


def test_recover_of_a_bag_killed_before_its_first_chunk_says_so(tmp_path):
    (tmp_path / 'run').mkdir()
    (tmp_path / 'run' / 'run.mcap').write_bytes(b'\x89MCAP0\r\n\x01\x05')   # header cut
    proc = subprocess.run([sys.executable, '-m', 'asrc_ros.cli.recover', str(tmp_path / 'run')],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1 and 'no complete chunk' in proc.stderr
    assert 'Traceback' not in proc.stderr and not (tmp_path / 'run.recovered').exists()


def test_recover_of_an_empty_mcap_says_nothing_was_written(tmp_path):
    (tmp_path / 'run').mkdir()
    (tmp_path / 'run' / 'run.mcap').write_bytes(b'')       # SIGKILL before the first chunk
    proc = subprocess.run([sys.executable, '-m', 'asrc_ros.cli.recover', str(tmp_path / 'run')],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().endswith('run.mcap: 0 bytes, killed before its first chunk was '
                                        'written: no complete chunk to recover')
    assert not (tmp_path / 'run.recovered').exists()


def test_recorder_refuses_to_overwrite(ros, tmp_path):
    proc = ros.launch('asrc_ros.nodes.recorder', {'asrc_recorder': {'bag': str(tmp_path)}})
    assert proc.wait(20) == 2
    time.sleep(0.1)
    assert 'exists already, not overwriting' in Path(proc.log_path).read_text()


def test_a_recorded_lockstep_run_analyses_to_asrc_runs_metrics(ros, tmp_path):
    import json
    from asrc_ros.cli.analyze import analyze_bag
    from asrc_ros.core.config.files import load_params
    from asrc_ros.core.loop.experiment import run
    config = Path(__file__).resolve().parents[1] / 'config'
    params = load_params([config / 'pioneer3.yaml', config / 'asrc1.yaml'])
    bag = tmp_path / 'asrc1'
    rec = ros.launch('asrc_ros.nodes.recorder', {'asrc_recorder': {'bag': str(bag)}})
    launched = {'asrc_simulator': {**params['asrc_simulator'], 'lockstep': True,
                                   'duration': 10.0, 'wait_for_subscribers': 2},
                'asrc_controller': params['asrc_controller']}
    sim = ros.launch('asrc_ros.nodes.simulator', {'asrc_simulator':
                                                  launched['asrc_simulator']})
    ctrl = ros.launch('asrc_ros.nodes.controller', {'asrc_controller':
                                                    params['asrc_controller']})
    ros.spin_until(lambda: 'duration reached' in Path(sim.log_path).read_text(), 60.0,
                   'the lockstep run')
    ros.spin_for(0.5)
    for proc in (ctrl, sim, rec):
        proc.send_signal(signal.SIGINT)
        assert proc.wait(20) == 0
    import yaml
    from asrc_ros.nodes.recorder import PARAMETERS_KEY
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    stored = yaml.safe_load(meta['custom_data'][PARAMETERS_KEY])
    for node in ('asrc_controller', 'asrc_simulator'):     # the run's parameters, every one
        for name, value in launched[node].items():
            assert stored[node]['ros__parameters'][name] == pytest.approx(value), name
    # logged in simulated time, as the simulator's parameters (fetched before the first
    # JointState) say: each JointState at its stamp, nothing before 0 nor backwards, and the
    # summary a reader no one here wrote reads spans the 10 s simulated, not the wall time
    assert meta['custom_data']['asrc_ros.log_time'] == 'sim'
    assert "log times: simulated time (asrc_simulator's parameters (lockstep))" in \
        Path(rec.log_path).read_text()
    rows = file_order(bag)
    assert all(t == stamp for topic, t, stamp in rows if topic == '/joint_states')
    written = [t for _, t, _ in rows]
    assert written == sorted(written) and written[0] == 0
    summary = mcap_summary(bag)
    assert int(summary['messageStartTime']) == 0
    assert 10e9 - 20e6 <= int(summary['messageEndTime']) <= 10e9       # within one period
    assert int(summary['messageCount']) == len(rows)
    assert {'/joint_states', '/wheel_torques', '/asrc_controller/state', '/ground_truth',
            '/robot_description'} <= set(summary['channels'])
    assert summary['channels']['/robot_description'] == '1'
    recorded = analyze_bag(bag)
    got = recorded.metrics
    want = run(params['asrc_controller'], params['asrc_simulator'], 10.0).metrics
    missing = sorted(set(range(500)) - set(np.round(recorded.signals['t'] / 0.02).astype(int)))
    assert got['samples'] == want['samples'] == 500, f'samples missing: {missing}'
    for key in ('rms_ep_m', 'max_ep_m', 'rms_ep_truth_m', 'rms_tau', 'final_gamma'):
        assert got[key] == pytest.approx(want[key], abs=1e-9), key
    missing = tmp_path / 'gone'
    out = subprocess.run([sys.executable, '-m', 'asrc_ros.cli.analyze', str(bag), str(missing),
                          '--json'], capture_output=True, text=True, timeout=60)
    assert out.returncode == 1                       # the second path does not exist ...
    assert out.stderr.strip().startswith(f'asrc_analyze: error: {missing}'), out.stderr
    assert json.loads(out.stdout)[str(bag)]['samples'] == 500   # ... the first is analysed


def test_a_free_running_run_is_logged_in_wall_clock_time_with_its_robot_description(
        ros, tmp_path):
    from rosbags.highlevel import AnyReader

    from asrc_ros.core.plants.pioneer3 import PlantParams
    from asrc_ros.core.plants.base import robot_urdf
    bag = tmp_path / 'free'
    t0 = time.time_ns()
    rec = ros.launch('asrc_ros.nodes.recorder', {'asrc_recorder': {
        'bag': str(bag), 'topics': ['joint_states', 'robot_description']}})
    # a command writer here: the free-running simulator then starts at once, once the
    # recorder reads (it sends its first sample again each period until a command comes)
    ros.node.create_publisher(Float64MultiArray, 'wheel_torques', QOS)
    sim = ros.launch('asrc_ros.nodes.simulator')
    written = recorder_counts(ros)
    ros.spin_until(lambda: written.get('/joint_states', 0) >= 10, 30.0, '10 JointStates written')
    for proc in (sim, rec):
        proc.send_signal(signal.SIGINT)
        assert proc.wait(20) == 0
    t1 = time.time_ns()
    assert "log times: wall clock (asrc_simulator's parameters (free-running" in \
        Path(rec.log_path).read_text()
    assert custom_data(bag)['asrc_ros.log_time'] == 'receipt'
    times = log_times(bag)
    assert len(times['/joint_states']) > 5 and len(times['/robot_description']) == 1
    assert all(t0 <= t <= t1 for topic in times.values() for t, _ in topic)
    assert all(t0 <= stamp <= t for t, stamp in times['/joint_states'])   # wall-clock stamps
    with AnyReader([bag]) as reader:
        (conn,) = [c for c in reader.connections if c.topic == '/robot_description']
        (_, _, raw), = reader.messages(connections=[conn])
        assert reader.deserialize(raw, conn.msgtype).data == robot_urdf(PlantParams())


def test_a_bad_log_time_is_one_line_and_no_bag(ros, tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'asrc_ros.nodes.recorder', '--ros-args', '-p',
                           'log_time:=wall', '-p', f'bag:={tmp_path / "bag"}'], env=ros.env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr == "asrc_recorder: error: log_time = 'wall': must be one of auto, " \
        'receipt, sim\n'
    assert not (tmp_path / 'bag').exists()


def test_the_log_clock_is_the_newest_stamp_and_tells_simulated_from_wall_stamps():
    import struct

    from asrc_ros.nodes.recorder import LogClock

    def stamped(ns: int, big: bool = False) -> bytes:        # a Header's CDR start
        order = '>' if big else '<'
        return bytes([0, 0 if big else 1, 0, 0]) + struct.pack(f'{order}iI', *divmod(ns, 10 ** 9))
    decided = []
    clock = LogClock('auto', lambda kind, why: decided.append(kind))
    assert clock.now() is None                                # undecided: held
    clock.observe(stamped(2_500_000_000))
    assert decided == ['sim'] and clock.now() == 2_500_000_000
    clock.observe(stamped(1_000_000_000, big=True))           # a reset: never backwards
    clock.observe(b'\x00\x01')                                # no stamp: ignored
    assert clock.now() == 2_500_000_000
    clock.observe(stamped(3_000_000_000, big=True))
    assert clock.now() == 3_000_000_000 and decided == ['sim']
    wall = LogClock('auto')
    wall.observe(stamped(time.time_ns()))
    before = time.time_ns()
    assert wall.kind == 'receipt' and before <= wall.now() <= time.time_ns()
    forced = LogClock('sim')
    forced.observe(stamped(time.time_ns() - 10 ** 9))
    assert forced.kind == 'sim' and forced.now() < time.time_ns()


def test_a_live_parameter_change_is_in_the_bag_and_the_start_values_in_its_metadata(
        ros, tmp_path):
    import yaml
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from rosbags.highlevel import AnyReader
    from asrc_ros.nodes.recorder import PARAMETERS_KEY
    bag = tmp_path / 'tuned'
    rec = ros.launch('asrc_ros.nodes.recorder', {'asrc_recorder': {
        'bag': str(bag), 'topics': ['/parameter_events'], 'parameters_of': ['asrc_controller']}})
    ros.launch('asrc_ros.nodes.controller')
    written = recorder_counts(ros)
    client = AsyncParameterClient(ros.node, 'asrc_controller')
    ros.spin_until(client.services_are_ready, 10.0, 'the controller')
    # a change made before the recorder matched the controller's writer would be lost: change
    # until one is on disk (the recorder's /diagnostics count, at 1 Hz: 1.2 s after a change
    # it has it), the last one to 0.3. At least one change: a node's start-up event (its
    # parameters declared) may be on disk already (one was, once, before any change)
    values = iter([0.4, 0.3] * 20)
    while True:
        value = next(values)
        assert ros.call(lambda: client.set_parameters(
            [Parameter('asrc.varpi', value=value)])).results[0].successful
        ros.spin_for(1.2)
        if written.get('/parameter_events', 0) >= 1:
            break
    if value != 0.3:
        n = written['/parameter_events']
        ros.call(lambda: client.set_parameters([Parameter('asrc.varpi', value=0.3)]))
        ros.spin_until(lambda: written['/parameter_events'] > n, 10.0, 'the last one')
    rec.send_signal(signal.SIGINT)
    assert rec.wait(20) == 0
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    stored = yaml.safe_load(meta['custom_data'][PARAMETERS_KEY])['asrc_controller']
    assert stored['ros__parameters']['asrc.varpi'] in (0.5, 0.4, 0.3)   # when it was fetched
    with AnyReader([bag]) as reader:
        recorded = {}
        for c, _, raw in reader.messages():
            recorded.setdefault(c.topic, []).append(reader.deserialize(raw, c.msgtype))
    changes = [(e.node, p.name, p.value.double_value) for e in recorded['/parameter_events']
               for p in e.changed_parameters]
    assert changes and changes[-1] == ('/asrc_controller', 'asrc.varpi', 0.3)
    # and the live view's change events derived from them (asrc_ros.live.derive)
    last = recorded['/live/parameter_changes'][-1]
    assert (last.node, last.name, last.new_value, last.new_value_double) == \
        ('/asrc_controller', 'asrc.varpi', '0.3', 0.3)
