"""The two-host split: sim_node and the recorder in one network namespace, the onboard nodes in
another, joined by a veth pair whose addresses exist only inside them. DDS discovers across that
link alone (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET inside the namespaces) and carries the data over
UDP (no shared memory), as between an onboard computer and a ground station.

Needs root (CI runs as root); skipped with the reason where namespaces cannot be made. Every
namespace and link made here is deleted again."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess

import pytest

from procutil import RunProcess, bag_by_slot, child_pids, finish_all, last_rmse, xy

pytestmark = pytest.mark.process

SLOTS = 100
# TEST-NET-1 (RFC 5737): reserved for documentation, routed nowhere; here it exists only on the
# veth pair inside the two namespaces.
SIM_ADDR, ONBOARD_ADDR = '192.0.2.1', '192.0.2.2'


def ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(['ip', *args], capture_output=True, text=True, timeout=30)


@contextlib.contextmanager
def two_hosts():
    if os.geteuid() != 0:
        pytest.skip('network namespaces need root')
    tag = str(os.getpid())
    sim_ns, onboard_ns, sim_if, onboard_if = f'isac-s{tag}', f'isac-o{tag}', f'vs{tag}', f'vo{tag}'
    made = []
    try:
        steps = [
            ('netns', 'add', sim_ns),
            ('netns', 'add', onboard_ns),
            ('link', 'add', sim_if, 'type', 'veth', 'peer', 'name', onboard_if),
            ('link', 'set', sim_if, 'netns', sim_ns),
            ('link', 'set', onboard_if, 'netns', onboard_ns),
        ]
        for ns, dev, addr in ((sim_ns, sim_if, SIM_ADDR), (onboard_ns, onboard_if, ONBOARD_ADDR)):
            steps += [
                ('-n', ns, 'addr', 'add', f'{addr}/24', 'dev', dev),
                ('-n', ns, 'link', 'set', 'lo', 'up'),
                ('-n', ns, 'link', 'set', dev, 'up'),
                ('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', dev),
            ]  # discovery's multicast
        for step in steps:
            result = ip(*step)
            if result.returncode != 0:
                pytest.skip(f"cannot build the two-host split: 'ip {' '.join(step)}': {result.stderr.strip()}")
            if step[:2] == ('netns', 'add'):
                made.append(step[2])
        yield sim_ns, onboard_ns, sim_if
    finally:
        for ns in made:  # deleting a namespace deletes the veth end inside it, and so the pair
            ip('netns', 'del', ns)


def link_bytes(ns: str, dev: str) -> int:
    stats = json.loads(ip('-n', ns, '-s', '-j', 'link', 'show', dev).stdout)[0]['stats64']
    return stats['rx']['bytes'] + stats['tx']['bytes']


@pytest.fixture(scope='module')
def loopback(tmp_path_factory):
    out = tmp_path_factory.mktemp('loopback')
    run = RunProcess(out, '--slots', str(2 * SLOTS))
    assert run.finish() == 0, run.output
    return out / 'latest' / 'bag'


def flown(by_slot, slots: int) -> dict:
    """Where the UAV was, was sent and where Bob was predicted, over the first ``slots`` slots (a
    longer run of the same seed flies the same first slots)."""
    return {
        topic: {n: xy(m[0]).tolist() for n, m in by_slot[topic].items() if n < slots}
        for topic in ('/isac/uav/pose', '/isac/uav/waypoint', '/isac/bob/predicted')
    }


@pytest.mark.slow
@pytest.mark.parametrize('mode', [[], ['--realtime']], ids=['lockstep', 'realtime'])
def test_the_split_graph_flies_as_on_loopback(tmp_path, loopback, mode):
    with two_hosts() as (sim_ns, onboard_ns, sim_if):
        before = link_bytes(sim_ns, sim_if)
        run = RunProcess(
            tmp_path,
            '--slots',
            str(SLOTS),
            '--sim-netns',
            sim_ns,
            '--onboard-netns',
            onboard_ns,
            *mode,
        )
        assert run.finish() == 0, run.output
        carried = link_bytes(sim_ns, sim_if) - before
    summary = json.loads((run.run_dir / 'summary.json').read_text())
    assert carried > 100_000  # the graph's traffic went across the link (about 1 KB a message)
    ours, theirs = flown(bag_by_slot(run.run_dir / 'bag'), SLOTS), flown(bag_by_slot(loopback), SLOTS)
    late = summary['late_or_dropped']['sim_node.late_slots']
    if not mode:
        assert late == 0 and ours == theirs  # lockstep waits for every waypoint: the same flight
        return
    # In real time a loaded machine may deliver a waypoint late (the UAV then holds): the flight is
    # the loopback one up to the first slot where it parts, and it parts only where a late one was counted.
    poses, want = ours['/isac/uav/pose'], theirs['/isac/uav/pose']
    parted = next((n for n in range(SLOTS) if poses.get(n) != want.get(n)), None)
    assert (parted is None) == (late == 0), (parted, late)
    for topic in ours:
        assert {n: v for n, v in ours[topic].items() if parted is None or n < parted - 1} == {
            n: v for n, v in theirs[topic].items() if parted is None or n < parted - 1
        }, topic


@pytest.mark.slow
def test_a_tracker_killed_on_the_onboard_side_recovers_across_the_link(tmp_path, loopback):
    with two_hosts() as (sim_ns, onboard_ns, _):
        run = RunProcess(
            tmp_path,
            '--slots',
            str(2 * SLOTS),
            '--sim-netns',
            sim_ns,
            '--onboard-netns',
            onboard_ns,
            '--lockstep-timeout-s',
            '1',
            '--respawn-delay-s',
            '3',
        )
        run.wait_for('sim: slot 50/')
        run.kill_child('tracker_node')
        assert run.finish() == 0, run.output
    summary = json.loads((run.run_dir / 'summary.json').read_text())
    assert summary['slots'] == 2 * SLOTS and [r['node'] for r in summary['restarts']] == ['tracker_node']
    assert summary['late_or_dropped']['sim_node.degraded_slots'] > 0
    assert last_rmse(run.run_dir / 'bag', 2 * SLOTS, 40) <= 2.0 * last_rmse(loopback, 2 * SLOTS, 40)


@pytest.mark.slow
def test_a_lossy_delayed_link_where_netem_exists(tmp_path):
    """20 ms delay and 5 % loss on the link, in real time: reports the fraction of waypoints on time.
    This kernel may have no netem qdisc; then the test says so and is skipped."""
    with two_hosts() as (sim_ns, onboard_ns, sim_if):
        result = ip(
            'netns', 'exec', sim_ns, 'tc', 'qdisc', 'add', 'dev', sim_if, 'root', 'netem', 'delay', '20ms', 'loss', '5%'
        )
        if result.returncode != 0:
            pytest.skip(f'no netem here: tc says {result.stderr.strip()!r}; delay and loss cannot be injected')
        run = RunProcess(
            tmp_path,
            '--slots',
            str(SLOTS),
            '--sim-netns',
            sim_ns,
            '--onboard-netns',
            onboard_ns,
            '--realtime',
        )
        assert run.finish() == 0, run.output
    summary = json.loads((run.run_dir / 'summary.json').read_text())
    late = summary['late_or_dropped']['sim_node.late_slots']
    print(f'20 ms delay, 5 % loss: {1 - late / (SLOTS - 1):.1%} of waypoints on time')
    assert summary['slots'] == SLOTS


# A jammer run's two vehicles (issue 28): the ISAC vehicle's nodes in one network namespace, the
# jammer's jammer_node in the other, the simulator and recorder with either; the same two
# namespaces and veth link as above.
JAMMER_SLOTS = 60
JAMMER_RUN = ('--set', 'jammer.enabled=1')
VEHICLE_TOPICS = ('/uav1/isac/uav/pose', '/uav2/isac/uav/pose', '/uav2/isac/uav/waypoint', '/uav1/isac/uav/waypoint')


def both_flown(bag, slots: int) -> dict:
    by_slot = bag_by_slot(bag)
    return {topic: {n: xy(m[0]).tolist() for n, m in by_slot[topic].items() if n < slots} for topic in VEHICLE_TOPICS}


@pytest.fixture(scope='module')
def jammer_loopback(tmp_path_factory):
    out = tmp_path_factory.mktemp('jammer-loopback')
    run = RunProcess(out, '--slots', str(JAMMER_SLOTS), *JAMMER_RUN)
    assert run.finish() == 0, run.output
    return out / 'latest' / 'bag'


@pytest.mark.parametrize('sim_with', ['isac', 'jammer'])
def test_two_vehicles_in_two_network_namespaces_fly_as_on_loopback(tmp_path, jammer_loopback, sim_with):
    """Each vehicle in a network namespace of its own, the simulator with either: in lockstep the
    same flight of both UAVs as on loopback, every message across the link."""
    with two_hosts() as (isac_ns, jammer_ns, _):
        sim_ns = isac_ns if sim_with == 'isac' else jammer_ns
        run = RunProcess(
            tmp_path,
            '--slots',
            str(JAMMER_SLOTS),
            *JAMMER_RUN,
            '--sim-netns',
            sim_ns,
            '--onboard-netns',
            isac_ns,
            '--jammer-netns',
            jammer_ns,
        )
        run.wait_for('sim: slot 0/')
        # Each process in its vehicle's namespace, as the kernel has it.
        where = {
            name: ip('netns', 'identify', str(pid)).stdout.strip() for name, pid in child_pids(run.proc.pid).items()
        }
        assert where == {
            'sim_node': sim_ns,
            'record': sim_ns,
            'sensing_node': isac_ns,
            'tracker_node': isac_ns,
            'planner_node': isac_ns,
            'jammer_node': jammer_ns,
        }, where
        # Every process in its own vehicle's namespace (above) is what puts the link's traffic on the
        # veth: a byte count of it would not tell, as discovery's multicast alone crosses it.
        assert run.finish() == 0, run.output
    summary = json.loads((run.run_dir / 'summary.json').read_text())
    assert summary['late_or_dropped']['planner_node.jammer_link_stale'] == 0
    assert summary['late_or_dropped']['jammer_node.link_stale'] == 0
    assert both_flown(run.run_dir / 'bag', JAMMER_SLOTS) == both_flown(jammer_loopback, JAMMER_SLOTS)


def test_the_jammer_vehicle_cut_off_each_flies_alone_and_they_rejoin(tmp_path):
    """The jammer vehicle's namespace cut off (its link down for 4 s from slot 50, then up): the
    ISAC UAV plans alone (the paper's planner, nothing proposed), each such slot counted as
    jammer_link_stale on /diagnostics; the world's jammer falls silent; back, the two plan jointly
    again. The run flies every slot and ends cleanly."""
    import time

    from isac_bringup.bag import read_messages
    from isac_ros.link_cloud import read_command, read_plan
    from procutil import unclean_exits

    slots = 150
    with two_hosts() as (isac_ns, jammer_ns, isac_if):
        run = RunProcess(
            tmp_path,
            '--slots',
            str(slots),
            *JAMMER_RUN,
            '--sim-netns',
            isac_ns,
            '--onboard-netns',
            isac_ns,
            '--jammer-netns',
            jammer_ns,
            '--lockstep-timeout-s',
            '1',
        )
        run.wait_for('sim: slot 50/')
        assert ip('-n', isac_ns, 'link', 'set', 'dev', isac_if, 'down').returncode == 0
        time.sleep(4.0)  # the fault's length, not a wait for readiness
        assert ip('-n', isac_ns, 'link', 'set', 'dev', isac_if, 'up').returncode == 0
        ip('-n', isac_ns, 'route', 'replace', '224.0.0.0/4', 'dev', isac_if)  # down took discovery's route with it
        assert run.finish() == 0, run.output
    summary = json.loads((run.run_dir / 'summary.json').read_text())
    assert summary['slots'] == slots and unclean_exits(summary) == {}, summary
    counted = summary['late_or_dropped']
    assert counted['sim_node.degraded_slots'] > 0
    plans, truth = {}, {}
    for topic, _, _, msg, _ in read_messages(run.run_dir / 'bag', ['/uav1/link/plan', '/uav1/isac/truth/jammer']):
        if topic == '/uav1/link/plan':
            plan = read_plan(msg, 0.1)
            plans[plan.slot] = plan
        else:
            command = read_command(msg, 0.1)
            truth[command.slot] = command
    alone = sorted(s for s, p in plans.items() if not p.proposes)
    # Planned alone over the cut only, every such slot counted; jointly before it and after it.
    # Each slot planned alone is counted (a counted slot that ended in a hold shares no plan).
    stale = counted['planner_node.jammer_link_stale']
    assert len(alone) >= 5 and len(alone) <= stale <= slots - sum(p.proposes for p in plans.values()), (alone, counted)
    assert all(plans[s].proposes for s in range(1, 50)) and all(plans[s].proposes for s in range(slots - 20, slots))
    # The world's jammer: silent while its commands were cut off, sending again once they came.
    assert all(truth[s].power_w == 0.0 for s in alone)
    assert max(truth[s].power_w for s in range(slots - 20, slots)) > 0.0


def test_one_run_per_vehicle_each_in_its_network_namespace_flies_as_on_loopback(tmp_path, jammer_loopback):
    """The two-host fleet: `run --vehicle isac` with the simulator in the ISAC vehicle's network
    namespace, `run --vehicle jammer` in the jammer's, the link between them the only way across:
    the loopback flight of both UAVs, and the jammer's run ends by itself."""
    with two_hosts() as (isac_ns, jammer_ns, _):
        common = ('--slots', str(JAMMER_SLOTS), *JAMMER_RUN)
        isac = RunProcess(
            tmp_path / 'isac', *common, '--vehicle', 'isac', '--sim-netns', isac_ns, '--onboard-netns', isac_ns
        )
        jammer = RunProcess(tmp_path / 'jammer', *common, '--vehicle', 'jammer', '--jammer-netns', jammer_ns)
        finish_all(isac, jammer)
    assert json.loads((jammer.run_dir / 'summary.json').read_text())['decided_every_slot']
    assert both_flown(isac.run_dir / 'bag', JAMMER_SLOTS) == both_flown(jammer_loopback, JAMMER_SLOTS)
