"""Road, plant and controller of sus: ``ros2 launch sus sus.launch.py controller:=passive``."""

from launch.actions import DeclareLaunchArgument, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from launch import LaunchDescription


def generate_launch_description():
    road = LaunchConfiguration('road')
    controller = LaunchConfiguration('controller')
    mode = LaunchConfiguration('mode')
    duration = LaunchConfiguration('duration')
    return LaunchDescription([
        DeclareLaunchArgument('road', default_value='pitch_mode',
                              description='road profile (config/roads.yaml)'),
        DeclareLaunchArgument('controller', default_value='continuous_skyhook',
                              description='control law (config/controllers.yaml)'),
        DeclareLaunchArgument('mode', default_value='realtime',
                              choices=['realtime', 'lockstep']),
        DeclareLaunchArgument('duration', default_value='0.0',
                              description='simulated run length [s]; 0 runs until stopped'),
        Node(package='sus', executable='road', name='road',
             parameters=[{'profile': road, 'use_sim_time': True}]),
        Node(package='sus', executable='controller', name='controller',
             parameters=[{'law': controller, 'use_sim_time': True}]),
        # The plant ends the run: when it exits, so does the launch.
        Node(package='sus', executable='plant', name='plant', on_exit=Shutdown(),
             parameters=[{'mode': mode, 'owner': '/controller',
                          'duration_s': ParameterValue(duration, value_type=float)}]),
    ])
