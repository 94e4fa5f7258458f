"""Two vehicles on the graph (issue 28, part 3): the ISAC UAV's nodes in /uav1 and the jammer's
jammer_node in /uav2, fed over the link topics, fly as the batch loop does."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from rclpy.executors import MultiThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import PointCloud2

from isac_common import jamming
from isac_planner.jammer_node import JammerNode
from isac_planner.planner_node import PlannerNode
from isac_ros.link_cloud import read_command, read_plan
from isac_sensing.sensing_node import SensingNode
from isac_sim.loop import run_closed_loop
from isac_sim.sim_node import SimNode
from isac_sim.world import default_scenario_path, load_scenario
from isac_tracker.tracker_node import TrackerNode
from rosutil import Probe, ros_context, spin_until

pytestmark = pytest.mark.ros


def jammer_scenario(tmp_path, slots: int, jammer: dict, planner: dict) -> tuple:
    data = yaml.safe_load(default_scenario_path().read_text())
    data['run'].update(slots=slots, clutter_echoes=3)
    data['jammer'] = {'enabled': 1, **jammer}
    data.setdefault('planner', {}).update(planner)
    path = tmp_path / 'scenario.yaml'
    path.write_text(yaml.safe_dump(data))
    return path, load_scenario(path)


def by_slot(msgs, dt):
    return sorted(msgs, key=lambda m: m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)


@pytest.mark.parametrize(
    'jammer, planner',
    [({}, {'alpha': 0.5}), ({'power': 'fixed', 'power_dbm': 5.0, 'bob_cancels': 1}, {'alpha': 0.25})],
    ids=['planned', 'fixed-cancelled'],
)
def test_two_vehicles_on_the_graph_fly_as_the_batch_loop(tmp_path, jammer, planner):
    slots = 60
    path, scenario = jammer_scenario(tmp_path, slots, jammer, planner)
    expected = run_closed_loop(scenario)
    dt = scenario.system.slot_s
    on_sim_time = [Parameter('use_sim_time', value=True)]
    jammer_params = [Parameter(k, value=v) for k, v in scenario.jammer.to_dict().items()]
    with ros_context() as ctx:
        sim = SimNode(
            context=ctx,
            namespace='uav1',
            parameter_overrides=[
                Parameter('scenario_file', value=str(path)),
                Parameter('start_delay_s', value=0.0),
                Parameter('lockstep_timeout_s', value=60.0),
            ],
        )
        nodes = [
            sim,
            SensingNode(context=ctx, namespace='uav1', autostart=True, parameter_overrides=on_sim_time),
            TrackerNode(context=ctx, namespace='uav1', autostart=True, parameter_overrides=on_sim_time),
            PlannerNode(
                context=ctx,
                namespace='uav1',
                autostart=True,
                parameter_overrides=on_sim_time
                + [Parameter(k, value=v) for k, v in planner.items()]
                + [Parameter(f'jammer_{k}', value=v) for k, v in scenario.jammer.to_dict().items()],
            ),
            JammerNode(context=ctx, namespace='uav2', autostart=True, parameter_overrides=on_sim_time + jammer_params),
        ]
        probe = Probe(
            ctx,
            {
                '/uav1/isac/uav/pose': PoseStamped,
                '/uav2/isac/uav/pose': PoseStamped,
                '/uav2/link/jammer': PointCloud2,
                '/uav1/link/plan': PointCloud2,
            },
        )
        executor = MultiThreadedExecutor(num_threads=4, context=ctx)
        for node in nodes + [probe]:
            executor.add_node(node)
        spin_until(executor, lambda: sim.finished)
        spin_until(executor, lambda: len(probe.received['/uav2/isac/uav/pose']) >= slots)
        received = {k: list(v) for k, v in probe.received.items()}
        assert sim.timeouts == 0 and sim.degraded_slots == 0
        jammer_node = nodes[-1]
        assert jammer_node.bad_input['link_stale'] == 0 and jammer_node.bad_input['link_invalid'] == 0
        assert nodes[3].bad_input['jammer_link_stale'] == 0
        executor.shutdown()
        for node in nodes + [probe]:
            node.destroy_node()

    def xy(msgs):
        return np.array([[m.pose.position.x, m.pose.position.y] for m in by_slot(msgs, dt)])

    np.testing.assert_allclose(xy(received['/uav1/isac/uav/pose']), expected.uav_xy, rtol=0, atol=1e-9)
    np.testing.assert_allclose(xy(received['/uav2/isac/uav/pose']), expected.jammer_xy, rtol=0, atol=1e-9)
    commands = [read_command(m, dt) for m in by_slot(received['/uav2/link/jammer'], dt)]
    assert [c.slot for c in commands[:slots]] == list(range(slots))
    np.testing.assert_allclose([c.power_w for c in commands[:slots]], expected.jammer_power_w, rtol=0, atol=1e-15)
    np.testing.assert_allclose([c.xy for c in commands[:slots]], expected.jammer_xy, rtol=0, atol=1e-9)
    # The shared plans carry the ISAC UAV's waypoint, one per slot planned.
    plans = [read_plan(m, dt) for m in by_slot(received['/uav1/link/plan'], dt)]
    np.testing.assert_allclose([p.uav_xy for p in plans[: slots - 1]], expected.waypoint_xy[: slots - 1], atol=1e-9)
    # The jammer flew and sent: its noise was in play, and the secrecy is the batch loop's.
    assert np.max(expected.jammer_power_w) > 0.0
    assert np.max(np.hypot(*(expected.jammer_xy - expected.jammer_xy[0]).T)) > 10.0
    _, _, secrecy = jamming.link_rates_bps(
        scenario.system,
        scenario.jammer,
        xy(received['/uav1/isac/uav/pose']),
        expected.bob_xy,
        expected.eve_xy,
        xy(received['/uav2/isac/uav/pose']),
        np.array([c.power_w for c in commands[:slots]]),
    )
    np.testing.assert_allclose(secrecy, expected.secrecy_bps, rtol=0, atol=1e-6)


@pytest.mark.process
def test_run_with_the_jammer_starts_both_vehicles_and_the_bag_holds_both(tmp_path):
    """`run --set jammer.enabled=1` as a user types it: the jammer_node in /uav2 beside the ISAC
    nodes in /uav1, the summary's secrecy the batch loop's, and rosbags (a reader of its own) finds
    both vehicles' topics, the link's among them, one message a slot."""
    import json
    import subprocess

    from rosbags.highlevel import AnyReader

    from procutil import RunProcess, exe, unclean_exits

    slots = 30
    run = RunProcess(tmp_path / 'out', '--slots', str(slots), '--set', 'jammer.enabled=1')
    try:
        assert run.finish() == 0, run.output
    finally:
        run.kill()
    summary = json.loads((run.run_dir / 'summary.json').read_text())
    assert unclean_exits(summary) == {} and summary['missing_from_bag'] == {}, summary
    assert summary['namespace'] == '/uav1'
    expected = run_closed_loop(load_scenario(None, {'run.slots': slots, 'jammer.enabled': 1}))
    assert summary['mean_secrecy_mbps'] == pytest.approx(np.mean(expected.secrecy_bps) / 1e6, rel=1e-9)
    assert summary['jammer_mean_power_w'] == pytest.approx(np.mean(expected.jammer_power_w), rel=1e-9, abs=1e-15)
    counted = {k: v for k, v in summary['late_or_dropped'].items() if k.startswith(('jammer_node.', 'planner_node.'))}
    assert counted['jammer_node.link_stale'] == 0 and counted['planner_node.jammer_link_stale'] == 0, counted
    assert counted['jammer_node.link_invalid'] == 0 and counted['planner_node.link_invalid'] == 0, counted
    with AnyReader([run.run_dir / 'bag']) as reader:
        counts: dict[str, int] = {}
        for conn, _, _ in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    for topic in ('/uav1/isac/uav/pose', '/uav2/isac/uav/pose', '/uav2/isac/uav/waypoint', '/uav1/isac/truth/jammer'):
        assert counts.get(topic, 0) >= slots - 1, (topic, counts)
    assert counts.get('/uav1/link/plan', 0) >= slots - 1 and counts.get('/uav2/link/jammer', 0) >= slots, counts
    # A --namespace that is not the jammer's ISAC namespace is refused before anything starts.
    refused = subprocess.run(
        [exe('isac_bringup', 'run'), '--out', str(tmp_path / 'bad'), '--slots', '3', '--namespace', 'uav7']
        + ['--set', 'jammer.enabled=1'],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert refused.returncode == 2 and 'uav7' in refused.stderr, refused.stderr
    assert not (tmp_path / 'bad' / 'latest').exists()
