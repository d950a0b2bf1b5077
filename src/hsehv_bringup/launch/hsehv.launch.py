"""The hsehv graph on a full ROS 2 install: ``ros2 launch hsehv_bringup hsehv.launch.py``.

simulator, analyser, optimiser, (record:=true) the recorder, (controller:=lqr etc.) the
guide_controller with the simulator active, and rail_profile, whose first trip waits until the
analyser, the recorder and the guide controller subscribe. Arguments: ``ros2 launch hsehv_bringup
hsehv.launch.py --show-args``; what they turn into is :func:`hsehv_bringup.launch_plan.plan`.
Ctrl-C stops every node cleanly (exit code 0, no traceback).
"""

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from hsehv_bringup.launch_plan import ARGUMENTS, plan
from launch import LaunchDescription


def _nodes(context):
    args = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    default_car = f'{get_package_share_directory("hsehv_sim")}/config/simulator.yaml'
    return [
        Node(package=spec.package, executable=spec.executable, parameters=spec.parameters, output='screen')
        for spec in plan(args, default_car=default_car)
    ]


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument(name, default_value=default, description=text)
            for name, default, text in ARGUMENTS
        ]
        + [OpaqueFunction(function=_nodes)]
    )
