"""The jammer vehicle's graph on a ROS 2 Jazzy install: ros2 launch isac_bringup jammer_uav.launch.py

A friendly jammer UAV (jammer.enabled, docs/jammer.md) is a vehicle of its own: its onboard
jammer_node in namespace:=uav2 (jammer.namespace), fed over the link topics by the ISAC vehicle's
planner in isac_namespace:=uav1 (jammer.isac_namespace), on that vehicle's clock (/uav1/clock)
when sim:=true. Start it beside `ros2 launch isac_bringup isac_uav.launch.py namespace:=uav1
jammer:=true`, which includes this file (jammer_vehicle:=false there leaves it to another host).

Arguments: params:=FILE (a ROS parameter file; default: the shipped config/*.yaml), namespace,
isac_namespace, sim (true: follow the simulator's clock), respawn. jammer_node is a managed node
that configures and activates itself (its `autostart: 1`), so that a node respawned by launch comes
back active, as the ISAC vehicle's nodes do.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import LifecycleNode

RESPAWN_DELAY_S = 1.0  # as isac_uav.launch.py's and run's --respawn-delay-s default


def generate_launch_description():
    common = get_package_share_directory('isac_common')
    planner = get_package_share_directory('isac_planner')
    default_params = [
        os.path.join(common, 'config', 'system.yaml'),
        os.path.join(common, 'config', 'inbox.yaml'),
        os.path.join(planner, 'config', 'jammer.yaml'),
    ]
    namespace = LaunchConfiguration('namespace')
    isac_namespace = LaunchConfiguration('isac_namespace')
    # The one world's clock is the ISAC vehicle's (its simulator's), as run remaps it.
    clock = PythonExpression(["'/' + '", isac_namespace, "'.strip('/') + '/clock'"])
    use_sim_time = PythonExpression(["'", LaunchConfiguration('sim'), "'.lower() == 'true'"])
    return LaunchDescription(
        [
            DeclareLaunchArgument('params', default_value=os.path.join(common, 'config', 'system.yaml')),
            DeclareLaunchArgument('namespace', default_value='uav2', description="the jammer vehicle's namespace"),
            DeclareLaunchArgument(
                'isac_namespace', default_value='uav1', description="the ISAC vehicle's namespace, whose plan it takes"
            ),
            DeclareLaunchArgument('sim', default_value='true'),
            DeclareLaunchArgument('respawn', default_value='true', description='restart jammer_node if it dies'),
            LifecycleNode(
                package='isac_planner',
                executable='jammer_node',
                name='jammer_node',
                namespace=namespace,
                output='screen',
                remappings=[('/clock', clock)],
                parameters=default_params
                + [LaunchConfiguration('params')]
                + [
                    {
                        'enabled': 1,
                        'namespace': namespace,
                        'isac_namespace': isac_namespace,
                        'use_sim_time': use_sim_time,
                        'autostart': 1,
                    }
                ],
                respawn=PythonExpression(["'", LaunchConfiguration('respawn'), "'.lower() == 'true'"]),
                respawn_delay=RESPAWN_DELAY_S,
            ),
        ]
    )
