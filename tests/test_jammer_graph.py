"""Two vehicles on the graph (issue 28, part 3): the ISAC UAV's nodes in /uav1 and the jammer's
jammer_node in /uav2, fed over the link topics, fly as the batch loop does."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.executors import MultiThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import PointCloud2

from isac_common import jamming
from isac_planner.jammer_node import JammerNode
from isac_planner.planner_node import PlannerNode
from isac_ros.echo_cloud import MalformedCloud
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


def _node_kwargs(scenario, planner: dict) -> dict:
    """Each of the two vehicles' nodes by name: its class, namespace and parameter overrides."""
    on_sim_time = [Parameter('use_sim_time', value=True)]
    jammer_params = [Parameter(k, value=v) for k, v in scenario.jammer.to_dict().items()]
    return {
        'sensing': (SensingNode, 'uav1', on_sim_time),
        'tracker': (TrackerNode, 'uav1', on_sim_time),
        'planner': (
            PlannerNode,
            'uav1',
            on_sim_time
            + [Parameter(k, value=v) for k, v in planner.items()]
            + [Parameter(f'jammer_{k}', value=v) for k, v in scenario.jammer.to_dict().items()],
        ),
        'jammer': (JammerNode, 'uav2', on_sim_time + jammer_params),
    }


def make_node(ctx, kinds: dict, kind: str):
    """One vehicle node of ``_node_kwargs``'s, made active."""
    cls, ns, overrides = kinds[kind]
    return cls(context=ctx, namespace=ns, autostart=True, parameter_overrides=overrides)


def make_sim(ctx, path) -> SimNode:
    """The world, in the ISAC vehicle's namespace, flying the scenario file in lockstep at once."""
    return SimNode(
        context=ctx,
        namespace='uav1',
        parameter_overrides=[
            Parameter('scenario_file', value=str(path)),
            Parameter('start_delay_s', value=0.0),
            Parameter('lockstep_timeout_s', value=60.0),
        ],
    )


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
    kinds = _node_kwargs(scenario, planner)
    with ros_context() as ctx:
        sim = make_sim(ctx, path)
        vehicles = {kind: make_node(ctx, kinds, kind) for kind in kinds}
        nodes = [sim, *vehicles.values()]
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
        jammer_node = vehicles['jammer']
        assert jammer_node.bad_input['link_stale'] == 0 and jammer_node.bad_input['link_invalid'] == 0
        assert vehicles['planner'].bad_input['jammer_link_stale'] == 0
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
    assert f'the jammer sent {summary["jammer_mean_power_w"] * 1e3:.2f} mW on average' in run.output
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
    # The Foxglove view of the bag (foxglove-mcap, the scenario beside it): both vehicles, the
    # jammer where the world had it, and the secrecy the summary's, slot by slot.
    from mcap.reader import make_reader

    from isac_bringup.view import METRICS_TOPIC, SCENE_TOPIC
    from procutil import foxglove_mcap
    from test_foxglove import _decoder

    out = foxglove_mcap(run.run_dir / 'bag', tmp_path / 'view.mcap')
    scenes, metrics = {}, {}
    with open(out, 'rb') as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=[SCENE_TOPIC, METRICS_TOPIC]):
            slot = round(message.log_time * 1e-9 / 0.1)  # the paper's slot of 0.1 s
            (scenes if channel.topic == SCENE_TOPIC else metrics)[slot] = _decoder(
                schema.name, schema.encoding, schema.data
            )(message.data)
    assert len(scenes) == slots
    for slot, scene in scenes.items():
        entities = {e.id: e for e in scene.entities}
        at = entities['jammer'].spheres[0].pose.position
        np.testing.assert_allclose([at.x, at.y], expected.jammer_xy[slot], atol=1e-9)
        assert metrics[slot]['secrecy_mbps'] == pytest.approx(expected.secrecy_bps[slot] / 1e6, rel=1e-9, abs=1e-12)
        assert metrics[slot]['jammer_power_mw'] == pytest.approx(expected.jammer_power_w[slot] * 1e3, abs=1e-12)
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


def _cloud(cdr: bytes) -> PointCloud2:
    from rclpy.serialization import deserialize_message

    return deserialize_message(cdr, PointCloud2)


def test_each_vehicle_flies_alone_while_the_link_is_down_and_rejoins_and_refuses_forgeries(tmp_path):
    """Part 4 of issue 28, in one run of both vehicles: the jammer's node gone for slots 20-40 (the
    ISAC UAV plans alone, the paper's planner, within link_max_age_slots + 1 slots; counted), back
    (the joint plan again); forged and malformed link messages refused and counted at each reader;
    then the ISAC planner gone for 10 slots from slot 60 (the jammer silent, towards Eve's last shared
    estimate; counted) and back. Stale shared state is never used: every plan while the jammer is
    gone proposes nothing, every jammer decision while the planner is gone is silent."""
    import math

    from isac_common.link import JammerCommand, SharedPlan
    from isac_common.slots import stamp_ns_of
    from isac_ros.link_cloud import command_cdr, plan_cdr

    slots = 120  # room for a loaded machine, where the jammer's node takes longer to rejoin
    path, scenario = jammer_scenario(tmp_path, slots, {}, {'alpha': 0.5})
    dt = scenario.system.slot_s
    bound = scenario.jammer.link_max_age_slots
    ahead = -1
    p_max = jamming.max_power_w(scenario.jammer)
    kinds = _node_kwargs(scenario, {'alpha': 0.5})
    marks: dict[str, int] = {}

    def readable(read, msgs):
        out = []
        for m in msgs:
            try:
                out.append(read(m, dt))
            except MalformedCloud:
                pass  # the forgeries, seen by the probe too
        return out

    with ros_context() as ctx:
        sim = make_sim(ctx, path)
        nodes = {kind: make_node(ctx, kinds, kind) for kind in kinds}
        probe = Probe(
            ctx,
            {
                '/uav1/link/plan': PointCloud2,
                '/uav2/link/jammer': PointCloud2,
                '/uav1/isac/truth/jammer': PointCloud2,
                '/diagnostics': DiagnosticArray,
            },
        )
        forge_plan = probe.publisher('/uav1/link/plan', PointCloud2)
        forge_command = probe.publisher('/uav2/link/jammer', PointCloud2)
        executor = MultiThreadedExecutor(num_threads=4, context=ctx)
        for node in [sim, probe, *nodes.values()]:
            executor.add_node(node)
        gone = []

        def take_down(kind):
            node = nodes.pop(kind)
            executor.remove_node(node)
            node.destroy_node()
            gone.append(node)

        def bring_back(kind):
            nodes[kind] = make_node(ctx, kinds, kind)
            executor.add_node(nodes[kind])

        def at(slot):
            spin_until(executor, lambda: sim.world.slot >= slot or sim.finished)
            return sim.world.slot

        marks['jammer_down'] = at(20)
        take_down('jammer')
        marks['jammer_back'] = at(40)
        bring_back('jammer')

        def commanded_after(slot):
            """How many slots after ``slot`` the jammer has sent its command for (the probe's view)."""
            sent = {c.slot for c in readable(read_command, list(probe.received['/uav2/link/jammer']))}
            return sum(1 for n in sent if n > slot)

        # The forgeries once the jammer has flown the joint plan again for a while: at slot 52, or
        # later where a loaded machine took longer to bring the jammer's node back.
        spin_until(
            executor,
            lambda: (sim.world.slot >= 52 and commanded_after(marks['jammer_back']) >= 8) or sim.finished,
        )
        marks['forgery'] = sim.world.slot
        stale_before_forgery = nodes['planner'].bad_input['jammer_link_stale']
        # Forgeries, each for a slot still ahead: malformed (a layout the contract does not have),
        # and well-formed with content no vehicle can use.
        ahead = sim.world.slot + 3
        bad_plan = SharedPlan(ahead, np.array([1.0, 1.0]), np.array([2.0, 2.0]), np.array([3.0, 3.0]), 5.0,
                              np.full(2, math.nan), math.nan)  # fmt: skip
        forge_plan.publish(_cloud(plan_cdr(bad_plan, stamp_ns_of(ahead, dt))))
        forge_plan.publish(_cloud(command_cdr(JammerCommand(ahead, np.array([1.0, 1.0]), 0.0), stamp_ns_of(ahead, dt))))
        forge_command.publish(
            _cloud(command_cdr(JammerCommand(ahead, np.array([1.0, 1.0]), 10 * p_max), stamp_ns_of(ahead, dt)))
        )
        forge_command.publish(_cloud(plan_cdr(bad_plan, stamp_ns_of(ahead, dt))))
        marks['planner_down'] = at(max(60, marks['forgery'] + 8))
        first_planner_counts = dict(nodes['planner'].bad_input)
        take_down('planner')
        marks['planner_back'] = at(marks['planner_down'] + 10)
        bring_back('planner')
        spin_until(executor, lambda: sim.finished)
        planner, jammer = nodes['planner'], nodes['jammer']
        planner_counts, jammer_counts = dict(planner.bad_input), dict(jammer.bad_input)
        sim_counts = sim.counters()
        received = {k: list(v) for k, v in probe.received.items()}
        executor.shutdown()
        for node in [sim, probe, *nodes.values()]:
            node.destroy_node()

    plans = {p.slot: p for p in readable(read_plan, received['/uav1/link/plan']) if p.alpha <= 1.0}
    commands: dict[int, list] = {}
    for c in readable(read_command, received['/uav2/link/jammer']):
        if c.power_w <= p_max:
            commands.setdefault(c.slot, []).append(c)
    truth = {c.slot: c for c in readable(read_command, received['/uav1/isac/truth/jammer'])}
    decisions: dict[int, str] = {}  # the jammer's node's own word on each slot it decided
    for array in received['/diagnostics']:
        for status in array.status:
            figures = {kv.key: kv.value for kv in status.values}
            if status.name.endswith('jammer_node') and 'decision' in figures:
                decisions[int(figures['slot'])] = figures['decision']
    assert sim_counts['slots_flown'] == slots and sim_counts['degraded_slots'] > 0  # each outage counted there
    # Stale shared state is never used: a plan that proposes for the jammer planned against its state
    # of the slot before, and the world's jammer sends what the jammer commanded or, where the
    # command came after the world had flown its slot (the degraded pace does not wait), nothing.
    for slot, plan in plans.items():
        if plan.proposes:
            assert slot - 1 in commands, slot
    late = [s for s, sent in commands.items() if s < slots and truth[s].power_w != sent[0].power_w]
    # Each such slot the world flew without waiting for the command: at the degraded pace, counted.
    assert all(truth[s].power_w == 0.0 for s in late) and len(late) <= sim_counts['degraded_slots'], late
    assert max(t.power_w for t in truth.values()) <= p_max

    # The jammer's node gone: its last state is of slot c; the ISAC planner waits up to
    # link_max_age_slots for the next, then plans alone (the paper's planner, nothing proposed)
    # from slot c + bound + 2 until the jammer is back, each such slot counted; the world's jammer
    # holds, its radio silent from the first slot it had no command for.
    c_last = max(s for s in commands if s <= marks['jammer_back'])
    c_back = min(s for s in commands if s > marks['jammer_back'])
    assert c_last >= marks['jammer_down'] - 1
    waited = [s for s in range(c_last + 2, c_last + bound + 2) if s in plans]
    outage = [s for s in range(c_last + bound + 2, c_back + 1) if s in plans]
    assert waited == [] and len(outage) >= (c_back - c_last - bound) // 2, sorted(plans)
    assert not any(plans[s].proposes for s in outage)
    # Every slot of the outage is planned alone; elsewhere, a slot planned alone is one whose jammer
    # state came too late (on a loaded machine), counted as well.
    alone_before_forgery = sorted(s for s in plans if s < marks['forgery'] and not plans[s].proposes)
    assert set(outage) <= set(alone_before_forgery), (outage, alone_before_forgery)
    # Each slot planned alone is counted; under load a counted slot can end in a hold instead (Bob's
    # prediction late too), which shares no plan; a slot with a joint plan is never counted.
    not_joint = sum(1 for s in range(marks['forgery'] + 2) if not (s in plans and plans[s].proposes))
    assert len(alone_before_forgery) <= stale_before_forgery <= not_joint, (stale_before_forgery, alone_before_forgery)
    assert all(truth[s].power_w == 0.0 for s in range(c_last + 1, c_back))
    # Back: the joint plan again from the slot after its first state, the jammer flying the proposals.
    rejoined = [s for s in range(c_back + 1, marks['forgery'] + 1) if s in plans and plans[s].proposes]
    assert len(rejoined) >= 5, sorted(plans)
    # Each takes the proposal, but where the world flew a slot before the jammer's command came (the
    # degraded pace right after it is back) the jammer is not where the ISAC UAV planned it from, and
    # replans its own blocks.
    replanned = [s for s in rejoined if decisions.get(s) == 'replanned']
    assert all(decisions[s] in ('proposal', 'replanned') for s in rejoined if s in decisions), decisions
    assert all(any(0 < s - m <= 2 for m in late) for s in replanned), (replanned, late)
    assert all(
        np.array_equal(commands[s][0].xy, plans[s].jammer_xy) for s in rejoined if decisions.get(s) == 'proposal'
    )

    # The forgeries: each refused and counted by its reader (the jammer's node, the ISAC planner,
    # the world), none acted on.
    assert (jammer_counts['link_malformed'], jammer_counts['link_invalid']) == (1, 1), jammer_counts
    assert (first_planner_counts['link_malformed'], first_planner_counts['link_invalid']) == (1, 1)
    assert (sim_counts['malformed_jammer_commands'], sim_counts['invalid_jammer_commands']) == (1, 1), sim_counts

    # The ISAC planner gone: the last plan is of slot p; the jammer waits up to link_max_age_slots,
    # then flies alone from slot p + bound + 1, silent, towards Eve as that plan had her, each slot
    # counted; back, it takes the new planner's proposals.
    p_last = max(s for s in plans if s <= marks['planner_back'])
    p_back = min((s for s in plans if s > marks['planner_back']), default=None)
    assert p_back is not None, (marks, sorted(plans))
    assert not [s for s in range(p_last + 1, p_last + bound + 1) if decisions.get(s) == 'alone']
    alone = [s for s in range(p_last + bound + 1, p_back) if s in commands]
    assert len(alone) >= (p_back - p_last - bound) // 2, sorted(commands)
    assert all(decisions[s] == 'alone' and commands[s][0].power_w == 0.0 for s in alone)
    assert not any(commands[s][0].power_w > 0.0 for s in range(p_last + 1, p_back) if s in commands)
    eve, step = plans[p_last].eve_xy, scenario.jammer.v_max_mps * dt
    gaps = [(s, float(np.hypot(*(commands[s][0].xy - eve)))) for s in alone]
    for (_, a), (_, b) in zip(gaps, gaps[1:]):
        assert b <= a + 1e-9 and (a - b >= step - 1e-6 or b < 1e-6), gaps  # its full step, or over her
    new_alone = [s for s, how in decisions.items() if s > marks['jammer_back'] and how == 'alone']
    assert jammer_counts['link_stale'] == len(new_alone)  # every slot flown alone, counted once
    # Back, the jammer takes the new planner's proposals (alone again only where a plan came too late
    # on a loaded machine: silent and counted, as above).
    after = {s: decisions[s] for s in range(p_back + 1, slots) if s in decisions}
    assert sum(how == 'proposal' for how in after.values()) >= len(after) / 2, after
    assert all(commands[s][0].power_w == 0.0 for s, how in after.items() if how == 'alone' and s in commands)
    assert planner_counts['jammer_link_stale'] == 0  # the new planner had the jammer's state from its first slot


@pytest.mark.process
@pytest.mark.parametrize(
    'args, text',
    [
        (['--sim-netns', 'a', '--onboard-netns', 'a', '--jammer-netns', 'b'], 'a jammer run'),
        (['--set', 'jammer.enabled=1', '--sim-netns', 'a', '--onboard-netns', 'a'], '--jammer-netns'),
        (['--set', 'jammer.enabled=1', '--sim-netns', 'a', '--onboard-netns', 'a', '--jammer-netns', 'a'], 'of its own'),
        (['--set', 'jammer.enabled=1', '--sim-netns', 'c', '--onboard-netns', 'a', '--jammer-netns', 'b'], 'one of theirs'),
        (['--set', 'jammer.enabled=1', '--jammer-netns', 'b'], 'goes with --onboard-netns'),
        (['--vehicle', 'jammer'], "a jammer run's"),
        (['--set', 'jammer.enabled=1', '--vehicle', 'jammer', '--sim-netns', 'a', '--onboard-netns', 'a'], 'give --jammer-netns'),
        (['--set', 'jammer.enabled=1', '--vehicle', 'isac', '--jammer-netns', 'b'], 'starts no jammer_node'),
    ],
)  # fmt: skip
def test_run_refuses_a_network_namespace_split_that_does_not_put_each_vehicle_in_its_own(tmp_path, args, text):
    import subprocess

    from procutil import exe

    refused = subprocess.run(
        [exe('isac_bringup', 'run'), '--out', str(tmp_path), '--slots', '3', *args],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert refused.returncode == 2 and text in refused.stderr, refused.stderr
    assert list(tmp_path.iterdir()) == []  # refused before anything is made


@pytest.mark.process
def test_one_run_per_vehicle_on_one_domain_flies_as_one_run_of_both(tmp_path):
    """`run --vehicle isac` and `run --vehicle jammer`, as two hosts would start them (here on one,
    one ROS domain): the ISAC vehicle's run waits for the jammer's node, the two fly the batch
    loop's flight, and the jammer's run ends by itself once it has decided the last slot."""
    import json
    import time

    from procutil import RunProcess, finish_all, unclean_exits

    slots = 30
    isac = RunProcess(tmp_path / 'isac', '--slots', str(slots), '--set', 'jammer.enabled=1', '--vehicle', 'isac')
    # The jammer's host comes up late: the ISAC vehicle's graph is already there, waiting for it
    # (the jammer's run must not take those nodes for a twin of its own).
    sim_log = tmp_path / 'isac' / 'latest' / 'logs' / 'sim_node.log'
    while not (sim_log.is_file() and 'jammer_node to subscribe' in sim_log.read_text(errors='replace')):
        assert isac.proc.poll() is None, isac.output
        time.sleep(0.1)
    jammer = RunProcess(tmp_path / 'jammer', '--slots', str(slots), '--set', 'jammer.enabled=1', '--vehicle', 'jammer')
    finish_all(isac, jammer)
    summary = json.loads((isac.run_dir / 'summary.json').read_text())
    assert unclean_exits(summary) == {} and summary['missing_from_bag'] == {}, summary
    assert 'jammer_node' not in summary['process_exit_codes']  # the other run's
    expected = run_closed_loop(load_scenario(None, {'run.slots': slots, 'jammer.enabled': 1}))
    assert summary['mean_secrecy_mbps'] == pytest.approx(np.mean(expected.secrecy_bps) / 1e6, rel=1e-9)
    assert summary['jammer_mean_power_w'] == pytest.approx(np.mean(expected.jammer_power_w), rel=1e-9, abs=1e-15)
    assert summary['late_or_dropped']['planner_node.jammer_link_stale'] == 0
    assert summary['late_or_dropped']['jammer_node.link_stale'] == 0  # its statuses, in the ISAC run's bag
    theirs = json.loads((jammer.run_dir / 'summary.json').read_text())
    assert theirs['vehicle'] == 'jammer' and theirs['decided_every_slot'] and theirs['last_slot'] == slots - 1
    assert set(theirs['process_exit_codes']) == {'jammer_node'} and theirs['exit_status'] == 0
    assert not (jammer.run_dir / 'bag').exists()
