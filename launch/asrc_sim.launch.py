"""
Launch a simulated plant and the controller, optionally recorded (``ros2 launch``).

    ros2 launch asrc_ros asrc_sim.launch.py                       # ASRC1, free-running 50 Hz
    ros2 launch asrc_ros asrc_sim.launch.py config:=asmc lockstep:=true
    ros2 launch asrc_ros asrc_sim.launch.py record:=true bag:=bags/my_run   # + asrc_recorder
    ros2 launch asrc_ros asrc_sim.launch.py namespace:=robot1     # one robot of several
    ros2 launch asrc_ros asrc_sim.launch.py config:=arm2           # the two-link arm, 1 kHz
    ros2 launch asrc_ros asrc_sim.launch.py composed:=true         # both nodes in one process
    ros2 launch asrc_ros asrc_sim.launch.py ros2_control:=true     # the ros2_control topics

``config`` names a parameter file in share/asrc_ros/config (asrc1, asrc2, asmc, pid, arm2,
arm2_asmc) or is a path to one, loaded over the default plant profile pioneer3.yaml (a file
that sets ``plant: arm2`` simulates the arm instead), as ``asrc_run
--params-file`` does (the shipped files are keyed ``/**/node``, so they apply under any
namespace). With ``record:=true`` an ``asrc_recorder`` in the same namespace writes the run's
topics to ``bag`` (empty: ``bags/<namespace or run>-<time>``) and the simulator waits for it
before its first step; Ctrl-C finalizes the bag. ``use_sim_time:=true`` makes the simulator
publish /clock (one simulator per domain) and the controller follow it. ``composed:=true``
runs the simulator and the controller in one process on one EventsExecutor
(``asrc_composed``): the same nodes, topics and parameters, a shorter round trip (for loops
of hundreds of Hz and more). ``ros2_control:=true`` loads ``config/ros2_control.yaml`` and
remaps both nodes to a ros2_control robot's topics: the simulator then speaks as a
``joint_state_broadcaster`` (every joint on ``/joint_states``, a caster's too, left first) and
an ``effort_controllers/JointGroupEffortController`` (``/effort_controller/commands``, in its
``joints`` order) would, and the controller drives it as it would drive such a robot.

The launch ends when the simulator has simulated ``duration`` (exit code 0), or as soon as a
node exits with an error (exit code 1, after the node's own error line); Ctrl-C stops every
node cleanly.

Works with Jazzy's launch 3.4.3 (no nested substitution lists: the paths are resolved in an
OpaqueFunction) and later releases.
"""

import atexit
import os
import tempfile
import time

import yaml

# its import sets up DDS for this process and the nodes it starts: on loopback alone under
# ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, the package's default (asrc_ros/dds.py)
import asrc_ros  # noqa: F401
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

ARGUMENTS = (
    ('config', 'asrc1', 'parameter file: asrc1 | asrc2 | asmc | pid (the Pioneer 3), arm2 | '
                        'arm2_asmc (the two-link arm) in share/asrc_ros/config, or a path to '
                        'a .yaml'),
    ('namespace', '', 'namespace of the robot (its nodes and topics), e.g. robot1'),
    ('lockstep', 'false', 'true: advance the plant only when each command arrived '
                          '(deterministic, as fast as the nodes allow)'),
    ('duration', '0.0', 'simulated seconds after which the simulator stops; 0: until Ctrl-C'),
    ('use_sim_time', 'false', 'true: the simulator publishes /clock, the controller follows it'),
    ('record', 'false', 'true: record the run with asrc_recorder (an MCAP bag)'),
    ('bag', '', 'bag directory to create; empty: bags/<namespace or run>-<time>'),
    ('composed', 'false', 'true: the simulator and the controller in one process '
                          '(asrc_composed, one EventsExecutor)'),
    ('ros2_control', 'false', "true: the ros2_control robot's topics, /joint_states and "
                              '/effort_controller/commands (config/ros2_control.yaml)'),
)

#: a ros2_control robot's topics, as remaps of both nodes' (ros2_control:=true)
ROS2_CONTROL_REMAPS = [('joint_states', '/joint_states'),
                       ('wheel_torques', '/effort_controller/commands')]


def _flag(context, name: str) -> bool:
    value = LaunchConfiguration(name).perform(context).strip().lower()
    if value not in ('true', 'false'):
        raise RuntimeError(f"{name}:={value}: must be true or false")
    return value == 'true'


def _nodes(context):
    share = FindPackageShare('asrc_ros').perform(context)
    config = LaunchConfiguration('config').perform(context)
    if os.sep not in config and not config.endswith(('.yaml', '.yml')):
        config = os.path.join(share, 'config', f'{config}.yaml')
    if not os.path.isfile(config):
        raise RuntimeError(f'config:={config}: no such parameter file')
    from asrc_ros.core.plants import DEFAULT_PLANT    # its import takes 0.2 s: when used
    profile = os.path.join(share, 'config', f'{DEFAULT_PLANT}.yaml')
    namespace = LaunchConfiguration('namespace').perform(context).strip('/')
    record = _flag(context, 'record')
    sim_time = _flag(context, 'use_sim_time')
    try:
        duration = float(LaunchConfiguration('duration').perform(context))
    except ValueError:
        raise RuntimeError('duration: must be a number of seconds') from None
    sim = {'lockstep': _flag(context, 'lockstep'), 'publish_clock': sim_time,
           'duration': duration, 'wait_for_subscribers': 2 if record else 1}
    ctrl = {'use_sim_time': sim_time}
    files = [profile, config]
    remaps = []
    if _flag(context, 'ros2_control'):
        files.append(os.path.join(share, 'config', 'ros2_control.yaml'))
        remaps = ROS2_CONTROL_REMAPS
    if _flag(context, 'composed'):
        # one process: each node's own values in its section of a parameter file
        fd, own = tempfile.mkstemp(prefix='asrc_composed_', suffix='.yaml')
        with os.fdopen(fd, 'w') as fh:
            yaml.safe_dump({'/**/asrc_simulator': {'ros__parameters': sim},
                            '/**/asrc_controller': {'ros__parameters': ctrl}}, fh)
        atexit.register(lambda: os.path.exists(own) and os.unlink(own))   # when launch ends
        nodes = [Node(package='asrc_ros', executable='asrc_composed', namespace=namespace,
                      arguments=['--executor', 'events'], parameters=[*files, own],
                      remappings=remaps, output='screen')]
    else:
        nodes = [
            Node(package='asrc_ros', executable='asrc_simulator', name='asrc_simulator',
                 namespace=namespace, parameters=[*files, sim], remappings=remaps,
                 output='screen'),
            Node(package='asrc_ros', executable='asrc_controller', name='asrc_controller',
                 namespace=namespace, parameters=[*files, ctrl], remappings=remaps,
                 output='screen'),
        ]
    if record:
        bag = LaunchConfiguration('bag').perform(context) or \
            f'bags/{namespace.replace("/", "_") or "run"}-{time.strftime("%Y%m%d-%H%M%S")}'
        nodes.append(Node(package='asrc_ros', executable='asrc_recorder', name='asrc_recorder',
                          namespace=namespace,
                          parameters=[{'bag': bag, 'compression': 'zstd'}], remappings=remaps,
                          output='screen'))
    # the simulator (or the composed process) ending by itself ends the launch; a node that
    # fails ends it with an error
    return nodes + [RegisterEventHandler(OnProcessExit(target_action=node, on_exit=_on_exit))
                    for node in nodes]


def _on_exit(event, context):
    if context.is_shutdown:
        return None                             # Ctrl-C or another node's end: expected
    name = event.action.name
    if event.returncode != 0:
        # an exception ends the launch with exit code 1 (the node said why just before)
        raise RuntimeError(f'{name} exited with code {event.returncode}')
    if 'asrc_simulator' in name or 'asrc_composed' in name:
        return [EmitEvent(event=Shutdown(reason=f'{name} finished'))]
    return None


def generate_launch_description():
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=doc)
          for name, default, doc in ARGUMENTS),
        OpaqueFunction(function=_nodes),
    ])
