"""summary.json and plots of one recorded run, computed from its bag alone (no rclpy).

    python -m isac_bringup.summary RUN_DIR [--namespace NS]

writes them again for a run folder of ``run`` (its bag/ and scenario.yaml): for a run whose
``run`` was killed before it could (the bag's metadata.yaml is written first if the recorder did
not get to). What only ``run`` knew, the restarts, is then missing.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from isac_common import jamming
from isac_common.model import link_rates_bps
from isac_common.params import JammerParams
from isac_ros.echo_cloud import MalformedCloud
from isac_ros.link_cloud import read_command
from isac_common.params import SystemParams
from isac_common.cdr import diagnostic_levels
from isac_ros.ros_convert import slot_of_header
from isac_common import counters, topics
from isac_common.slots import DIAGNOSTICS_LEAD, slot_of

from .bag import BagError, FileRead, bag_metadata, ensure_metadata, read_messages, recorded_losses


def _number(text) -> float | None:
    """A figure of a /diagnostics value, or None (values are text, and a bag may hold anything)."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if np.isfinite(value) else None


def _slot(msg, dt: float) -> int:
    return slot_of_header(msg.header, dt)  # decoded bag messages have the fields of the ROS ones


def _xy(msg):
    """(x, y) of a PoseStamped, or of an Odometry's pose."""
    pose = msg.pose if hasattr(msg.pose, 'position') else msg.pose.pose
    return (pose.position.x, pose.position.y)


ERROR_LEVEL = 2  # diagnostic_msgs/DiagnosticStatus.ERROR
STALE_LEVEL = 3  # DiagnosticStatus.STALE: an onboard node's heartbeat while it waits for its inputs
# A node's status for slot n follows the simulator's tick of slot n, but the recorder may get the
# two in either order (other writers, other readers): a status is taken up to this many slots past
# the newest tick recorded before it, and beyond that ignored and counted.
_STATUS_SLACK_SLOTS = 10
# Where summary.json's figures come from: what the reader can trust each for.
FIGURES_FROM = {
    'rates_and_tracking': "the simulator's truth topics and the UAV pose in the bag, the first message of each "
    'slot (later, different ones are counted in conflicting_messages)',
    'late_or_dropped': "the counters the nodes' statuses on /diagnostics claim; /diagnostics is not "
    'authenticated, and statuses stamped beyond the slots flown are ignored (ignored_statuses)',
    'simulator_counted': "sim_node's own counts, written by it to sim_counters.json beside the bag, not sent "
    'over DDS (absent when the simulator did not get to write them)',
}


def _level(status) -> int:
    """A decoded bag message may carry the ``byte`` level as bytes or as an int."""
    level = status.level
    return int.from_bytes(level, 'little') if isinstance(level, (bytes, bytearray)) else int(level)


# The counters of the nodes' /diagnostics that the summary reports (each a running count in its
# node): the simulator's pacing and every refusal of every node, as isac_common.counters names them.
COUNTERS = counters.REPORTED


class _LifeCounters:
    """Running counters over a node's lives: a counter that drops means the node was restarted
    and counts from zero again, so the total is the sum of each life's last value."""

    def __init__(self) -> None:
        self.done: dict[str, int] = {}
        self.life: dict[str, int] = {}

    def see(self, name: str, value: int) -> None:
        if value < self.life.get(name, 0):
            self.done[name] = self.done.get(name, 0) + self.life[name]
        self.life[name] = value

    def totals(self) -> dict[str, int]:
        return {k: self.done.get(k, 0) + v for k, v in self.life.items()}


def restart_report(
    restarts: list[dict],
    clock_log: list[tuple[int, int]],
    reported: dict[str, set[int]],
    last_slot: int,
    lives: dict[str, dict[int, set[int]]] | None = None,
) -> list[dict]:
    """Each restart with the slot it happened in and how many slots the node then missed (slots with
    no diagnostics from it) until it reported again (``back_at_slot``).

    The slot it happened in is the later of two lower bounds: the newest /clock the recorder had
    logged when run saw the death (the recorder's log lags behind the flight, by 20 slots under a
    loaded CI), and the last slot the dead process reported itself (``lives``: node -> the
    process_id in its statuses -> the slots it reported). Without the second (a bag from before
    statuses carried it, a process that died before its first status) the first stands alone."""
    out = []
    for event in restarts:
        died_ns = int(event['died_at_unix_s'] * 1e9)
        lead = DIAGNOSTICS_LEAD.get(event['node'], 0)
        done_by_it = ((lives or {}).get(event['node']) or {}).get(event.get('pid'), set())
        slot = max(
            max((s for log_ns, s in clock_log if log_ns <= died_ns), default=0),
            max((s - lead for s in done_by_it), default=0),
        )
        seen = reported.get(event['node'], set())
        back = min((s - lead for s in seen if s - lead > slot), default=None)
        end = back if back is not None else last_slot + 1
        missed = sum(1 for n in range(slot + 1, end) if n + lead not in seen)
        out.append(
            {
                'node': event['node'],
                'slot': slot,
                'slots_missed': missed,
                'back_at_slot': back,
                'exit_code': event['exit_code'],
                'restart': event['restart'],
                'stalled': bool(event.get('stalled', False)),
            }
        )
    return out


def bag_namespace(bag: pathlib.Path, namespace: str | None = None) -> str:
    """The namespace whose flight to read from a bag: ``namespace`` if given, else the one
    namespace the bag's topics of the contract are in ('/' for a graph run without one)."""
    if namespace is not None:
        return topics.normalise_namespace(namespace)
    names = [
        entry['topic_metadata']['name']
        for entry in bag_metadata(bag)['rosbag2_bagfile_information']['topics_with_message_count']
    ]
    found = topics.namespaces_in(names)
    if len(found) > 1:
        raise BagError(
            f'{bag} holds the topics of several namespaces ({", ".join(sorted(found))}): name the one to read'
        )
    return found.pop() if found else '/'


def _contract_topic(topic: str, namespace: str) -> topics.Topic | None:
    """The contract topic a bag topic is, if it belongs to ``namespace``'s flight. A global topic
    under its global name belongs to every flight (the statuses on /diagnostics are told apart by
    their names); run --namespace remaps /clock into the namespace."""
    found = topics.split(topic)
    if found is None:
        return None
    ns, contract_topic = found
    return contract_topic if ns == namespace or (contract_topic.is_global and ns == '/') else None


def summarize(
    bag: pathlib.Path,
    system: SystemParams,
    out_dir: pathlib.Path,
    restarts: list[dict] | None = None,
    namespace: str | None = None,
    jammer: JammerParams | None = None,
) -> dict:
    """summary.json and plots of the flight of ``namespace`` (default: the bag's only one); with
    ``jammer`` (jammer.enabled) its rates count the jammer's noise where the world had it
    (isac/truth/jammer)."""
    dt = system.slot_s
    namespace = bag_namespace(bag, namespace)
    jammer_truth_topic = topics.TRUTH_JAMMER.resolved(namespace)
    jammer_truth: dict[int, tuple[float, float, float]] = {}
    node_of = {topics.node_key(namespace, name): name for name in topics.NODES}
    if jammer is not None:  # the jammer vehicle's node, in its own namespace
        node_of[topics.node_key(jammer.namespace, topics.JAMMER)] = topics.JAMMER
    poses, truth, state, eve, eve_path, waypoints, eve_track = {}, {}, {}, {}, {}, {}, {}
    solve_times, iterations, counters = [], [], _LifeCounters()
    counts: dict[str, int] = {}
    clock_log: list[tuple[int, int]] = []
    reported: dict[str, set[int]] = {}
    lives: dict[str, dict[int, set[int]]] = {}  # node -> process_id -> the slots that process reported
    failsafe_slots = set()
    reports: list[FileRead] = []
    # Whatever the bag holds is summarised: a damaged or cut-short bag gives a summary of what is
    # readable, with the damage listed, never a traceback.
    conflicting: dict[str, int] = {}  # topic -> later messages of a slot that differ from its first
    every_slot: dict[str, set[int]] = {}  # a topic of topics.EVERY_SLOT, or a node's statuses -> slots held
    ignored_statuses = 0  # statuses stamped beyond any slot the simulator had published

    def first(table: dict, slot: int, value, topic: str) -> None:
        """The first message of a slot stands, as in the nodes' inboxes: a second writer on a
        topic cannot rewrite the flight after the fact; each differing repeat is counted."""
        if slot not in table:
            table[slot] = value
        elif table[slot] != value:
            conflicting[topic] = conflicting.get(topic, 0) + 1

    def small_enough(topic: str, cdr: bytes) -> bool:
        return (
            not topic.endswith(topics.DIAGNOSTICS.name)
            or diagnostic_levels(cdr, topics.DIAGNOSTICS_MAX_STATUSES) is not None
        )

    for topic, _, log_ns, msg, _ in read_messages(bag, allow_truncated=True, reports=reports, decode_if=small_enough):
        counts[topic] = counts.get(topic, 0) + 1
        kind = _contract_topic(topic, namespace)
        if jammer is not None and topic == jammer_truth_topic and msg is not None:
            try:
                command = read_command(msg, dt)
            except MalformedCloud:
                continue
            first(jammer_truth, command.slot, command.row(), topic)
            continue
        if msg is None:
            ignored_statuses += 1  # an array of more statuses than any node sends: not decoded
            continue
        if kind in topics.EVERY_SLOT:
            every_slot.setdefault(topic, set()).add(_slot(msg, dt))
        if kind is topics.CLOCK:
            clock_log.append((log_ns, slot_of(msg.clock.sec + msg.clock.nanosec * 1e-9, dt)))
        elif kind is topics.UAV_POSE:
            first(poses, _slot(msg, dt), _xy(msg), topic)
        elif kind is topics.TRUTH_BOB:
            first(truth, _slot(msg, dt), _xy(msg), topic)
        elif kind is topics.BOB_STATE:
            first(state, _slot(msg, dt), _xy(msg), topic)
        elif kind is topics.WAYPOINT:
            first(waypoints, _slot(msg, dt), _xy(msg), topic)
        elif kind is topics.TRUTH_EVE:
            first(eve, _slot(msg, dt), _xy(msg), topic)
        elif kind is topics.EVE_STATE:  # eve_source: tracked
            first(eve_track, _slot(msg, dt), (_xy(msg), msg.child_frame_id == 'eve'), topic)
        elif kind is topics.EVE_PATH and not eve_path:
            eve_path = {_slot(p, dt): _xy(p) for p in msg.poses}
        elif kind is topics.DIAGNOSTICS:
            newest_clock = clock_log[-1][1] if clock_log else 0
            for status in msg.status:
                name = node_of.get(status.name)
                if name is None:
                    continue  # another UAV's node (or no node of ours) on the global topic
                # In the bag, whether or not its figures are taken below (a status can come after
                # its slot's tick in the bag, or with no tick at all where /clock lost its ticks).
                every_slot.setdefault(f'{topics.DIAGNOSTICS.name} {name}', set()).add(_slot(msg, dt))
                if _slot(msg, dt) > newest_clock + DIAGNOSTICS_LEAD.get(name, 0) + _STATUS_SLACK_SLOTS:
                    ignored_statuses += 1  # from a slot not yet flown: no node of ours sent it
                    continue
                values = {kv.key: kv.value for kv in status.values}
                if _level(status) != STALE_LEVEL:  # a STALE status: alive, but no slot done
                    reported.setdefault(name, set()).add(_slot(msg, dt))
                    pid = _number(values.get('process_id'))
                    if pid is not None:
                        lives.setdefault(name, {}).setdefault(int(pid), set()).add(_slot(msg, dt))
                if name == topics.PLANNER and _number(values.get('solve_time_s')) is not None:
                    solve_times.append(_number(values['solve_time_s']))
                    iterations.append(_number(values.get('iterations')) or 0)
                if name == topics.PLANNER and _level(status) == ERROR_LEVEL:
                    failsafe_slots.add(_slot(msg, dt))
                for key, value in values.items():
                    if key in COUNTERS and _number(value) is not None:
                        counters.see(f'{name}.{key}', int(_number(value)))
    # Eve's leakage comes from the simulator's truth. Only a bag recorded before /isac/truth/eve
    # existed falls back to the first Eve path it holds.
    eve = eve or eve_path
    slots = sorted(set(poses) & set(truth) & set(eve) & (set(jammer_truth) if jammer is not None else set(poses)))
    q = np.array([poses[n] for n in slots])
    b = np.array([truth[n] for n in slots])
    w = np.array([eve[n] for n in slots])
    if not slots:
        rate_bob, rate_eve, secrecy = np.full(0, np.nan), np.full(0, np.nan), np.full(0, np.nan)
    elif jammer is not None:
        j = np.array([jammer_truth[n] for n in slots])
        rate_bob, rate_eve, secrecy = jamming.link_rates_bps(system, jammer, q, b, w, j[:, :2], j[:, 2])
    else:
        rate_bob, rate_eve, secrecy = link_rates_bps(system, q, b, w)
    tracked = [n for n in slots if n in state]
    err = np.array([np.hypot(state[n][0] - truth[n][0], state[n][1] - truth[n][1]) for n in tracked])
    eve_tracked = [n for n in sorted(eve_track) if n in eve]
    eve_err = np.array([np.hypot(*np.subtract(eve_track[n][0], eve[n])) for n in eve_tracked])
    st = np.array(solve_times) if solve_times else np.array([np.nan])
    flown = sorted(poses)
    last_slot = flown[-1] if flown else 0

    def mean(values):
        return float(np.mean(values)) if len(values) else None

    simulator_counted = _simulator_counted(bag.parent / SIM_COUNTERS_FILE)
    # The simulator's own count of the slots it flew, where it wrote one: a bag that lacks the end
    # of the flight cannot say how long the flight was.
    sim_last = (simulator_counted or {}).get('slots_flown', 0) - 1
    bag_last = max([last_slot] + [s for _, s in clock_log])
    bag_problems = {str(r.path.name): r.problems() for r in reports if r.problems()}
    recording_lost, lost_problem = recording_losses(bag, dt)
    if lost_problem is not None:
        bag_problems.setdefault('metadata.yaml', []).append(lost_problem)
    for name, problems in bag_problems.items():  # a file cut short where the disk refused it: say so
        refusals = sorted(
            {
                cause
                for entry in recording_lost.values()
                for cause in entry['causes']
                if cause.startswith(f'not written: {name}: ')
            }
        )
        problems += [f'the recorder stopped writing it ({cause[len("not written: ") :]})' for cause in refusals]
    summary = {
        'slots': len(slots),
        'mean_rate_bob_mbps': mean(rate_bob / 1e6),
        'mean_rate_eve_mbps': mean(rate_eve / 1e6),
        'mean_secrecy_mbps': mean(secrecy / 1e6),
        'fraction_positive_secrecy': mean(secrecy > 0),
        'tracking_rmse_m': float(np.sqrt(np.mean(err**2))) if len(err) else None,
        # Eve's track against her truth, when she was tracked (isac/eve/state in the bag).
        'eve_tracking_rmse_m': float(np.sqrt(np.mean(eve_err**2))) if len(eve_err) else None,
        'eve_tracking_median_error_m': float(np.median(eve_err)) if len(eve_err) else None,
        'eve_track_usable_fraction': mean([eve_track[n][1] for n in eve_tracked]),
        'planner_solve_time_ms': {
            'median': float(np.median(st) * 1e3),
            'p99': float(np.percentile(st, 99) * 1e3),
            'max': float(np.max(st) * 1e3),
        },
        'planner_sca_iterations_mean': float(np.mean(iterations)) if iterations else None,
        'late_or_dropped': counters.totals(),
        'slots_without_waypoint': sum(1 for n in flown[1:] if n not in waypoints),
        'planner_failsafe_slots': len(failsafe_slots),
        'namespace': namespace,
        # jammer.enabled: the jammer's mean power over the slots summarised (None without one).
        'jammer_mean_power_w': mean([jammer_truth[n][2] for n in slots]) if jammer is not None else None,
        'restarts': restart_report(restarts or [], clock_log, reported, last_slot, lives),
        'messages_per_topic': counts,
        'bag_problems': bag_problems,
        'recording_lost': recording_lost,
        'missing_from_bag': missing_slots(every_slot, sim_last if sim_last >= 0 else bag_last),
        'conflicting_messages': conflicting,
        'ignored_statuses': ignored_statuses,
        'simulator_counted': simulator_counted,
        'figures_from': FIGURES_FROM,
    }
    (out_dir / 'summary.json').write_text(json.dumps(summary, indent=2))
    if not slots:
        return summary  # nothing to plot
    _plots(
        out_dir,
        q,
        b,
        w,
        np.array([state[n] for n in tracked]),
        np.array(slots),
        rate_bob,
        rate_eve,
        secrecy,
        np.array(tracked),
        err,
        system,
    )
    return summary


SIM_COUNTERS_FILE = 'sim_counters.json'  # beside the bag: where run has sim_node write its own counts


def slot_spans(slots: list[int]) -> list[list[int]]:
    """Sorted slots as runs of consecutive ones, [first, last] each: [1, 2, 3, 7] -> [[1, 3], [7, 7]]."""
    spans: list[list[int]] = []
    for n in slots:
        if spans and n == spans[-1][1] + 1:
            spans[-1][1] = n
        else:
            spans.append([n, n])
    return spans


def missing_slots(held: dict[str, set[int]], last_slot: int) -> dict[str, dict]:
    """Per topic that carries a message every slot (or per node's statuses), the slots the bag
    lacks between the topic's first message and ``last_slot``, the last slot flown: their count
    and spans. Whatever the cause (a node down, a loss the recorder counted, messages unacknowledged
    at the stop), every slot missing is in it; the other fields of the summary say why."""
    out = {}
    # A graph run flies at most EVE_PATH_MAX_POSES slots (run refuses a longer one): a forged stamp
    # far before slot 0 or a count far beyond cannot make this walk billions of slots.
    last_slot = min(last_slot, topics.EVE_PATH_MAX_POSES)
    for name, slots in sorted(held.items()):
        missing = [n for n in range(max(0, min(slots)), last_slot + 1) if n not in slots]
        if missing:
            out[name] = {'slots': len(missing), 'spans': slot_spans(missing)}
    return out


def missing_text(missing: dict[str, dict], spans_shown: int = 3) -> str:
    """One line for summary.json's missing_from_bag: each topic with its count and first spans."""

    def spans(entry: dict) -> str:
        shown = [f'{a}' if a == b else f'{a}-{b}' for a, b in entry['spans'][:spans_shown]]
        return ', '.join(shown) + (', ...' if len(entry['spans']) > spans_shown else '')

    return 'the bag lacks ' + '; '.join(
        f'{name}: {entry["slots"]} slot{"s" if entry["slots"] != 1 else ""} ({spans(entry)})'
        for name, entry in missing.items()
    )


def recording_losses(bag: pathlib.Path, dt: float) -> tuple[dict, str | None]:
    """What the recorder received but could not keep, per topic, with the slots it spans (its
    receive times on the simulated clock), and a problem with the record itself, if any."""
    try:
        lost = recorded_losses(bag)
    except BagError as exc:
        return {}, str(exc)

    def slot(stamp_ns):
        return None if stamp_ns is None else round(stamp_ns * 1e-9 / dt)

    return {
        topic: {
            'messages': entry['messages'],
            'causes': entry['causes'],
            'slots': [slot(entry['first_stamp_ns']), slot(entry['last_stamp_ns'])],
        }
        for topic, entry in lost.items()
    }, None


def _simulator_counted(path: pathlib.Path) -> dict | None:
    """sim_node's counts from its own file (bounded and checked: it is a file like any other)."""
    try:
        if path.stat().st_size > 64 * 1024:
            return None
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict):
        return None
    return {str(k): v for k, v in data.items() if isinstance(v, int) and not isinstance(v, bool)}


def _plots(out_dir, q, b, w, est, slots, rate_bob, rate_eve, secrecy, tracked, err, system) -> None:
    from isac_experiments.plots import finish, plt

    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(b[:, 0], b[:, 1], 'g-', label='Bob (truth)')
    if len(est):
        ax.plot(est[:, 0], est[:, 1], 'g:', lw=1, label='Bob (EKF estimate)')
    ax.plot(w[:, 0], w[:, 1], 'r-', label='Eve (known path)')
    ax.plot(q[:, 0], q[:, 1], 'b-', label='UAV')
    for arr, color in ((b, 'g'), (w, 'r'), (q, 'b')):
        ax.plot(*arr[0], color + 'o')
    finish(
        fig,
        ax,
        out_dir / 'trajectories.png',
        xlabel='x [m]',
        ylabel='y [m]',
        equal=True,
        title='Trajectories (start marked with a dot)',
    )
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    t = slots * system.slot_s
    ax1.plot(t, rate_bob / 1e6, label="Bob's rate $R_b$")
    ax1.plot(t, rate_eve / 1e6, label="Eve's rate $R_w$")
    ax1.plot(t, secrecy / 1e6, label='secrecy rate $[R_b - R_w]^+$')
    ax1.set_ylabel('rate [Mbit/s]')
    ax1.grid(True, alpha=0.3)
    ax1.legend()
    ax2.plot(tracked * system.slot_s, err)
    ax2.set_xlabel('time [s]')
    ax2.set_ylabel('tracking error [m]')
    ax2.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_dir / 'rates.png', dpi=120)
    plt.close(fig)


def tracking_errors(bag: pathlib.Path, slot_s: float, namespace: str | None = None) -> dict[int, float]:
    """Per slot, the distance between the tracker's x[n] (isac/bob/state) and Bob's truth."""
    namespace = bag_namespace(bag, namespace)
    state_topic, truth_topic = topics.BOB_STATE.resolved(namespace), topics.TRUTH_BOB.resolved(namespace)
    state, truth = {}, {}
    for topic, _, _, msg, _ in read_messages(bag, [state_topic, truth_topic]):
        (state if topic == state_topic else truth)[_slot(msg, slot_s)] = _xy(msg)
    return {n: float(np.hypot(state[n][0] - truth[n][0], state[n][1] - truth[n][1])) for n in state if n in truth}


def window_rmse(errors: dict[int, float], first: int, window: int) -> float:
    values = [errors[n] for n in range(first, first + window) if n in errors]
    return float(np.sqrt(np.mean(np.square(values)))) if values else float('inf')


def recovery_slot(
    errors: dict[int, float], normal: dict[int, float], after: int, last: int, window: int, factor: float = 2.0
) -> int | None:
    """The first slot at or after ``after`` from which the tracking RMSE over every following window
    (a tracking period, say) stays within ``factor`` times the fault-free run's over the same window;
    None if it never does before ``last``. A slot the tracker did not report counts as not recovered."""
    starts = range(after, last - window + 2)
    ok = [window_rmse(errors, k, window) <= factor * window_rmse(normal, k, window) for k in starts]
    for i, k in enumerate(starts):
        if all(ok[i:]):
            return k
    return None


def main(argv: list[str] | None = None) -> int:
    import argparse
    import sys
    from isac_common.params import ParameterError

    parser = argparse.ArgumentParser(
        prog='python -m isac_bringup.summary', description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument('run_dir', type=pathlib.Path, help='a run folder of run (OUT/<date-time>, or OUT/latest)')
    parser.add_argument('--namespace', default=None, help="the flight to read (default: the bag's only one)")
    options = parser.parse_args(argv)
    from isac_sim.world import load_scenario

    try:
        scenario = load_scenario(options.run_dir / 'scenario.yaml')
        if ensure_metadata(options.run_dir / 'bag'):
            print(
                f'warning: {options.run_dir}/bag was not closed; metadata.yaml written from its storage files',
                file=sys.stderr,
            )
        jammer = scenario.jammer if scenario.jammer.enabled else None
        namespace = options.namespace
        if jammer is not None and namespace is None:  # two vehicles: the ISAC UAV's flight is the run's
            namespace = jammer.isac_namespace
        summary = summarize(
            options.run_dir / 'bag', scenario.system, options.run_dir, namespace=namespace, jammer=jammer
        )
    except (BagError, ParameterError, FileNotFoundError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(
        f'wrote {options.run_dir}/summary.json ({summary["slots"]} slots; the restarts are not in the bag, only run '
        'knew them)'
    )
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
