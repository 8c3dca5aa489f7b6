"""
The controller's ``~/preview`` and ``/diagnostics`` over DDS.

A preview of a lockstep run predicts what a headless run of the core predicts from the same
state (the same samples: the same session); previews at 10 Hz leave every sample answered and
the run as it is without them; a bad value gets the refusal a parameter change gets;
``/diagnostics`` carries the figures the core computes over the window.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from asrc_ros.core.loop.preview import LoopState, model_values, run_from
from asrc_ros.core.config.schema import validate

from test_preview import running

CONFIG = Path(__file__).resolve().parents[1] / 'config'
FILES = ['--ros-args', '--params-file', str(CONFIG / 'pioneer3.yaml'), '--params-file',
         str(CONFIG / 'asrc1.yaml')]
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _double(name: str, value: float) -> ParameterMsg:
    return ParameterMsg(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                        double_value=value))


def _start(ros, lockstep: bool, duration: float = 600.0):
    ros.launch('asrc_ros.nodes.simulator', args=[
        *FILES, '-p', f'lockstep:={str(lockstep).lower()}', '-p', f'duration:={duration}'])
    ros.launch('asrc_ros.nodes.controller', args=FILES)
    client = ros.node.create_client(SetParameters, '/asrc_controller/preview')
    ros.spin_until(client.service_is_ready, 20.0, 'the preview service')
    return client


def test_a_preview_is_the_headless_prediction_from_the_same_state(ros):
    client = _start(ros, lockstep=True)
    paths = {}
    for which in ('current', 'candidate'):
        ros.node.create_subscription(PathMsg, f'/asrc_controller/preview/{which}',
                                     lambda m, w=which: paths.__setitem__(w, m), LATCHED)
    states = []
    ros.node.create_subscription(JointState, '/asrc_controller/state', states.append, 10)
    ros.spin_until(lambda: len(states) > 100, 30.0, 'the lockstep run under way')
    request = SetParameters.Request(parameters=[_double('asrc.varpi', 0.1)])
    reply = ros.call(lambda: client.call_async(request), 'a preview', timeout=15.0)
    assert [r.successful for r in reply.results] == [True]
    line = reply.results[0].reason
    stamp = re.search(r'\(stamp (\d+)\.(\d{9})\)', line)
    ros.spin_until(lambda: len(paths) == 2 and all(
        (p.header.stamp.sec, p.header.stamp.nanosec) == (int(stamp[1]), int(stamp[2]))
        for p in paths.values()), 10.0, 'both predicted paths of this preview')
    # the headless loop through the same samples: lockstep stamps sample k at k T
    samples = (int(stamp[1]) * 10 ** 9 + int(stamp[2])) // 20_000_000 + 1
    controller, session, monitor, _ = running(('pioneer3', 'asrc1'), samples)
    state = LoopState.of(session, monitor)
    model = model_values(session.config)
    candidate = validate('asrc_controller', {**controller, 'asrc.varpi': 0.1})
    for which, config in (('current', None), ('candidate', candidate)):
        headless = run_from(state, model, 10.0, config, compiled=False)
        got = np.array([(p.pose.position.x, p.pose.position.y) for p in paths[which].poses])
        np.testing.assert_allclose(got, headless.path[::5, :2], rtol=0, atol=1e-9)
        f = headless.figures
        assert f'RMS E_p {f.rms_ep:.4g} m, RMS ||tau|| {f.rms_tau:.4g} N m' in line
    assert line.index('asrc.varpi=0.1 ->') < line.index('current ->')


def test_previews_at_10_hz_leave_every_sample_answered_and_the_run_unchanged(ros):
    # lockstep: a sample not answered in time gets zero torque and the run departs from the
    # headless one; a preview that changed the controller would change it too
    client = _start(ros, lockstep=True, duration=20.0)
    records = {}
    ros.node.create_subscription(
        JointState, '/asrc_controller/state',
        lambda m: records.__setitem__(round(m.position[0] / 0.02), np.array(m.position)),
        QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1000,
                   reliability=ReliabilityPolicy.RELIABLE))
    ros.spin_until(lambda: records, 20.0, 'the lockstep run under way')
    request = SetParameters.Request(parameters=[_double('asrc.varpi', 0.1)])
    pending, replies, t_next = [], [], time.monotonic()
    while 999 not in records:
        if time.monotonic() >= t_next:
            pending.append(client.call_async(request))
            t_next += 0.1
        ros.executor.spin_once(timeout_sec=0.005)
        replies += [f.result() for f in pending if f.done()]
        pending = [f for f in pending if not f.done()]
        assert time.monotonic() < t_next + 30.0, 'the run stopped'
    assert len(replies) >= 10 and all(r.results[0].successful for r in replies)
    _, session, _, plant = running(('pioneer3', 'asrc1'), 0)
    for k in range(1000):
        q, q_dot = plant.measure()
        out = session.on_sample(k * session.period_ns, q, q_dot)
        plant.step(out.tau, session.period)
        if k in records:
            np.testing.assert_allclose(records[k], session.record(), rtol=0, atol=1e-9,
                                       err_msg=f'sample {k}')
    assert len(records) > 900


def test_a_bad_preview_gets_the_refusal_of_a_parameter_change(ros):
    client = _start(ros, lockstep=False)
    setter = ros.node.create_client(SetParameters, '/asrc_controller/set_parameters')
    for bad in (_double('asrc.varpi', -1.0), _double('rate_hz', 100.0),
                _double('asrc.varpy', 0.3), _double('asrc.gamma0', 150.0),
                ParameterMsg(name='asrc.varpi',
                             value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                  string_value='big'))):
        asked = SetParameters.Request(parameters=[bad])
        refused = ros.call(lambda: client.call_async(asked), 'a refused preview').results[0]
        set_ = ros.call(lambda: setter.call_async(asked), 'a refused set').results[0]
        assert not refused.successful and not set_.successful
        assert refused.reason == set_.reason, bad.name


def test_diagnostics_carry_the_cores_figures_over_the_window(ros):
    _start(ros, lockstep=True)
    diags = []
    ros.node.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: diags.extend(s for s in m.status if s.name == '/asrc_controller: tracking'),
        10)
    ros.spin_until(lambda: len(diags) >= 2, 15.0, 'two /diagnostics of the controller')
    values = {kv.key: kv.value for kv in diags[-1].values}
    t_last = float(values['last_sample_t'])
    _, session, monitor, _ = running(('pioneer3', 'asrc1'), int(round(t_last / 0.02)) + 1)
    assert monitor.tracking.t == pytest.approx(t_last, abs=1e-6)
    f = monitor.figures()
    for key, value in (('rms_ep_m', f.rms_ep), ('rms_tau_nm', f.rms_tau),
                       ('max_tau_nm', f.max_tau), ('switching_hz', f.switching_hz),
                       ('projected_share', f.projected), ('samples', f.samples)):
        assert float(values[key]) == pytest.approx(value, rel=1e-5, abs=1e-12), key
    assert f.samples == 250 and diags[-1].level == b'\x00'
    assert 'RMS E_p' in diags[-1].message
