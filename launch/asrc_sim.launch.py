"""
Launch the simulated Pioneer 3 and the controller (full ROS 2 installs; ``ros2 launch``).

    ros2 launch asrc_ros asrc_sim.launch.py                       # ASRC1, free-running 50 Hz
    ros2 launch asrc_ros asrc_sim.launch.py config:=asmc lockstep:=true

``config`` names a parameter file in share/asrc_ros/config (asrc1, asrc2, asmc, pid), loaded
over the default plant profile pioneer3.yaml, as ``asrc_run --params-file`` does.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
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
        Node(package='asrc_ros', executable='asrc_simulator', name='asrc_simulator',
             parameters=[profile, run_file, {'lockstep': LaunchConfiguration('lockstep')}],
             output='screen'),
        Node(package='asrc_ros', executable='asrc_controller', name='asrc_controller',
             parameters=[profile, run_file, sim_time], output='screen'),
    ])
