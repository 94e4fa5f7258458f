"""The SROS2 policy made from the topic contract lists exactly each node's endpoints, as the
running graph reports them (DDS Security itself is not in the PyPI Fast DDS build: the keystore
and an enforcing run are for a ROS install, see the README)."""

from __future__ import annotations

import tempfile
import threading
import time
import xml.etree.ElementTree as ET

import pytest
from rclpy.parameter import Parameter

from conftest import INSTALL, TOP
from isac_bringup.bag import BagWriter
from isac_bringup.lifecycle import LifecycleDriver
from isac_bringup.record import Recorder
from isac_bringup.sros2 import DRIVER, NODES, RECORDER, policy_xml, resolve
from isac_common import topics
from isac_planner.planner_node import PlannerNode
from isac_sensing.sensing_node import SensingNode
from isac_sim.sim_node import SimNode
from isac_tracker.tracker_node import TrackerNode
from rosutil import make_executor, ros_context, spin_until

pytestmark = pytest.mark.unit


def parse_both(text):
    """{(node, its namespace): {'publish': set, 'subscribe': set, 'reply': set, 'request': set}} of
    fully qualified names, expanded as SROS2 expands them (relative to the profile's ns, '~' the
    node's own). Keyed by namespace too: a jammer run's policy holds two vehicles."""
    out = {}
    for enclave in ET.fromstring(text).iter('enclave'):
        [profile] = enclave.iter('profile')
        ns, node = profile.get('ns'), profile.get('node')
        assert enclave.get('path') == f'{ns.rstrip("/")}/{node}'
        eps = {'publish': set(), 'subscribe': set(), 'reply': set(), 'request': set()}
        for group in profile:
            for kind in eps:
                if group.get(kind) == 'ALLOW':
                    eps[kind] |= {resolve(item.text, ns, node) for item in group}
        out[node, ns] = eps
    return out


def parse(text):
    """parse_both's, keyed by node alone (one vehicle's policy)."""
    return {node: eps for (node, _), eps in parse_both(text).items()}


def endpoints_seen(probe, name: str, namespace: str) -> dict[str, set[str]]:
    """What the running graph reports of one node: its topics and services, by kind."""
    return {
        'publish': {t for t, _ in probe.get_publisher_names_and_types_by_node(name, namespace)},
        'subscribe': {t for t, _ in probe.get_subscriber_names_and_types_by_node(name, namespace)},
        'reply': {t for t, _ in probe.get_service_names_and_types_by_node(name, namespace)},
        'request': {t for t, _ in probe.get_client_names_and_types_by_node(name, namespace)},
    }


def test_the_shipped_policy_is_the_one_the_contract_makes():
    shipped = TOP / 'ros_ws' / 'src' / 'isac_bringup' / 'sros2' / 'policy.xml'
    assert shipped.read_text() == policy_xml('/'), 'regenerate: scripts/isac-env sros2-policy --out ' + str(shipped)
    assert (INSTALL / 'isac_bringup' / 'share' / 'isac_bringup' / 'sros2' / 'policy.xml').is_file()
    assert set(parse(shipped.read_text())) == set(NODES)
    jammer = TOP / 'ros_ws' / 'src' / 'isac_bringup' / 'sros2' / 'policy_jammer.xml'
    assert jammer.read_text() == policy_xml('/uav1', '/uav2'), (
        'regenerate: scripts/isac-env sros2-policy --namespace uav1 --jammer-namespace uav2 --out ' + str(jammer)
    )
    assert (INSTALL / 'isac_bringup' / 'share' / 'isac_bringup' / 'sros2' / 'policy_jammer.xml').is_file()


@pytest.mark.parametrize('namespace', ['/', '/uav1'])
@pytest.mark.process
def test_the_policy_lists_exactly_what_each_running_node_uses(namespace):
    policy = parse(policy_xml(namespace))
    # The graph as run starts it: on sim time, the clock remapped into the namespace.
    remap = [] if namespace == '/' else ['--ros-args', '-r', f'/clock:={namespace}/clock']
    common = dict(namespace=namespace, cli_args=remap)
    on_sim_time = [Parameter('use_sim_time', value=True)]
    with ros_context() as ctx:
        nodes = [SimNode(context=ctx, **common)]
        nodes += [
            cls(context=ctx, parameter_overrides=on_sim_time, **common)
            for cls in (SensingNode, TrackerNode, PlannerNode)
        ]
        nodes.append(Recorder(BagWriter(tempfile.mkdtemp() + '/bag'), context=ctx, **common))
        executor = make_executor(ctx, *nodes)
        driver = LifecycleDriver(namespace)
        try:
            for name in topics.ONBOARD:  # run's way: each onboard node driven to active
                done = []
                # get_state too, which the policy lists: its client then exists.
                thread = threading.Thread(target=lambda n=name: done.append((driver.bring_up(n), driver.state(n))))
                thread.start()
                spin_until(executor, lambda: bool(done))
                thread.join()
                assert done[0][1] == 'active'
            end = time.monotonic() + 2.0  # the graph cache catches up with every endpoint
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
            probe = nodes[0]
            graph = {}
            for name in topics.NODES + (RECORDER, DRIVER):
                graph[name] = endpoints_seen(probe, name, namespace)
        finally:
            driver.close()
            executor.shutdown()
            for node in nodes:
                node.destroy_node()
            nodes[-1].writer.close()  # the recorder's bag
    # The policy lets the simulator send, and sensing take, the radar input of either radar.model
    # (a graph runs one, the scenario's: here the paper's); the recorder subscribes to both.
    unused = {t.resolved(namespace) for t in topics.unused_under('measurement')}
    for name in graph:
        for kind in ('publish', 'subscribe', 'reply', 'request'):
            allowed = policy[name][kind] - (unused if name != RECORDER else set())
            assert graph[name][kind] == allowed, (name, kind)
    assert unused <= policy[topics.SIM]['publish'] and unused <= policy[topics.SENSING]['subscribe']
    # Not vacuous: every node both publishes and is reached somehow.
    assert all(graph[name]['publish'] for name in graph)
    assert f'{namespace.rstrip("/")}/isac/uav/waypoint' in graph[topics.PLANNER]['publish']


@pytest.mark.process
def test_a_jammer_runs_policy_lists_exactly_what_both_vehicles_nodes_use(tmp_path):
    """A jammer run (jammer.enabled: 1) as run starts it: the ISAC vehicle's nodes in /uav1, the
    jammer's jammer_node in /uav2 on /uav1's clock, the recorder of both. The policy allows each
    exactly the endpoints it makes, so that only the ISAC planner may publish /uav1/link/plan and
    only jammer_node /uav2/link/jammer and the jammer's waypoint."""
    import yaml

    from isac_planner.jammer_node import JammerNode
    from isac_sim.world import default_scenario_path

    isac_ns, jammer_ns = '/uav1', '/uav2'
    policy = parse_both(policy_xml(isac_ns, jammer_ns))
    data = yaml.safe_load(default_scenario_path().read_text())
    data['run'].update(slots=5)
    data['jammer'] = {'enabled': 1}
    scenario = tmp_path / 'scenario.yaml'
    scenario.write_text(yaml.safe_dump(data))
    remap = ['--ros-args', '-r', f'/clock:={isac_ns}/clock']
    on_sim_time = [Parameter('use_sim_time', value=True)]
    with ros_context() as ctx:
        nodes = [
            SimNode(
                context=ctx,
                namespace=isac_ns,
                cli_args=remap,
                parameter_overrides=[Parameter('scenario_file', value=str(scenario))],
            )
        ]
        nodes += [
            cls(context=ctx, namespace=isac_ns, cli_args=remap, parameter_overrides=on_sim_time)
            for cls in (SensingNode, TrackerNode)
        ]
        nodes.append(
            PlannerNode(
                context=ctx,
                namespace=isac_ns,
                cli_args=remap,
                parameter_overrides=on_sim_time + [Parameter('jammer_enabled', value=1)],
            )
        )
        nodes.append(
            JammerNode(
                context=ctx,
                namespace=jammer_ns,
                cli_args=remap,
                parameter_overrides=on_sim_time + [Parameter('enabled', value=1)],
            )
        )
        nodes.append(
            Recorder(
                BagWriter(str(tmp_path / 'bag')),
                context=ctx,
                namespace=isac_ns,
                cli_args=remap,
                jammer_namespace=jammer_ns,
            )
        )
        executor = make_executor(ctx, *nodes)
        driver = LifecycleDriver(isac_ns)
        try:
            for name in topics.ONBOARD + (f'{jammer_ns}/{topics.JAMMER}',):
                done = []
                thread = threading.Thread(target=lambda n=name: done.append((driver.bring_up(n), driver.state(n))))
                thread.start()
                spin_until(executor, lambda: bool(done))
                thread.join()
                assert done[0][1] == 'active', name
            end = time.monotonic() + 2.0  # the graph cache catches up with every endpoint
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
            probe = nodes[0]
            graph = {}
            for name, ns in policy:
                graph[name, ns] = endpoints_seen(probe, name, ns)
        finally:
            driver.close()
            executor.shutdown()
            for node in nodes:
                node.destroy_node()
            nodes[-1].writer.close()
    assert (topics.JAMMER, jammer_ns) in graph and len(graph) == len(NODES) + 1
    unused = {t.resolved(isac_ns) for t in topics.unused_under('measurement')}
    for key in graph:
        for kind in ('publish', 'subscribe', 'reply', 'request'):
            allowed = policy[key][kind] - (unused if key[0] != RECORDER else set())
            assert graph[key][kind] == allowed, (key, kind, graph[key][kind] ^ allowed)
    # Which vehicle may publish what on the link: each link topic has exactly one writer's enclave.
    writers = {
        topic: {key for key in policy if topic in policy[key]['publish']}
        for topic in ('/uav1/link/plan', '/uav2/link/jammer', '/uav2/isac/uav/waypoint', '/uav2/isac/uav/pose')
    }
    assert writers == {
        '/uav1/link/plan': {(topics.PLANNER, isac_ns)},
        '/uav2/link/jammer': {(topics.JAMMER, jammer_ns)},
        '/uav2/isac/uav/waypoint': {(topics.JAMMER, jammer_ns)},
        '/uav2/isac/uav/pose': {(topics.SIM, isac_ns)},
    }


def test_a_jammer_runs_policy_needs_two_vehicle_namespaces():
    for isac_ns, jammer_ns in (('/', '/uav2'), ('/uav1', '/uav1'), ('/uav1', '/')):
        with pytest.raises(ValueError, match='two distinct vehicle namespaces'):
            policy_xml(isac_ns, jammer_ns)
