"""The hsehv graph on a full ROS 2 install: ``ros2 launch hsehv_bringup hsehv.launch.py``.

rail_profile -> simulator -> analyser, the optimiser, and (record:=true) the recorder.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _config(package: str, name: str) -> str:
    return os.path.join(get_package_share_directory(package), 'config', name)


def generate_launch_description():
    time_scale = LaunchConfiguration('time_scale')
    return LaunchDescription([
        DeclareLaunchArgument('time_scale', default_value='1.0', description='simulated s per wall s'),
        DeclareLaunchArgument('record', default_value='false', description='record car/imu and car/state'),
        DeclareLaunchArgument('bag', default_value='hsehv_recording', description='bag folder of the recorder'),
        Node(package='hsehv_sim', executable='simulator', parameters=[_config('hsehv_sim', 'simulator.yaml')]),
        Node(package='hsehv_sim', executable='rail_profile',
             parameters=[_config('hsehv_sim', 'rail_profile.yaml'), {'time_scale': time_scale}]),
        Node(package='hsehv_analysis', executable='analyser', parameters=[_config('hsehv_analysis', 'analyser.yaml')]),
        Node(package='hsehv_opt', executable='optimiser', parameters=[_config('hsehv_opt', 'optimiser.yaml')]),
        Node(package='hsehv_analysis', executable='recorder', condition=IfCondition(LaunchConfiguration('record')),
             parameters=[{'topics': ['car/imu', 'car/state'], 'output': LaunchConfiguration('bag')}]),
    ])
