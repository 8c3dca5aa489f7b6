"""
The topic contract of asrc_ros: every topic, service, type, unit and convention, in one place.

ROS-free: the nodes, the recorder, the player, the what-if replay and the analysis all import
it. Topic names are **relative** (resolved in the node's namespace, so ``-r __ns:=/robot1``
moves a whole robot) unless ROS itself fixes them:

- ``/clock``: the ROS time source every ``use_sim_time`` node follows;
- ``/parameter_events``: published by every node's parameter service, by ROS;
- ``/diagnostics``: where diagnostic aggregators (rqt_robot_monitor) listen.

Units are SI on the wire (REP 103): wheel torques and JointState efforts in N m, angles in
rad, rates in rad/s, poses in m. The paper's torque is a command unit: the controller's law
works in it (its gains are the paper's) and divides by ``command_units_per_nm`` at its
output; its ``~/state`` keeps the paper's units, where the analysis compares with the paper.
"""

from __future__ import annotations

from typing import Any, NamedTuple

__all__ = ['Topic', 'TOPICS', 'JOINT_STATES', 'WHEEL_TORQUES', 'DESIRED', 'STATE', 'ODOM',
           'GROUND_TRUTH', 'PAYLOAD', 'JOINT_TORQUES', 'command_topic', 'label_of', 'PATHS',
           'CMD_VEL', 'JOINT_TRAJECTORY', 'CLOCK',
           'PARAMETER_EVENTS', 'DIAGNOSTICS', 'RUN_TOPICS', 'PARAMETERS_KEY', 'WHATIF_KEY',
           'LOG_TIME_KEY',
           'CONTROLLER_NODE', 'SIMULATOR_NODE', 'stamp_ns', 'stamp_label', 'node_topic',
           'STATE_SUFFIX', 'QosSpec', 'QOS_PROFILES', 'LIFESPAN', 'ROBOT_DESCRIPTION', 'PREVIEW',
           'PREVIEW_PATHS', 'LIVE_NODE', 'LIVE_TRACKING', 'LIVE_LAW', 'LIVE_TRANSFORMS',
           'LIVE_SCENE', 'LIVE_CHANGES', 'LIVE_TOPICS']

#: node names (also the executables and the parameter files' keys)
CONTROLLER_NODE = 'asrc_controller'
SIMULATOR_NODE = 'asrc_simulator'
LIVE_NODE = 'asrc_live'


class QosSpec(NamedTuple):
    """A QoS profile as data.

    The nodes make rclpy profiles of it, the bag writers rosbags records: keep-last ``depth``,
    reliable, transient-local or volatile, a lifespan [s] (0: none). ``writer_depth`` (0: the
    same) is the publishers' history: a reliable keep-last writer drops what a slow reader
    has not acknowledged once that many newer samples are written.
    """

    depth: int
    transient_local: bool = False
    lifespan: float = 0.0
    writer_depth: int = 0
    #: a best-effort reader: it matches reliable and best-effort (sensor data) writers alike
    best_effort: bool = False


#: the recorded, non-control topics' samples live this long in the writer's history [s]: a
#: recorder whose reader the writer matched late is handed what it missed (volatile, 1 lockstep
#: start in 8 lost 27 states, measured), a reader that joins later (``ros2 topic echo
#: --once``) only samples younger than this, never old data
LIFESPAN = 1.0

#: wall seconds between two lines of a node saying what it still waits for
WAITING_SAID = 10.0

#: the QoS of the contract's topics by name: 'description' (reliable, transient-local, the newest
#: only: robot_state_publisher's robot_description), 'control' (reliable, volatile, readers depth
#: 10, writers 1000: a recorder on a loaded machine fell 58 JointStates behind a lockstep 1 kHz run
#: once, and a writer keeping 10 dropped them), 'input' (reliable, keep the newest only: after a
#: pause the controller acts on the current state, never on a backlog), 'history' (reliable,
#: transient-local, 1000 samples of :data:`LIFESPAN`), 'sensor' (best effort, the newest only,
#: which any writer matches: the controller's cmd_vel reader, and its joint_states reader once a
#: best-effort writer, a SensorDataQoS one, shows in the graph)
QOS_PROFILES: dict[str, QosSpec] = {'control': QosSpec(10, writer_depth=1000),
                                    'input': QosSpec(1),
                                    'history': QosSpec(1000, True, LIFESPAN),
                                    'sensor': QosSpec(1, best_effort=True),
                                    'description': QosSpec(1, True)}


class Topic(NamedTuple):
    """A topic of the contract: its name (as the publishing node declares it), type, QoS."""

    name: str
    type: str
    #: a key of :data:`QOS_PROFILES`
    qos: str
    doc: str


JOINT_STATES = Topic('joint_states', 'sensor_msgs/msg/JointState', 'control',
                     'simulator: encoder angles [rad], rates [rad/s], applied torques [N m]')
WHEEL_TORQUES = Topic('wheel_torques', 'std_msgs/msg/Float64MultiArray', 'control',
                      'controller: one torque per wheel [N m] (joints order: [tau_r, tau_l] '
                      'for the robot); layout.dim[0].label names the '
                      'JointState stamp it answers ("wheel <sec>.<nanosec>", "wheel" alone '
                      'for a zero of the watchdog or while not commanding)')
JOINT_TORQUES = Topic('joint_torques', 'std_msgs/msg/Float64MultiArray', 'control',
                      "controller: one torque per joint [N m] of a plant that is no mobile "
                      'base (the arm); its label "joint <sec>.<nanosec>", "joint" alone')
DESIRED = Topic('desired_joint_states', 'sensor_msgs/msg/JointState', 'history',
                "controller: the reference q^d [rad], q_dot^d [rad/s] per joint")
STATE = Topic('~/state', 'sensor_msgs/msg/JointState', 'history',
              "controller: every signal of a sample by name (position); the law's units")
ODOM = Topic('odom', 'nav_msgs/msg/Odometry', 'history',
             'simulator: encoder odometry through eq. (S)')
GROUND_TRUTH = Topic('ground_truth', 'nav_msgs/msg/Odometry', 'history',
                     'simulator: the true pose, slip included')
PAYLOAD = Topic('~/payload', 'sensor_msgs/msg/JointState', 'control',
                'simulator: payload_on, payload_mass [kg], payload_x [m] (NaN: at the tip)')
PATHS = tuple(Topic(f'path/{n}', 'nav_msgs/msg/Path', 'control', f'simulator: {n} path, 1 Hz')
              for n in ('odom', 'ground_truth', 'desired'))
CMD_VEL = Topic('~/cmd_vel', 'geometry_msgs/msg/TwistStamped', 'input',
                'controller (reference: cmd_vel): base velocity [m/s, rad/s]; '
                'geometry_msgs/msg/Twist with cmd_vel.stamped: false')
JOINT_TRAJECTORY = Topic('~/joint_trajectory', 'trajectory_msgs/msg/JointTrajectory', 'input',
                         'controller (reference: joint_trajectory): joint angle references')
CLOCK = Topic('/clock', 'rosgraph_msgs/msg/Clock', 'control',
              'simulator (publish_clock): simulated time')
PARAMETER_EVENTS = Topic('/parameter_events', 'rcl_interfaces/msg/ParameterEvent', 'control',
                         'every node: parameter changes')
DIAGNOSTICS = Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', 'control',
                    "recorder: messages written per topic; simulator: the loop's timeliness; "
                    'controller: the running figures over its window (1 Hz)')
ROBOT_DESCRIPTION = Topic('robot_description', 'std_msgs/msg/String', 'description',
                          "simulator: the robot as URDF, from the plant's parameters (as its "
                          'MJCF); what a 3D panel draws')
#: the controller's preview service (rcl_interfaces/srv/SetParameters): a closed-loop
#: prediction of candidate values against the current ones, nothing set
PREVIEW = '~/preview'
PREVIEW_PATHS = tuple(Topic(f'~/preview/{n}', 'nav_msgs/msg/Path', 'history',
                            f'controller: the path predicted by the last preview with the {n} '
                            'values (a mobile base: its reference point in odom; an arm: its '
                            'tip)') for n in ('current', 'candidate'))

# The live view's derived channels: computed from the topics above by asrc_live (its Foxglove
# WebSocket server) and by asrc_recorder (into the bag), never on DDS. Their types are this
# package's ros2msg schemas (asrc_ros.live) and Foxglove's (foxglove_msgs), CDR-encoded.
LIVE_TRACKING = Topic('live/tracking', 'asrc_ros/msg/Tracking', 'control',
                      'derived: e, e_dot [rad, rad/s], tau [N m] by joint label, ||e||, '
                      '||tau||, E_p (a mobile base), the running RMS over the window, '
                      'saturations, projections, switching rate')
LIVE_LAW = Topic('live/law', 'asrc_ros/msg/LawSignals', 'control',
                 "derived: the law's signals by name (theta_hat_i, gamma, rho_hat, K, branch)")
LIVE_TRANSFORMS = Topic('live/transforms', 'foxglove_msgs/msg/FrameTransforms', 'control',
                        "derived: the robot's and the desired frames (the URDF's links)")
LIVE_SCENE = Topic('live/scene', 'foxglove_msgs/msg/SceneUpdate', 'control',
                   'derived: paths (driven, desired, ground truth), payload, arm links')
LIVE_CHANGES = Topic('live/parameter_changes', 'asrc_ros/msg/ParameterChange', 'control',
                     'derived: every parameter change (node, name, old, new, who)')
LIVE_TOPICS = (LIVE_TRACKING, LIVE_LAW, LIVE_TRANSFORMS, LIVE_SCENE, LIVE_CHANGES)

TOPICS: tuple[Topic, ...] = (JOINT_STATES, WHEEL_TORQUES, JOINT_TORQUES, DESIRED, STATE, ODOM,
                             GROUND_TRUTH,
                             PAYLOAD, *PATHS, CMD_VEL, JOINT_TRAJECTORY, CLOCK,
                             PARAMETER_EVENTS, DIAGNOSTICS, ROBOT_DESCRIPTION, *PREVIEW_PATHS)

#: the suffix of the controller's state topic (``<namespace>/<controller node>/state``)
STATE_SUFFIX = '/state'


def node_topic(node: str, topic: Topic) -> str:
    """Return the name of ``topic`` seen from the namespace: ``~/x`` of ``node`` is ``node/x``."""
    return f'{node}/{topic.name[2:]}' if topic.name.startswith('~/') else topic.name


#: the topics of a run as a recorder in the robot's namespace names them, with their types
RUN_TOPICS: dict[str, str] = {
    node_topic(node, t): t.type for node, t in (
        (SIMULATOR_NODE, JOINT_STATES), (CONTROLLER_NODE, WHEEL_TORQUES),
        (CONTROLLER_NODE, JOINT_TORQUES),
        (CONTROLLER_NODE, STATE), (CONTROLLER_NODE, DESIRED), (SIMULATOR_NODE, ODOM),
        (SIMULATOR_NODE, GROUND_TRUTH), (SIMULATOR_NODE, PAYLOAD),
        (CONTROLLER_NODE, PARAMETER_EVENTS), (SIMULATOR_NODE, ROBOT_DESCRIPTION))}

#: metadata.yaml custom_data keys: the recorded nodes' parameters, a what-if's provenance, the
#: clock of the log times (``receipt``: the recorder's wall clock; ``sim``: the run's simulated
#: time, the newest stamp received)
PARAMETERS_KEY = 'asrc_ros.parameters'
WHATIF_KEY = 'asrc_ros.whatif'
LOG_TIME_KEY = 'asrc_ros.log_time'


def stamp_ns(stamp: Any) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def command_topic(wheels: bool) -> Topic:
    """Return the command topic: a mobile base's wheels', or a manipulator's joints'."""
    return WHEEL_TORQUES if wheels else JOINT_TORQUES


def label_of(topic: Topic) -> str:
    """Return the command label's word on ``topic``: ``wheel`` or ``joint``."""
    return topic.name.split('_')[0]


def stamp_label(stamp: Any, word: str = 'wheel') -> str:
    """Return the layout label of a command answering the sample stamped ``stamp``."""
    return f'{word} {stamp.sec}.{stamp.nanosec:09d}'
