"""The isac-uav graph on a ROS 2 Jazzy install: ros2 launch isac_bringup isac_uav.launch.py

Arguments: scenario:=FILE (default: the paper default shipped with isac_sim), params:=FILE (a ROS
parameter file for every node; default: the shipped config/*.yaml defaults), record:=true (also
record every topic with rosbag2's MCAP storage: ros2 bag record -s mcap), sim:=false (run only
the onboard nodes, e.g. against MAVROS: remap isac/uav/waypoint to /mavros/setpoint_position/local
and feed isac/uav/pose from /mavros/local_position/pose), namespace:=uav1 (the whole graph under
/uav1, as `run --namespace uav1`; the simulator's clock goes there too, so that two simulated
UAVs on one domain keep two times), jammer:=true (a friendly jammer UAV, docs/jammer.md: the
planner plans both UAVs and shares its plan, and the jammer vehicle's jammer_uav.launch.py is
included, its node in jammer_namespace:=uav2, unless jammer_vehicle:=false leaves it to another
host; the scenario must have `jammer: {enabled: 1}` too, as the shipped scenarios/jammer.yaml, and
namespace:= must be the scenario's jammer.isac_namespace, uav1).

The onboard nodes are managed (lifecycle) nodes that configure and activate themselves as they
start (their own `autostart: 1` parameter), so that a node respawned by launch comes back active
too: launch_ros's `LifecycleNode(autostart=True)` drives the transitions once, when the action
first runs, and launch's respawn restarts only the process (a respawned tracker stayed
unconfigured). `ros2 lifecycle set /uav1/planner_node deactivate` and `activate` pause and resume
one by hand. Needs launch 3.4 and launch_ros 0.26 (ROS 2 Jazzy) or newer; nothing of 0.26.7.

The onboard nodes are respawned by launch when they die (respawn:=true, after RESPAWN_DELAY_S = 1 s,
as `run` does for the pip install), and follow the simulator's /clock when sim:=true, so that a
restarted node catches up from its inputs' history without acting on past slots. Their own
failsafes (the planner holds and reports ERROR on /diagnostics when Bob's prediction goes stale)
need no supervisor.

Needs the launch and launch_ros packages of a ROS install (or, for the pip install, the real ones
put into the venv by `make ros2-tools`); `run` (isac_bringup/run.py) is the same graph without
them, with a recorder, a summary and a supervisor that also restarts a stalled node.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    ExecuteProcess,
    GroupAction,
    IncludeLaunchDescription,
    SetEnvironmentVariable,
)
from launch.conditions import IfCondition
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import EnvironmentVariable, LaunchConfiguration, PythonExpression
from launch_ros.actions import LifecycleNode, Node

RESPAWN_DELAY_S = 1.0  # as run's --respawn-delay-s default


def generate_launch_description():
    share = {
        p: get_package_share_directory(p)
        for p in ('isac_common', 'isac_sensing', 'isac_tracker', 'isac_planner', 'isac_sim')
    }
    default_params = [
        os.path.join(share['isac_common'], 'config', 'system.yaml'),
        os.path.join(share['isac_common'], 'config', 'inbox.yaml'),
        os.path.join(share['isac_common'], 'config', 'eve.yaml'),
        os.path.join(share['isac_sensing'], 'config', 'sensing.yaml'),
        os.path.join(share['isac_tracker'], 'config', 'tracker.yaml'),
        os.path.join(share['isac_planner'], 'config', 'planner.yaml'),
    ]
    scenario = LaunchConfiguration('scenario')
    params = LaunchConfiguration('params')
    extra = [params]

    use_sim_time = PythonExpression(["'", LaunchConfiguration('sim'), "'.lower() == 'true'"])
    namespace = LaunchConfiguration('namespace')
    # /clock into the namespace when there is one (every simulated UAV has its own time), as run does.
    clock = PythonExpression(
        ["'/' + '", namespace, "'.strip('/') + '/clock' if '", namespace, "'.strip('/') else '/clock'"]
    )
    remappings = [('/clock', clock)]
    jammer = PythonExpression(["'", LaunchConfiguration('jammer'), "'.lower() == 'true'"])
    jammer_namespace = LaunchConfiguration('jammer_namespace')
    # With a jammer the planner plans both UAVs (its jammer_ group, isac_planner/config/jammer.yaml).
    planner_jammer = {
        'jammer_enabled': PythonExpression(['1 if ', jammer, ' else 0']),
        'jammer_namespace': jammer_namespace,
        # The ISAC vehicle's namespace is this graph's. Without a jammer the group is unused (its
        # default kept, which its checks accept); with one, a graph without a namespace is refused
        # by the planner by name (each vehicle needs one).
        'jammer_isac_namespace': PythonExpression(["'", namespace, "' or ('/' if ", jammer, " else 'uav1')"]),
    }

    def onboard(package, executable, more=None):
        return LifecycleNode(
            package=package,
            executable=executable,
            name=executable,
            namespace=namespace,
            output='screen',
            remappings=remappings,
            parameters=default_params + extra + [{'use_sim_time': use_sim_time, 'autostart': 1, **(more or {})}],
            respawn=PythonExpression(["'", LaunchConfiguration('respawn'), "'.lower() == 'true'"]),
            respawn_delay=RESPAWN_DELAY_S,
        )

    return LaunchDescription(
        [
            # One BLAS thread a node (unless the user says otherwise), as scripts/isac-env sets it:
            # each node is a process of its own, and BLAS threads only contend for the cores.
            SetEnvironmentVariable(
                'OPENBLAS_NUM_THREADS', EnvironmentVariable('OPENBLAS_NUM_THREADS', default_value='1')
            ),
            DeclareLaunchArgument(
                'scenario', default_value=os.path.join(share['isac_sim'], 'scenarios', 'paper_default.yaml')
            ),
            DeclareLaunchArgument('params', default_value=os.path.join(share['isac_common'], 'config', 'system.yaml')),
            DeclareLaunchArgument('record', default_value='false'),
            DeclareLaunchArgument('sim', default_value='true'),
            DeclareLaunchArgument('respawn', default_value='true', description='restart an onboard node that dies'),
            DeclareLaunchArgument('namespace', default_value='', description='ROS namespace of the whole graph (uav1)'),
            DeclareLaunchArgument('jammer', default_value='false', description='a friendly jammer UAV beside this one'),
            DeclareLaunchArgument(
                'jammer_namespace', default_value='uav2', description="the jammer vehicle's namespace"
            ),
            DeclareLaunchArgument(
                'jammer_vehicle',
                default_value='true',
                description="with jammer:=true, start the jammer's node here too",
            ),
            onboard('isac_sensing', 'sensing_node'),
            onboard('isac_tracker', 'tracker_node'),
            onboard('isac_planner', 'planner_node', planner_jammer),
            # Scoped: the included file's own 'namespace' (the jammer's) must not leak into this one's.
            GroupAction(
                [
                    IncludeLaunchDescription(
                        PythonLaunchDescriptionSource(os.path.join(os.path.dirname(__file__), 'jammer_uav.launch.py')),
                        # In this order: each argument is set as it comes, and 'namespace' here is the ISAC
                        # vehicle's until the included file's own 'namespace' (the jammer's) replaces it.
                        launch_arguments={
                            'isac_namespace': namespace,
                            'namespace': jammer_namespace,
                            'params': params,
                            'sim': LaunchConfiguration('sim'),
                            'respawn': LaunchConfiguration('respawn'),
                        }.items(),
                        condition=IfCondition(
                            PythonExpression(
                                [jammer, " and '", LaunchConfiguration('jammer_vehicle'), "'.lower() == 'true'"]
                            )
                        ),
                    ),
                ],
                scoped=True,
            ),
            Node(
                package='isac_sim',
                executable='sim_node',
                name='sim_node',
                namespace=namespace,
                output='screen',
                remappings=remappings,
                parameters=default_params + extra + [{'scenario_file': scenario}],
                condition=IfCondition(LaunchConfiguration('sim')),
            ),
            ExecuteProcess(
                cmd=['ros2', 'bag', 'record', '-s', 'mcap', '-a'],
                output='screen',
                condition=IfCondition(LaunchConfiguration('record')),
            ),
        ]
    )
