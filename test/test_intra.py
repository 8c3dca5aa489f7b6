"""asrc_ros.nodes.intra: messages handed over in the process, once; loops that do not recurse."""

from __future__ import annotations

import inspect
import math
import signal

import pytest
import rclpy
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from asrc_ros.nodes import intra

QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1000,
                 reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture
def link(ros):
    made = intra.Link(ros.context)
    yield made
    made.close()


def nodes(ros, *names):
    out = []
    for name in names:
        node = rclpy.create_node(name, context=ros.context)
        ros.executor.add_node(node)
        out.append(node)
    return out


def test_without_a_link_the_helpers_are_rclpy_s_own(ros):
    node, = nodes(ros, 'plain')
    pub = node.create_publisher(Float64MultiArray, 'x', QOS)
    assert intra.link_of(node) is None
    assert intra.sender(node, pub) == pub.publish
    sub = intra.subscription(node, Float64MultiArray, 'x', lambda m: None, QOS)
    assert sub.msg_type is Float64MultiArray and not sub.raw


def test_linked_messages_arrive_once_at_once_and_others_still_over_dds(ros, link):
    a, b = nodes(ros, 'intra_a', 'intra_b')
    as_msg, as_raw, outside, stacks = [], [], [], []
    intra.subscription(b, Float64MultiArray, 'ping', as_msg.append, QOS)
    intra.subscription(b, Float64MultiArray, 'ping', as_raw.append, QOS, raw=True)
    pub = a.create_publisher(Float64MultiArray, 'ping', QOS)
    send = intra.sender(a, pub)
    other = ros.node.create_publisher(Float64MultiArray, 'ping', QOS)   # not linked: DDS only
    ros.spin_until(lambda: pub.get_subscription_count() == 2 and
                   other.get_subscription_count() == 2, 10.0, 'the readers to match')
    for k in range(20):               # no reader but the linked ones: nothing goes on DDS
        send(Float64MultiArray(data=[float(k)]))
        assert len(as_msg) == len(as_raw) == k + 1       # handed over in the publisher's call
    stacks.append(len(inspect.stack()))
    other.publish(Float64MultiArray(data=[-1.0]))
    ros.spin_until(lambda: len(as_msg) == 21, 10.0, "the other publisher's message")
    ros.spin_for(0.3)
    assert link.dropped == 0 and link.published == 0   # no DDS copy came back to drop
    # a reader the link does not feed (a recorder, ros2 topic echo): DDS as well, once each
    ros.node.create_subscription(Float64MultiArray, 'ping', outside.append, QOS)
    ros.spin_until(lambda: pub.get_subscription_count() == 3, 10.0, 'the plain reader')
    for k in range(20, 40):
        send(Float64MultiArray(data=[float(k)]))
        assert len(as_msg) == k + 2
    ros.spin_until(lambda: len(outside) == 20 and link.dropped == 40, 10.0,
                   'the DDS copies')
    ros.spin_for(0.3)
    assert [m.data[0] for m in outside] == [float(k) for k in range(20, 40)]
    assert [m.data[0] for m in as_msg] == \
        [float(k) for k in range(20)] + [-1.0] + [float(k) for k in range(20, 40)]
    assert [deserialize_message(r, Float64MultiArray).data[0] for r in as_raw] == \
        [m.data[0] for m in as_msg]
    assert link.delivered == 80 and link.published == 20
    assert link.dropped == 40                             # each DDS copy to each linked reader


def test_a_forgotten_subscription_is_handed_nothing(ros, link):
    a, b = nodes(ros, 'intra_c', 'intra_d')
    got = []
    sub = intra.subscription(b, Float64MultiArray, 'ping', got.append, QOS)
    send = intra.sender(a, a.create_publisher(Float64MultiArray, 'ping', QOS))
    send(Float64MultiArray(data=[1.0]))
    intra.forget(b, sub)
    b.destroy_subscription(sub)
    send(Float64MultiArray(data=[2.0]))
    ros.spin_for(0.2)
    assert [m.data[0] for m in got] == [1.0]


def test_a_lockstep_loop_does_not_recurse_and_lets_the_executor_run_between_steps(ros, link):
    # the simulator's command callback publishes the next JointState: a loop with no end of
    # its own. It must neither recurse nor keep the executor from its timers and services
    sim, ctrl = nodes(ros, 'intra_sim', 'intra_ctrl')
    send_js = intra.sender(sim, sim.create_publisher(JointState, 'joint_states', QOS))
    send_tau = intra.sender(ctrl, ctrl.create_publisher(Float64MultiArray, 'wheel_torques', QOS))
    ticks, steps, depth = [], [], []
    ros.node.create_timer(0.005, lambda: ticks.append(len(steps)))

    def on_js(msg):
        send_tau(Float64MultiArray(data=[msg.position[0]]))

    def on_tau(msg):
        steps.append(msg.data[0])
        depth.append(len(inspect.stack()))
        if len(ticks) < 5:                       # the loop stops only once the timer has run
            send_js(JointState(name=['w'], position=[msg.data[0] + 1.0]))
    intra.subscription(ctrl, JointState, 'joint_states', on_js, QOS)
    intra.subscription(sim, Float64MultiArray, 'wheel_torques', on_tau, QOS)
    send_js(JointState(name=['w'], position=[0.0]))
    ros.spin_until(lambda: len(ticks) >= 5, 20.0, 'the timer, between the loop steps')
    assert steps == [float(k) for k in range(len(steps))]                  # once, in order
    assert len(set(ticks)) >= 3               # the loop stepped between the timer's ticks
    # no recursion: every step after the first (sent from here) at the executor's own depth
    assert max(depth[1:]) == min(depth[1:]) < 100, depth


def test_an_answer_queued_before_a_callback_raised_is_still_delivered(ros, link):
    a, b = nodes(ros, 'intra_e', 'intra_f')
    send_ping = intra.sender(a, a.create_publisher(Float64MultiArray, 'ping', QOS))
    send_pong = intra.sender(b, b.create_publisher(Float64MultiArray, 'pong', QOS))
    pongs = []

    def on_ping(msg):
        send_pong(Float64MultiArray(data=[msg.data[0] + 1.0]))   # queued: a delivery runs
        raise RuntimeError('after its answer')
    intra.subscription(b, Float64MultiArray, 'ping', on_ping, QOS)
    intra.subscription(a, Float64MultiArray, 'pong', pongs.append, QOS)
    with pytest.raises(RuntimeError, match='after its answer'):
        send_ping(Float64MultiArray(data=[1.0]))
    assert pongs == []                            # the raise cut the generation short ...
    ros.spin_until(lambda: pongs, 5.0, 'the queued answer')     # ... the executor delivers it
    assert pongs[0].data[0] == 2.0


@pytest.mark.parametrize('executor', ['single', 'events'])
def test_composed_answers_every_joint_state_once_in_the_tick(ros, executor):
    """asrc_composed, free-running: one command per JointState, answered before the next.

    This test's readers make the loop's messages go out on DDS too, so the linked readers
    take DDS copies on either executor (Jazzy's EventsExecutor cannot call a callback that
    takes a MessageInfo: a link that asked for one died on the first copy).
    """
    from diagnostic_msgs.msg import DiagnosticArray
    proc = ros.launch('asrc_ros.nodes.composed', args=('--executor', executor))
    js, torques, diags = [], [], []
    ros.node.create_subscription(JointState, 'joint_states', js.append, QOS)
    ros.node.create_subscription(Float64MultiArray, 'wheel_torques', torques.append, QOS)

    def on_diag(m):
        diags.extend(s for s in m.status if s.name == 'asrc_simulator: loop')
    ros.node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, QOS)
    ros.spin_until(lambda: len(torques) > 50 and len(diags) > 1, 15.0, 'the composed loop')
    up = {kv.key: int(kv.value) for kv in diags[-1].values}
    ros.spin_for(6.0)                  # steady state: some 300 periods, so 1 % is 3 of them
    proc.send_signal(signal.SIGINT)
    assert proc.wait(20) == 0
    ros.spin_for(0.3)
    from asrc_ros.contract import stamp_label
    stamps = [stamp_label(m.header.stamp) for m in js]
    labels = [m.layout.dim[0].label for m in torques if m.layout.dim[0].label != 'wheel']
    assert len(labels) > 100
    assert len(set(labels)) == len(labels)               # no sample answered twice (DDS copy)
    assert set(labels) <= set(stamps)
    assert all(math.isfinite(x) for m in torques for x in m.data)
    values = {kv.key: int(kv.value) - up[kv.key] for kv in diags[-1].values}
    assert values['answered_periods'] > 200
    assert values['late_periods'] <= 0.01 * values['answered_periods'], values


@pytest.mark.parametrize('args, names', [
    (['--intra-process', 'maybe'], "argument --intra-process: invalid choice: 'maybe'"),
    (['--executor', 'multi'], "argument --executor: invalid choice: 'multi'")])
def test_a_bad_process_option_is_one_line_naming_the_value(args, names):
    import subprocess
    import sys
    out = subprocess.run([sys.executable, '-m', 'asrc_ros.nodes.composed', *args],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and out.stderr.count('\n') == 1, out.stderr
    assert out.stderr.startswith(f'asrc_composed: error: {names}'), out.stderr
