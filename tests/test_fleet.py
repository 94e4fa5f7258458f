"""A payload that fits a ROS fleet: one topic contract, namespaces, rosbag2 metadata as Jazzy
writes it, and two whole graphs on one DDS domain that keep to themselves."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess

import pytest
import yaml

from conftest import INSTALL
from procutil import RunProcess
from isac_bringup.bag import BagWriter, bag_metadata, read_messages, read_metadata
from isac_bringup.summary import bag_namespace
from isac_common import topics
from isac_ros.ros_convert import pose_msg

pytestmark = pytest.mark.unit


def test_every_node_endpoint_comes_from_the_contract():
    published, subscribed = topics.endpoints(topics.PLANNER)
    assert {t.name for t in published} == {'isac/uav/waypoint', '/diagnostics'}
    assert {t.name for t in subscribed} == {
        '/clock',
        'isac/bob/predicted',
        'isac/bob/predicted_state',
        'isac/uav/pose',
        'isac/eve/predicted',
        'isac/eve/cloud',
        'isac/eve/path',
    }
    # Every topic but the truth and the state (for the recorder and viewers) links two nodes.
    for t in topics.CONTRACT:
        assert t.publishers, t.name
        assert set(t.publishers) | set(t.subscribers) <= set(topics.NODES)
        assert t.qos in topics.QOS_POLICIES
        assert t.message_class().__name__ == t.type_name.split('/')[-1]


@pytest.mark.parametrize(
    'namespace, resolved',
    [('/', '/isac/uav/pose'), ('uav1', '/uav1/isac/uav/pose'), ('/fleet/uav2/', '/fleet/uav2/isac/uav/pose')],
)
def test_names_resolve_in_a_namespace_and_split_back(namespace, resolved):
    assert topics.UAV_POSE.resolved(namespace) == resolved
    assert topics.split(resolved) == (topics.normalise_namespace(namespace), topics.UAV_POSE)
    assert topics.DIAGNOSTICS.resolved(namespace) == '/diagnostics'  # global
    assert topics.split('/uav1/clock') == ('/uav1', topics.CLOCK)  # run's clock remap
    assert topics.split('/somebody/else') is None


def test_node_keys_tell_the_uavs_apart_on_the_global_diagnostics():
    assert topics.node_key('/', 'planner_node') == 'planner_node'
    assert topics.node_key('/uav1', 'planner_node') == 'uav1/planner_node'
    assert topics.node_key('uav2/', 'planner_node') == 'uav2/planner_node'


@pytest.mark.parametrize('bad', ['1uav', 'uav-1', 'uav 1', '/a//b'])
def test_an_invalid_namespace_is_refused_by_name(bad):
    with pytest.raises(ValueError, match='not a valid ROS namespace'):
        topics.normalise_namespace(bad)


@pytest.mark.process
def test_run_refuses_an_invalid_namespace_before_starting_anything(tmp_path):
    result = subprocess.run(
        [
            str(INSTALL / 'isac_bringup' / 'lib' / 'isac_bringup' / 'run'),
            '--out',
            str(tmp_path),
            '--namespace',
            'uav-1',
        ],
        capture_output=True,
        text=True,
        timeout=60,
        env=os.environ,
    )
    assert result.returncode == 2
    assert '--namespace' in result.stderr and "'uav-1'" in result.stderr
    assert not any(tmp_path.iterdir())


def _bag(folder, names):
    writer = BagWriter(folder)
    for name in names:
        writer.add_topic(name, 'geometry_msgs/msg/PoseStamped')
        writer.write(name, bytes(pose_msg_cdr()), 1_000)
    writer.close()
    return folder


def pose_msg_cdr():
    from rclpy.serialization import serialize_message

    return serialize_message(pose_msg((1.0, 2.0), 50.0, 0, 0.1))


def test_metadata_is_version_9_as_jazzy_writes_it(tmp_path):
    bag = _bag(tmp_path / 'bag', ['/uav1/isac/uav/pose', '/not/in/contract'])
    info = read_metadata(bag)
    assert info['version'] == 9 and info['ros_distro'] == 'jazzy' and info['custom_data'] == {}
    by_name = {e['topic_metadata']['name']: e['topic_metadata'] for e in info['topics_with_message_count']}
    pose = by_name['/uav1/isac/uav/pose']
    # The hash rosidl generated for the type (share/geometry_msgs/msg/PoseStamped.json).
    from ament_index_python.packages import get_package_share_directory

    generated = json.loads(
        pathlib.Path(get_package_share_directory('geometry_msgs'), 'msg', 'PoseStamped.json').read_text()
    )['type_hashes'][0]['hash_string']
    assert pose['type_description_hash'] == generated and generated.startswith('RIHS01_')
    [offered] = pose['offered_qos_profiles']
    assert offered['history'] == 'keep_last' and offered['depth'] == topics.QOS_POLICIES['slot']['depth']
    assert offered['reliability'] == 'reliable' and offered['durability'] == 'transient_local'
    assert set(offered) >= {
        'deadline',
        'lifespan',
        'liveliness',
        'liveliness_lease_duration',
        'avoid_ros_namespace_conventions',
    }
    assert by_name['/not/in/contract']['offered_qos_profiles'] == []


def test_bags_with_older_metadata_versions_are_still_read(tmp_path):
    bag = _bag(tmp_path / 'bag', ['/isac/uav/pose'])
    info = bag_metadata(bag)['rosbag2_bagfile_information']
    # Version 5 as Humble wrote it: QoS as one YAML string with numeric policies, no hash, no distro.
    old = {k: v for k, v in info.items() if k not in ('ros_distro', 'custom_data')}
    old['version'] = 5
    old['topics_with_message_count'] = [
        {
            'topic_metadata': {
                'name': '/isac/uav/pose',
                'type': 'geometry_msgs/msg/PoseStamped',
                'serialization_format': 'cdr',
                'offered_qos_profiles': '- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n',
            },
            'message_count': 1,
        }
    ]
    (bag / 'metadata.yaml').write_text(yaml.safe_dump({'rosbag2_bagfile_information': old}))
    assert read_metadata(bag)['version'] == 5
    assert [m[0] for m in read_messages(bag)] == ['/isac/uav/pose']


def test_a_bag_of_two_namespaces_asks_which(tmp_path):
    bag = _bag(tmp_path / 'bag', ['/uav1/isac/uav/pose', '/uav2/isac/uav/pose', '/diagnostics'])
    with pytest.raises(Exception, match='several namespaces'):
        bag_namespace(bag)
    assert bag_namespace(bag, 'uav2') == '/uav2'
    assert bag_namespace(_bag(tmp_path / 'solo', ['/isac/uav/pose', '/clock'])) == '/'


# Two whole graphs at once on one domain, each under its own namespace and seed, against each
# seed flown alone: each must fly exactly the waypoints it flies alone.
SLOTS = 40
SEEDS = {'uav1': 3, 'uav2': 4}


def _run(out, seed, namespace=None):
    args = ['--slots', str(SLOTS), '--set', f'run.seed={seed}'] + (['--namespace', namespace] if namespace else [])
    return RunProcess(out, *args)


def _flight(run_dir, namespace='/'):
    waypoints, predicted = {}, {}
    wp_topic, pred_topic = topics.WAYPOINT.resolved(namespace), topics.BOB_PREDICTED.resolved(namespace)
    for topic, _, _, msg, _ in read_messages(run_dir / 'bag', [wp_topic, pred_topic]):
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        (waypoints if topic == wp_topic else predicted)[stamp] = (msg.pose.position.x, msg.pose.position.y)
    return waypoints, predicted


@pytest.fixture(scope='module')
def fleet(tmp_path_factory):
    base = tmp_path_factory.mktemp('fleet')
    runs = {ns: _run(base / ns, seed, ns) for ns, seed in SEEDS.items()}  # both at once
    try:
        for run in runs.values():
            assert run.finish() == 0, run.output
        for ns, seed in SEEDS.items():
            runs[f'solo-{ns}'] = run = _run(base / f'solo-{ns}', seed)
            assert run.finish() == 0, run.output
    finally:
        for run in runs.values():
            run.kill()  # only what is still running: a run that failed, and its children, by PID
    return {ns: base / ns / 'latest' for ns in SEEDS}, {ns: base / f'solo-{ns}' / 'latest' for ns in SEEDS}


@pytest.mark.process
def test_two_graphs_on_one_domain_each_fly_as_they_do_alone(fleet):
    together, solo = fleet
    flights = {}
    for ns in SEEDS:
        waypoints, predicted = _flight(together[ns], '/' + ns)
        alone_waypoints, alone_predicted = _flight(solo[ns])
        assert len(waypoints) == SLOTS and waypoints == alone_waypoints, ns
        assert predicted == alone_predicted, ns
        flights[ns] = waypoints
    assert flights['uav1'] != flights['uav2']  # different seeds: different flights, so the check has teeth


@pytest.mark.process
def test_no_message_crosses_between_the_two_graphs(fleet):
    together, _ = fleet
    for ns, other in (('uav1', 'uav2'), ('uav2', 'uav1')):
        summary = json.loads((together[ns] / 'summary.json').read_text())
        assert summary['namespace'] == '/' + ns and summary['slots'] == SLOTS
        names = set(summary['messages_per_topic'])
        assert not any(name.startswith(f'/{other}/') for name in names), names
        assert f'/{ns}/clock' in names and f'/{ns}/isac/uav/waypoint' in names
        # A message of the other graph would have been refused as a conflicting or stale repeat.
        refused = {
            k: v
            for k, v in summary['late_or_dropped'].items()
            if k.endswith(('conflicting_input', 'stale_input', 'future_input')) and v
        }
        assert refused == {}, refused
        assert summary['late_or_dropped']['sim_node.degraded_slots'] == 0
        # Its own four nodes reported every slot on the shared /diagnostics.
        assert summary['messages_per_topic']['/diagnostics'] >= 4 * SLOTS
