"""
Launch a simulated plant and the controller, optionally recorded and watched (``ros2 launch``).

    ros2 launch asrc_ros asrc_sim.launch.py                       # ASRC1, free-running 50 Hz
    ros2 launch asrc_ros asrc_sim.launch.py config:=asmc lockstep:=true
    ros2 launch asrc_ros asrc_sim.launch.py plant:=pioneer3_mujoco config:=asmc  # on MuJoCo
    ros2 launch asrc_ros asrc_sim.launch.py record:=true bag:=bags/my_run   # + asrc_recorder
    ros2 launch asrc_ros asrc_sim.launch.py live:=true             # + asrc_live, port 8765
    ros2 launch asrc_ros asrc_sim.launch.py namespace:=robot1     # one robot of several
    ros2 launch asrc_ros asrc_sim.launch.py config:=arm2           # the two-link arm, 1 kHz
    ros2 launch asrc_ros asrc_sim.launch.py plant:=arm2_mujoco config:=arm2_asmc
    ros2 launch asrc_ros asrc_sim.launch.py composed:=true         # both nodes in one process
    ros2 launch asrc_ros asrc_sim.launch.py ros2_control:=true     # the ros2_control topics

``plant`` is a kind of the plant registry (``asrc_ros.core.plants.base.PLANTS``), simulated with
its profile ``config/<plant>.yaml``; by default the plant ``config`` names (``plant`` in its
``asrc_simulator`` section), else the registry's default. ``config`` is the law: a parameter
file in share/asrc_ros/config (``--show-args`` lists them by the law of
``asrc_ros.core.laws.base.LAWS`` they run) or a path to one, loaded over the profile as
``asrc_run --params-file`` does (the shipped files are keyed ``/**/node``, so they apply under
any namespace). An unknown plant or a missing file is one error line with the choices, and so
is a law whose joints are not the plant's (the controller would wait for them); what else a
node refuses, it says in its own line. With ``record:=true`` an
``asrc_recorder`` in the same namespace writes the run's topics to ``bag`` (empty:
``bags/<namespace or run>-<time>``) and the simulator waits for it before its first step;
Ctrl-C finalizes the bag. ``live:=true`` starts ``asrc_live`` (the live view's Foxglove
WebSocket server on ``live_host``:``live_port``) in the same namespace, and the simulator waits
for its ``joint_states`` reader as well. ``use_sim_time:=true`` makes the simulator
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
from pathlib import Path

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


def _share() -> Path:
    """Return share/asrc_ros (this checkout's root, for a launch file read from it)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('asrc_ros'))
    except Exception:  # noqa: BLE001 - PackageNotFoundError, or no ament index at all
        return Path(__file__).resolve().parents[1]


def _section(path: Path, node: str) -> dict:
    """Return the ``ros__parameters`` of ``node`` in a parameter file ({} if none).

    A file that is no YAML has none here: the nodes say what is wrong with it.
    """
    try:
        with open(path) as fh:
            doc = yaml.safe_load(fh) or {}
    except (OSError, yaml.YAMLError):
        return {}
    for key, section in doc.items() if isinstance(doc, dict) else ():
        if str(key).rsplit('/', 1)[-1] == node and isinstance(section, dict):
            return section.get('ros__parameters') or {}
    return {}


def _law_files() -> dict[str, list[str]]:
    """Return the shipped parameter files by the law (a kind of LAWS) each sets."""
    from asrc_ros.core.laws.base import LAWS
    files: dict[str, list[str]] = {kind: [] for kind in LAWS}
    for path in sorted((_share() / 'config').glob('*.yaml')):
        law = _section(path, 'asrc_controller').get('controller')
        if law in files:
            files[law].append(path.stem)
    return files


def _config_doc() -> str:
    laws = '; '.join(f"{law}: {' | '.join(names) or '(no file)'}"
                     for law, names in _law_files().items())
    return (f'the law: a parameter file in share/asrc_ros/config, by law ({laws}), or a path '
            "to a .yaml; loaded over the plant's profile")


def _plant_doc() -> str:
    from asrc_ros.core.plants.base import DEFAULT_PLANT, PLANTS
    return (f"the plant: {' | '.join(PLANTS)}, with its profile config/<plant>.yaml; empty: "
            f'the plant the config file names, else {DEFAULT_PLANT}')


ARGUMENTS = (
    ('config', 'asrc1', _config_doc()),
    ('plant', '', _plant_doc()),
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
    ('live', 'false', "true: the live view, asrc_live (a Foxglove WebSocket server of the "
                      "robot's topics)"),
    ('live_host', '127.0.0.1', "the live view's address to listen on"),
    ('live_port', '8765', "the live view's port"),
)

#: a ros2_control robot's topics, as remaps of both nodes' (ros2_control:=true)
ROS2_CONTROL_REMAPS = [('joint_states', '/joint_states'),
                       ('wheel_torques', '/effort_controller/commands')]


def _flag(context, name: str) -> bool:
    value = LaunchConfiguration(name).perform(context).strip().lower()
    if value not in ('true', 'false'):
        raise RuntimeError(f"{name}:={value}: must be true or false")
    return value == 'true'


def _config(context, share: str) -> str:
    """Return the path of the ``config`` file, or raise naming it and the shipped ones."""
    given = LaunchConfiguration('config').perform(context)
    config = given
    if os.sep not in config and not config.endswith(('.yaml', '.yml')):
        config = os.path.join(share, 'config', f'{config}.yaml')
    if not os.path.isfile(config):
        shipped = ' | '.join(sorted(n for names in _law_files().values() for n in names))
        where = '' if config == given else f' ({config})'
        raise RuntimeError(f'config:={given}: no such parameter file{where}; one of {shipped} '
                           'or a path to a .yaml')
    return config


def _plant(context, config: str) -> str:
    """Return the ``plant`` (default: the config file's, else the registry's default)."""
    from asrc_ros.core.plants.base import DEFAULT_PLANT, PLANTS
    plant = LaunchConfiguration('plant').perform(context).strip()
    if not plant:
        plant = str(_section(Path(config), 'asrc_simulator').get('plant', DEFAULT_PLANT))
    if plant not in PLANTS:
        raise RuntimeError(f"plant:={plant}: not a plant; one of {' | '.join(PLANTS)}")
    return plant


def _check_joints(files: list[str], plant: str, given: str) -> None:
    """Raise if the controller's joints are not the plant's: the nodes would only warn."""
    from asrc_ros.core.config.files import load_params
    from asrc_ros.core.params.errors import AsrcError
    from asrc_ros.core.plants.base import plant_params
    try:
        params = load_params(files)
        joints = list(params['asrc_controller']['joints'])
        want = list(plant_params({**params['asrc_simulator'], 'plant': plant}).joints)
    except AsrcError:
        return                  # what the core refuses, each node says in its own line
    if sorted(joints) != sorted(want):
        raise RuntimeError(f"config:={given}: joints = {joints}: must be the {plant} plant's "
                           f'joints {want}, in any order')


def _port(context) -> int:
    value = LaunchConfiguration('live_port').perform(context).strip()
    if not value.isdigit() or not 1 <= int(value) <= 65535:
        raise RuntimeError(f'live_port:={value}: must be a port number, 1 to 65535')
    return int(value)


def _nodes(context):
    share = FindPackageShare('asrc_ros').perform(context)
    config = _config(context, share)
    plant = _plant(context, config)
    profile = os.path.join(share, 'config', f'{plant}.yaml')
    namespace = LaunchConfiguration('namespace').perform(context).strip('/')
    record = _flag(context, 'record')
    live = _flag(context, 'live')
    sim_time = _flag(context, 'use_sim_time')
    try:
        duration = float(LaunchConfiguration('duration').perform(context))
    except ValueError:
        raise RuntimeError('duration: must be a number of seconds') from None
    # the simulator waits for the controller's joint_states reader, the recorder's, the live
    # view's; the plant named here wins over a plant the config file sets
    sim = {'plant': plant, 'lockstep': _flag(context, 'lockstep'), 'publish_clock': sim_time,
           'duration': duration, 'wait_for_subscribers': 1 + record + live}
    ctrl = {'use_sim_time': sim_time}
    files = [f for f in (profile, config) if os.path.isfile(f)]
    if len(files) == 2 and os.path.samefile(*files):
        files = [config]
    remaps = []
    if _flag(context, 'ros2_control'):
        files.append(os.path.join(share, 'config', 'ros2_control.yaml'))
        remaps = ROS2_CONTROL_REMAPS
    _check_joints(files, plant, LaunchConfiguration('config').perform(context))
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
    if live:
        nodes.append(Node(package='asrc_ros', executable='asrc_live', name='asrc_live',
                          namespace=namespace, parameters=[{
                              'host': LaunchConfiguration('live_host').perform(context),
                              'port': _port(context), 'use_sim_time': sim_time}],
                          remappings=remaps, output='screen'))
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
