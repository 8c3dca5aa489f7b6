"""asrc_recorder: bags that both readers read message for message; SIGINT and SIGKILL."""

from __future__ import annotations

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


def start_recorder(ros, bag: Path, **params):
    rec = ros.launch('asrc_ros.nodes.recorder',
                     {'asrc_recorder': {'bag': str(bag), **params,
                                        'topics': ['/joint_states', '/wheel_torques']}})
    js = ros.node.create_publisher(JointState, 'joint_states', QOS)
    tq = ros.node.create_publisher(Float64MultiArray, 'wheel_torques', QOS)
    ros.spin_until(lambda: js.get_subscription_count() > 0 and tq.get_subscription_count() > 0,
                   10.0, 'the recorder to subscribe')
    return rec, js, tq


def publish(ros, js, tq, n: int, start: int = 0):
    for k in range(start, start + n):
        msg = JointState(name=['right_wheel_joint', 'left_wheel_joint'],
                         position=[0.001 * k, -0.001 * k], velocity=[4.0, 3.0])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 20_000_000, 10 ** 9)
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
    publish(ros, js, tq, 500)
    rec.send_signal(signal.SIGINT)
    assert rec.wait(20) == 0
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
    from asrc_ros.core.config import load_params
    from asrc_ros.core.experiment import run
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


def test_a_live_parameter_change_is_in_the_bag_and_the_start_values_in_its_metadata(
        ros, tmp_path):
    import yaml
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from rosbags.highlevel import AnyReader
    from asrc_ros.nodes.recorder import PARAMETERS_KEY
    bag = tmp_path / 'tuned'
    rec = ros.launch('asrc_ros.nodes.recorder', {'asrc_recorder': {
        'bag': str(bag), 'topics': ['/parameter_events'], 'parameters_of': ['asrc_controller']}})
    ros.launch('asrc_ros.nodes.controller')
    written = {}

    def on_diagnostics(msg):
        for status in msg.status:
            if status.name == 'asrc_recorder':
                written.update({kv.key: int(kv.value) for kv in status.values})
    ros.node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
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
        events = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
    changes = [(e.node, p.name, p.value.double_value) for e in events
               for p in e.changed_parameters]
    assert changes and changes[-1] == ('/asrc_controller', 'asrc.varpi', 0.3)
