"""
Launch the simulated Pioneer 3 and the controller (full ROS 2 installs; ``ros2 launch``).

    ros2 launch asrc_ros asrc_sim.launch.py                       # ASRC1, free-running 50 Hz
    ros2 launch asrc_ros asrc_sim.launch.py config:=asmc lockstep:=true
    ros2 launch asrc_ros asrc_sim.launch.py record:=true bag:=bags/my_run   # + asrc_recorder

``config`` names a parameter file in share/asrc_ros/config (asrc1, asrc2, asmc, pid), loaded
over the default plant profile pioneer3.yaml, as ``asrc_run --params-file`` does. With
``record:=true`` an ``asrc_recorder`` writes the run's topics to ``bag`` (empty:
``bags/run-<time>``); Ctrl-C finalizes it.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    share = FindPackageShare('asrc_ros')
    profile = PathJoinSubstitution([share, 'config', 'pioneer3.yaml'])
    run_file = PathJoinSubstitution([share, 'config', [LaunchConfiguration('config'), '.yaml']])
    sim_time = {'use_sim_time': LaunchConfiguration('use_sim_time')}
    return LaunchDescription([
        DeclareLaunchArgument('config', default_value='asrc1',
                              description='asrc1 | asrc2 | asmc | pid (share/asrc_ros/config)'),
        DeclareLaunchArgument('lockstep', default_value='false',
                              description='advance the plant only when each command arrived'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='nodes follow /clock (published in lockstep)'),
        DeclareLaunchArgument('record', default_value='false',
                              description='record the run with asrc_recorder (MCAP bag)'),
        DeclareLaunchArgument('bag', default_value='',
                              description='bag directory to create; empty: bags/run-<time>'),
        Node(package='asrc_ros', executable='asrc_simulator', name='asrc_simulator',
             parameters=[profile, run_file, {'lockstep': LaunchConfiguration('lockstep')}],
             output='screen'),
        Node(package='asrc_ros', executable='asrc_controller', name='asrc_controller',
             parameters=[profile, run_file, sim_time], output='screen'),
        Node(package='asrc_ros', executable='asrc_recorder', name='asrc_recorder',
             parameters=[{'bag': LaunchConfiguration('bag'), 'compression': 'zstd'}],
             condition=IfCondition(LaunchConfiguration('record')), output='screen'),
    ])
