"""Publishing a slot's messages: built as Python message objects (rclpy converts them field by field)
against built as CDR bytes by isac_common.cdr (rclpy hands them over as they are), and reading a
pose: rclpy's deserialisation into objects against isac_common.cdr.pose_stamped_xy.

Each sample is one message, the two ways alternating, with a 4 ms pause between samples: a node
wakes once a slot, so its caches are cold, as here (back to back, either way is several times
faster). The publisher has no reader: what DDS does per reader is the same for both."""

from __future__ import annotations

import time

import numpy as np

from bench.common import Row, print_table

PAUSE_S = 0.004


def _typed_builders():
    """The messages as the nodes built them before they published bytes."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import PointCloud2, PointField

    from isac_ros.echo_cloud import ECHO_DTYPE
    from isac_ros.ros_convert import slot_stamp

    def pose(n):
        msg = PoseStamped()
        msg.header.stamp = slot_stamp(n, 0.1)
        msg.header.frame_id = 'map'
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 500.0, 400.0, 100.0
        msg.pose.orientation.w = 1.0
        return msg

    def odometry(n, cov):
        msg = Odometry()
        msg.header.stamp = slot_stamp(n, 0.1)
        msg.header.frame_id, msg.child_frame_id = 'map', 'bob'
        msg.pose.pose.position.x, msg.pose.pose.position.y = 350.0, 470.0
        msg.pose.pose.orientation.w = 1.0
        msg.twist.twist.linear.x = msg.twist.twist.linear.y = 10.0
        pose_cov, twist_cov = np.zeros((6, 6)), np.zeros((6, 6))
        pose_cov[np.ix_((0, 1), (0, 1))] = cov[np.ix_((0, 2), (0, 2))]
        twist_cov[np.ix_((0, 1), (0, 1))] = cov[np.ix_((1, 3), (1, 3))]
        msg.pose.covariance, msg.twist.covariance = pose_cov.ravel().tolist(), twist_cov.ravel().tolist()
        return msg

    def diagnostics(n, values):
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name='planner_node', message='', hardware_id='isac-uav')
        status.values = [
            KeyValue(key=k, value=f'{v:.9g}' if isinstance(v, float) else str(v)) for k, v in values.items()
        ]
        msg = DiagnosticArray()
        msg.header.stamp = slot_stamp(n, 0.1)
        msg.status = [status]
        return msg

    def cloud(n, rows):
        msg = PointCloud2()
        msg.header.stamp = slot_stamp(n, 0.1)
        msg.header.frame_id = 'uav'
        msg.height, msg.width = 1, len(rows)
        msg.fields = [
            PointField(name='delay', offset=0, datatype=PointField.FLOAT64, count=1),
            PointField(name='doppler', offset=8, datatype=PointField.FLOAT64, count=1),
            PointField(name='snr', offset=16, datatype=PointField.FLOAT32, count=1),
        ]
        msg.point_step = ECHO_DTYPE.itemsize
        msg.row_step = msg.point_step * msg.width
        msg.data = rows.tobytes()
        msg.is_dense = True
        return msg

    return pose, odometry, diagnostics, cloud


def run(samples: int = 600) -> None:
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.context import Context
    from rclpy.serialization import deserialize_message, serialize_message

    from isac_common import topics
    from isac_common.cdr import pose_stamped_xy
    from isac_ros.echo_cloud import ECHO_DTYPE, echo_cloud_cdr
    from isac_ros.qos import publisher
    from isac_ros.ros_convert import diagnostics_cdr, odometry_cdr, pose_cdr, pose_xy, slot_of_header
    from isac_common.slots import stamp_ns_of

    pose, odometry, diagnostics, cloud = _typed_builders()
    cov = np.diag([4.0, 1.0, 4.0, 1.0]) + 0.1
    values = {'slot': 7, **{f'figure_{k}': 0.1 * k for k in range(15)}, **{f'count_{k}': k for k in range(15)}}
    rows = np.zeros(6, dtype=ECHO_DTYPE)
    rows['delay'], rows['doppler'], rows['snr'] = np.linspace(1e-6, 3e-6, 6), 5.0, 10.0
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('bench_messages', context=ctx)
    cases = [
        (
            'PoseStamped',
            publisher(node, topics.UAV_POSE),
            lambda n: pose(n),
            lambda n: pose_cdr((500.0, 400.0), 100.0, n, 0.1),
        ),
        (
            'Odometry with covariance',
            publisher(node, topics.BOB_STATE),
            lambda n: odometry(n, cov),
            lambda n: odometry_cdr((350.0, 470.0), (10.0, 10.0), cov, n, 0.1),
        ),
        (
            'DiagnosticArray, 31 values',
            publisher(node, topics.DIAGNOSTICS),
            lambda n: diagnostics(n, values),
            lambda n: diagnostics_cdr('planner_node', n, 0.1, values),
        ),
        (
            'PointCloud2, 6 echoes',
            publisher(node, topics.ECHOES),
            lambda n: cloud(n, rows),
            lambda n: echo_cloud_cdr(rows['delay'], rows['doppler'], rows['snr'], stamp_ns_of(n, 0.1), 'uav'),
        ),
    ]
    table = []
    for name, pub, typed, raw in cases:
        times = {'objects': np.empty(samples), 'CDR bytes': np.empty(samples)}
        for n in range(samples):
            for kind, build in (('objects', typed), ('CDR bytes', raw)):
                time.sleep(PAUSE_S)
                start = time.perf_counter()
                pub.publish(build(n))
                times[kind][n] = time.perf_counter() - start
        for kind, t in times.items():
            table.append(Row(f'build + publish {name}: {kind}', t))
    data = serialize_message(pose(3))
    read = {'objects': np.empty(samples), 'CDR bytes': np.empty(samples)}
    for n in range(samples):
        for kind in read:
            time.sleep(PAUSE_S)
            start = time.perf_counter()
            if kind == 'objects':
                msg = deserialize_message(data, PoseStamped)
                slot_of_header(msg.header, 0.1), pose_xy(msg)
            else:
                pose_stamped_xy(data)
            read[kind][n] = time.perf_counter() - start
    for kind, t in read.items():
        table.append(
            Row(
                f'read a PoseStamped (slot, x-y): {kind}',
                t,
                'rclpy deserialises, then fields' if kind == 'objects' else 'cdr.pose_stamped_xy',
            )
        )
    node.destroy_node()
    ctx.try_shutdown()
    print_table(
        f'A message of a slot, built and published (or read), the two ways alternating, {PAUSE_S * 1e3:g} ms apart',
        table,
    )
