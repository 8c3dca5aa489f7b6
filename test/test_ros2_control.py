"""
The controller on a robot that is not our own: ros2_control's topics, orders and QoS.

A ros2_control robot has a joint_state_broadcaster (every joint on ``/joint_states``, in its
order, casters included) and an effort controller (``/effort_controller/commands``, one
effort per joint in *its* ``joints`` order). ``config/ros2_control.yaml`` and two remaps pair
our controller with it; our simulator speaks that interface with the same file.
"""

import math
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from asrc_ros.nodes.common import QOS

ROOT = Path(__file__).resolve().parents[1]
FILE = ROOT / 'config' / 'ros2_control.yaml'
REMAPS = ['--ros-args', '-r', 'joint_states:=/joint_states',
          '-r', 'wheel_torques:=/effort_controller/commands']
DISCOVERY = 10.0


def _sections() -> dict:
    doc = yaml.safe_load(FILE.read_text())
    return {key.split('/')[-1]: value['ros__parameters'] for key, value in doc.items()}


def test_the_shipped_file_lists_the_left_wheel_first_and_a_caster():
    params = _sections()
    assert params['asrc_controller']['joints'] == ['left_wheel_joint', 'right_wheel_joint']
    assert params['asrc_simulator']['command_joints'] == params['asrc_controller']['joints']
    names = params['asrc_simulator']['joint_state_names']
    assert names.index('left_wheel_joint') < names.index('right_wheel_joint')
    assert {'caster_swivel_joint', 'caster_wheel_joint'} <= set(names)


def test_a_left_turn_on_the_ros2_control_topics_turns_the_robot_left(ros):
    """Extra joints, left first, the effort controller's order: +0.5 rad/s turns left."""
    params = _sections()
    ros.launch('asrc_ros.nodes.simulator', {'asrc_simulator': params['asrc_simulator']},
               REMAPS)
    ros.launch('asrc_ros.nodes.controller', {'asrc_controller': {
        **params['asrc_controller'], 'reference': 'cmd_vel'}}, REMAPS)
    states, commands, truth = [], [], []
    node = ros.node
    node.create_subscription(JointState, '/joint_states', states.append, QOS['sensor'])
    node.create_subscription(Float64MultiArray, '/effort_controller/commands', commands.append,
                             QOS['control'])
    node.create_subscription(Odometry, '/ground_truth', truth.append, QOS['history'])
    twist = node.create_publisher(TwistStamped, '/asrc_controller/cmd_vel', 10)
    ros.spin_until(lambda: commands and twist.get_subscription_count(), DISCOVERY,
                   'the loop on the ros2_control topics')
    turn = TwistStamped()
    turn.twist.linear.x, turn.twist.angular.z = 0.2, 0.5
    for _ in range(40):                         # 2 s of the command, repeated as teleop does
        twist.publish(turn)
        ros.spin_for(0.05)
    last = states[-1]
    assert list(last.name) == params['asrc_simulator']['joint_state_names']
    rate = dict(zip(last.name, last.velocity))
    # v = 0.2 m/s, omega = 0.5 rad/s: w_r = (v + omega b / 2) / r = 3.04, w_l = 1.08 rad/s
    r, b = 0.097, 0.381
    assert rate['right_wheel_joint'] == pytest.approx((0.2 + 0.5 * b / 2) / r, abs=0.3)
    assert rate['left_wheel_joint'] == pytest.approx((0.2 - 0.5 * b / 2) / r, abs=0.3)
    assert rate['caster_swivel_joint'] == rate['caster_wheel_joint'] == 0.0
    # the commands in the effort controller's order: the left wheel's first, the smaller
    left, right = zip(*[m.data for m in commands[-20:]])
    assert sum(right) > sum(left)
    # and the robot turns left (REP 103: yaw grows counter-clockwise)
    z = truth[-1].pose.pose.orientation
    yaw = 2.0 * math.atan2(z.z, z.w)
    assert truth[-1].twist.twist.angular.z == pytest.approx(0.5, abs=0.15)
    assert yaw > 0.3


def test_a_best_effort_joint_state_publisher_is_answered(ros):
    """A sensor-data (best-effort) JointState writer, with a caster, left first."""
    ctrl = ros.launch('asrc_ros.nodes.controller', {'asrc_controller':
                                                    _sections()['asrc_controller']}, REMAPS)
    node = ros.node
    pub = node.create_publisher(JointState, '/joint_states', qos_profile_sensor_data)
    commands = []
    node.create_subscription(Float64MultiArray, '/effort_controller/commands', commands.append,
                             QOS['control'])
    ros.spin_until(lambda: pub.get_subscription_count() and
                   node.count_publishers('/effort_controller/commands'), DISCOVERY,
                   'the controller')
    k = 0

    def send() -> None:
        nonlocal k
        msg = JointState(name=['caster_swivel_joint', 'left_wheel_joint', 'right_wheel_joint'],
                         position=[0.0, 0.0, 0.0], velocity=[0.0, 0.0, 0.0])
        msg.header.stamp.nanosec = 20_000_000 * k
        k += 1
        pub.publish(msg)
    deadline = 500                                # 10 s: discovery, then the reader's switch
    while len([m for m in commands if m.layout.dim[0].label != 'wheel']) < 5 and deadline:
        send()
        ros.spin_for(0.02)
        deadline -= 1
    answers = [m for m in commands if m.layout.dim[0].label != 'wheel']
    assert len(answers) >= 5, commands
    assert Path(ctrl.log_path).read_text().count(
        f'reading /joint_states best effort: its writer /{node.get_name()} is') == 1
    # at rest behind the paper's circle (right 4, left 3 rad/s): the right wheel pushes harder
    left, right = answers[-1].data
    assert right > left > 0.0


def _log(proc) -> str:
    return Path(proc.log_path).read_text()


def test_a_second_controller_of_the_same_name_gives_way_and_says_who(ros):
    ros.launch('asrc_ros.nodes.simulator', {'asrc_simulator': {}})
    first = ros.launch('asrc_ros.nodes.controller', {'asrc_controller': {}})
    commands = []
    ros.node.create_subscription(Float64MultiArray, '/wheel_torques', commands.append,
                                 QOS['control'])
    ros.spin_until(lambda: len(commands) > 10, DISCOVERY, 'the first controller commanding')
    ros.spin_for(5.5)                            # commanding for longer than MATCH_WAIT
    second = ros.launch('asrc_ros.nodes.controller', {'asrc_controller': {}})
    ros.spin_until(lambda: second.poll() is not None, 20.0, 'the second controller to stop')
    assert second.returncode == 1
    line = ('/asrc_controller already commands on /wheel_torques: refusing to command too '
            '(stop it, or run this controller in another namespace)')
    assert _log(second).count(f'asrc_controller: error: {line}') == 1, _log(second)
    ros.spin_for(1.0)
    assert first.poll() is None                  # the first goes on, and says it saw one
    text = _log(first)
    assert text.count('another publisher on /wheel_torques: /asrc_controller') <= 1, text
    n = len(commands)
    ros.spin_for(0.5)
    assert len(commands) > n
    # a second writer while it commands: said once, with its node, and it goes on
    rogue = ros.node.create_publisher(Float64MultiArray, '/wheel_torques', QOS['control'])
    said = f'another publisher on /wheel_torques: /{ros.node.get_name()}'
    for _ in range(150):
        rogue.publish(Float64MultiArray(data=[0.0, 0.0]))
        ros.spin_for(0.02)
        if said in _log(first):
            break
    ros.spin_for(1.0)
    assert _log(first).count(said) == 1, _log(first)
    assert first.poll() is None


def test_a_controller_alone_says_what_it_waits_for_and_names_a_wrong_type(ros):
    from geometry_msgs.msg import Twist
    ctrl = ros.launch('asrc_ros.nodes.controller', {'asrc_controller': {
        'reference': 'cmd_vel'}})
    plain = ros.node.create_publisher(Twist, '/asrc_controller/cmd_vel', 10)
    ros.spin_until(lambda: 'waiting for joint_states' in _log(ctrl), DISCOVERY,
                   'the waiting line')
    ros.spin_until(lambda: 'ignoring geometry_msgs/msg/Twist' in _log(ctrl), DISCOVERY,
                   'the wrong type named')
    for _ in range(20):
        plain.publish(Twist())
        ros.spin_for(0.1)
    text = _log(ctrl)
    assert text.count('waiting for joint_states on /joint_states: no publisher') == 1, text
    want = (f'ignoring geometry_msgs/msg/Twist on /asrc_controller/cmd_vel from '
            f'/{ros.node.get_name()}: this controller takes geometry_msgs/msg/TwistStamped '
            '(cmd_vel.stamped: false takes the other)')
    assert text.count(want) == 1, text
    assert text.count('WARN') == 1, text


def test_a_simulator_ending_by_itself_is_not_killed_by_a_sigint_meanwhile(ros):
    """The launch's (or a test's) SIGINT while the simulator exits at its duration: exit 0."""
    import signal
    import time
    sim = ros.launch('asrc_ros.nodes.simulator', {'asrc_simulator': {
        'wait_for_subscribers': 0, 'duration': 0.5}})
    ros.spin_until(lambda: 'duration reached' in _log(sim), 30.0, 'the duration')
    deadline = time.monotonic() + 10.0
    while sim.poll() is None and time.monotonic() < deadline:
        sim.send_signal(signal.SIGINT)
        time.sleep(0.005)
    assert sim.wait(10) == 0, _log(sim)
