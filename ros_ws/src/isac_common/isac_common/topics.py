"""Every topic of the graph with its type: what the recorder records and the replayer can play."""

TOPICS: dict[str, str] = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/isac/echoes': 'sensor_msgs/msg/PointCloud2',
    '/isac/bob/range': 'sensor_msgs/msg/Range',
    '/isac/uav/pose': 'geometry_msgs/msg/PoseStamped',
    '/isac/bob/feedback': 'nav_msgs/msg/Odometry',
    '/isac/bob/predicted': 'geometry_msgs/msg/PoseStamped',
    '/isac/bob/state': 'nav_msgs/msg/Odometry',
    '/isac/eve/path': 'nav_msgs/msg/Path',
    '/isac/uav/waypoint': 'geometry_msgs/msg/PoseStamped',
    '/isac/truth/bob': 'nav_msgs/msg/Odometry',
    '/isac/truth/eve': 'nav_msgs/msg/Odometry',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}
LATCHED_TOPICS = {'/isac/eve/path'}


def message_class(type_name: str):
    """'pkg/msg/Type' -> the Python message class."""
    import importlib
    pkg, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)
