"""The topic contract: every topic of the graph defined once, with its name, type, QoS, who
publishes it and who subscribes to it. Every node, the recorder, the replayer, the summary, the
simulator's readiness check, the topic table of docs/topics.md and the SROS2 policy are derived from it.

Names are relative (ROS convention), so that a namespace moves the whole graph: under
``__ns:=/uav1`` the pose is ``/uav1/isac/uav/pose``. ``/clock`` and ``/diagnostics`` are global,
as ROS expects (``run --namespace`` remaps ``/clock`` into the namespace, because every ``run``
brings a simulated world, and so a time, of its own; see docs/fleet.md).

No rclpy here: the summary reads bags with this module alone. ``qos`` names a profile of
:mod:`isac_ros.qos`.
"""

from __future__ import annotations

import dataclasses
import importlib
import re
from dataclasses import dataclass

from .eve_cloud import CLOUD_POINTS

# The QoS of each kind of topic, as rmw names its policies (rosbag2 metadata writes them so).
QOS_POLICIES = {
    # Per-slot data: reliable, with room for a burst of slots (lockstep runs as fast as it can), and
    # transient local: a subscription that matches a publisher a moment late (discovery at start-up
    # is not simultaneous) still gets the slots it missed. Losing one would stall the lockstep loop
    # until the simulator's timeout; the slot inboxes drop any repeat.
    'slot': {'history': 'keep_last', 'depth': 200, 'reliability': 'reliable', 'durability': 'transient_local'},
    # Published once and needed by late joiners: Eve's known path.
    'latched': {'history': 'keep_last', 'depth': 1, 'reliability': 'reliable', 'durability': 'transient_local'},
    # The simulator's clock: depth 1, so that a node that (re)starts learns the current slot at
    # once, and never an old one from a history of clocks first.
    'clock': {'history': 'keep_last', 'depth': 1, 'reliability': 'reliable', 'durability': 'transient_local'},
}

SIM = 'sim_node'
# Each node of the graph sends one status a DiagnosticArray; a few more leave room for someone
# else's node. An array with more is refused unread, by the simulator and by the run summary: a
# flood of large arrays must not slow the loop or the summary.
DIAGNOSTICS_MAX_STATUSES = 8
SENSING = 'sensing_node'
TRACKER = 'tracker_node'
PLANNER = 'planner_node'
ONBOARD = (SENSING, TRACKER, PLANNER)
NODES = (SIM,) + ONBOARD
# The jammer vehicle's onboard node (jammer.enabled): in its own namespace (jammer.namespace).
JAMMER = 'jammer_node'
# Which vehicle's namespace a topic lives in.
ISAC_VEHICLE, JAMMER_VEHICLE = 'isac', 'jammer'


@dataclass(frozen=True)
class Topic:
    name: str  # relative to the node's namespace, or global when it starts with '/'
    type_name: str  # 'pkg/msg/Type'
    qos: str  # 'slot', 'latched' or 'clock' (isac_ros.qos.PROFILES)
    publishers: tuple[str, ...]
    subscribers: tuple[str, ...]
    meaning: str
    # The vehicle whose namespace holds it (a jammer run's topics of the jammer vehicle: 'jammer').
    vehicle: str = ISAC_VEHICLE

    @property
    def is_global(self) -> bool:
        return self.name.startswith('/')

    def resolved(self, namespace: str = '/') -> str:
        """The absolute name of this topic for a node in ``namespace``."""
        if self.is_global:
            return self.name
        ns = normalise_namespace(namespace)
        return f'{ns.rstrip("/")}/{self.name}'

    def message_class(self):
        return message_class(self.type_name)

    def at(self, namespace: str) -> Topic:
        """This topic named absolutely in ``namespace``: how a node reaches another vehicle's topic."""
        return dataclasses.replace(self, name=self.resolved(namespace))


CLOCK = Topic(
    '/clock',
    'rosgraph_msgs/msg/Clock',
    'clock',
    (SIM,),
    ONBOARD,
    'simulated time t_n = n * dt (the onboard nodes run with `use_sim_time`): a (re)started node learns the current slot at once',
)
ECHOES = Topic(
    'isac/echoes',
    'sensor_msgs/msg/PointCloud2',
    'slot',
    (SIM,),
    (SENSING,),
    'one row per echo of slot n; fields `delay` (float64, s, round trip), `doppler` (float64, Hz), `snr` (float32, dB); '
    "with `radar.model: measurement` (the paper's eq. (4)) only",
)
# The received frame: N subcarriers x M symbols of complex64 after the receiver's per-symbol FFT
# (isac_common.ofdm_radar), 112 KiB a slot at the default numerology. A standard Image of 32FC2,
# not a message package of our own: every ROS tool, rosbags and Foxglove read it with no build
# step (docs/radar.md argues the choice).
RADAR_FRAME = Topic(
    'isac/radar/frame',
    'sensor_msgs/msg/Image',
    'slot',
    (SIM,),
    (SENSING,),
    'with `radar.model: waveform`, in place of `isac/echoes`: the received OFDM frame Y[k, m] of slot n, '
    '`height` N subcarriers x `width` M symbols, `encoding` 32FC2 (complex64, real then imaginary, '
    'little-endian); sensing_node finds the echoes in it (range-Doppler map, CA-CFAR)',
)
UAV_POSE = Topic(
    'isac/uav/pose',
    'geometry_msgs/msg/PoseStamped',
    'slot',
    (SIM,),
    ONBOARD,
    'q[n] with z = H, from the flight controller (the sim)',
)
BOB_FEEDBACK = Topic(
    'isac/bob/feedback',
    'nav_msgs/msg/Odometry',
    'slot',
    (SIM,),
    (TRACKER,),
    "Bob's uplink at the start of each tracking period: his reported position and velocity with covariance",
)
BOB_RANGE = Topic(
    'isac/bob/range',
    'sensor_msgs/msg/Range',
    'slot',
    (SENSING,),
    (TRACKER,),
    "Bob's measured range d_b[n] = c * delay / 2, `variance` = sigma_d^2 (`radar.model: waveform`: the "
    "Cramer-Rao bound at his echo's measured SNR); +inf: no detection (REP 117)",
)
BOB_ECHO = Topic(
    'isac/bob/echo',
    'sensor_msgs/msg/PointCloud2',
    'slot',
    (SENSING,),
    (TRACKER,),
    'the rows of `isac/echoes` inside the range gate, nearest first, at most 32, the first the one taken '
    "as Bob's (same fields, and with `radar.model: waveform` also `range_var` (float64, m^2) and "
    "`doppler_var` (float64, Hz^2), the Cramer-Rao bounds at each detection's SNR; no row: no detection): "
    "the candidates of the tracker's PDA, and the "
    'range-rate measurement of `tracker.measurement: range_doppler` from the first `doppler`',
)
OTHER_ECHOES = Topic(
    'isac/echoes/others',
    'sensor_msgs/msg/PointCloud2',
    'slot',
    (SENSING,),
    (TRACKER,),
    "the slot's echoes but the one taken as Bob's (same fields as `isac/bob/echo`, at most 256): Eve's track "
    '(`eve_source: tracked`) is initiated and updated from them',
)
BOB_PREDICTED = Topic(
    'isac/bob/predicted',
    'geometry_msgs/msg/PoseStamped',
    'slot',
    (TRACKER,),
    (SENSING, PLANNER),
    'b[n+1 given n], stamped t_{n+1}',
)
BOB_PREDICTED_STATE = Topic(
    'isac/bob/predicted_state',
    'nav_msgs/msg/Odometry',
    'slot',
    (TRACKER,),
    (PLANNER,),
    'x[n+1 given n] with its covariance (position and velocity blocks; an Odometry has no '
    'room for the terms between), stamped t_{n+1}: the receding-horizon and expected-rate '
    'planners forecast Bob from it; planner.sensing: bob keeps the next measurement able to hold '
    'its position covariance',
)
BOB_STATE = Topic(
    'isac/bob/state',
    'nav_msgs/msg/Odometry',
    'slot',
    (TRACKER,),
    (),
    'filtered x[n] with its covariance (for viewers and the recorder)',
)
# Eve's path is one message of run.slots + 1 poses: a graph run is bounded by what one message
# may carry (about 5 MB at this length); longer runs belong to the batch loop, which needs no message.
EVE_PATH_MAX_POSES = 50_000
EVE_PATH = Topic(
    'isac/eve/path',
    'nav_msgs/msg/Path',
    'latched',
    (SIM,),
    (PLANNER,),
    "Eve's known trajectory, one stamped pose per slot, published once",
)
EVE_STATE = Topic(
    'isac/eve/state',
    'nav_msgs/msg/Odometry',
    'slot',
    (TRACKER,),
    (),
    "Eve's tracked x[n] with its covariance (`eve_source: tracked`), for viewers and the recorder; "
    '`child_frame_id` `eve` while the track is usable, `eve_unusable` while not',
)
EVE_PREDICTED = Topic(
    'isac/eve/predicted',
    'nav_msgs/msg/Odometry',
    'slot',
    (TRACKER,),
    (PLANNER,),
    "Eve's tracked x[n+1 given n] with its covariance, stamped t_{n+1}: the planner's Eve with "
    '`eve_source: tracked` while the covariance says the track is usable',
)
EVE_CLOUD = Topic(
    'isac/eve/cloud',
    'sensor_msgs/msg/PointCloud2',
    'slot',
    (TRACKER,),
    (PLANNER,),
    f"Eve's tracked x_i[n+1 given n] as {CLOUD_POINTS} equally weighted particles (`eve_source: tracked`), stamped "
    "t_{n+1}: fields `x`, `vx`, `y`, `vy` (float64, m and m/s) and, the same on every row, the filter's "
    '`range_var` (m^2), `range_rate_var` ((m/s)^2, NaN: ranges alone) and `detection_probability`; '
    '`planner_node` with `sensing: eve | both` searches for her with it while her track is not usable',
)
WAYPOINT = Topic(
    'isac/uav/waypoint',
    'geometry_msgs/msg/PoseStamped',
    'slot',
    (PLANNER,),
    (SIM,),
    'q[n+1], stamped t_{n+1}; the same type MAVROS takes on `setpoint_position/local`',
)
TRUTH_BOB = Topic(
    'isac/truth/bob', 'nav_msgs/msg/Odometry', 'slot', (SIM,), (), 'ground truth, never read by the onboard nodes'
)
TRUTH_EVE = Topic(
    'isac/truth/eve',
    'nav_msgs/msg/Odometry',
    'slot',
    (SIM,),
    (),
    "where the world has Eve each slot: the summary's leakage comes from it, never from `isac/eve/path`",
)
DIAGNOSTICS = Topic(
    '/diagnostics',
    'diagnostic_msgs/msg/DiagnosticArray',
    'slot',
    NODES,
    (SIM,),
    "health and per-slot figures, one status per node named `<namespace>/<node>` (`uav1/planner_node`; `planner_node` without a namespace). OK; WARN: a slot done with less (predict-only, a hold); ERROR: a failsafe (the planner holding for want of a fresh prediction, the tracker blind for a period). `sim_node` reads it as the loop's heartbeat. The recorder adds a WARN status `<namespace>/recorder` once a second while messages are missing from its bag, the count per topic",
)

# A jammer run (jammer.enabled: 1, issue 28): the jammer vehicle's own topics, in its namespace, and
# the link between the vehicles (isac_common.link defines each message's content). The simulator
# stands for the jammer's flight controller and radio as it does for the ISAC UAV's.
JAMMER_POSE = Topic(
    'isac/uav/pose',
    'geometry_msgs/msg/PoseStamped',
    'slot',
    (SIM,),
    (JAMMER,),
    "in the jammer's namespace: its j[n] with z = H_j, from its flight controller (the sim)",
    JAMMER_VEHICLE,
)
JAMMER_WAYPOINT = Topic(
    'isac/uav/waypoint',
    'geometry_msgs/msg/PoseStamped',
    'slot',
    (JAMMER,),
    (SIM,),
    "in the jammer's namespace: its j[n+1], stamped t_{n+1}, for its flight controller",
    JAMMER_VEHICLE,
)
LINK_PLAN = Topic(
    'link/plan',
    'sensor_msgs/msg/PointCloud2',
    'slot',
    (PLANNER,),
    (JAMMER,),
    "in the ISAC vehicle's namespace, to the jammer: one row stamped t_{n+1}, float64 fields `uav_x`, "
    '`uav_y` (q[n+1]), `bob_x`, `bob_y` (b[n+1 given n]), `eve_x`, `eve_y` (Eve as planned against), '
    "`alpha`, and the joint plan's proposal for the jammer `jammer_x`, `jammer_y`, `jammer_power_w` "
    '(NaN: the ISAC UAV planned alone)',
)
LINK_JAMMER = Topic(
    'link/jammer',
    'sensor_msgs/msg/PointCloud2',
    'slot',
    (JAMMER,),
    (PLANNER, SIM),
    "in the jammer's namespace: one row stamped t_m, float64 fields `x`, `y` (its j[m]) and `power_w` "
    "(what it sends in slot m): the ISAC planner plans slot m + 1 against it, the sim's jammer radio sends it",
    JAMMER_VEHICLE,
)
TRUTH_JAMMER = Topic(
    'isac/truth/jammer',
    'sensor_msgs/msg/PointCloud2',
    'slot',
    (SIM,),
    (),
    "where the world has the jammer and what it sends in slot n (one row, `link/jammer`'s fields): the "
    "summary's rates count its noise from it, never from what the link says",
)
JAMMER_CONTRACT: tuple[Topic, ...] = (JAMMER_POSE, JAMMER_WAYPOINT, LINK_PLAN, LINK_JAMMER, TRUTH_JAMMER)

CONTRACT: tuple[Topic, ...] = (
    CLOCK,
    ECHOES,
    RADAR_FRAME,
    OTHER_ECHOES,
    UAV_POSE,
    BOB_FEEDBACK,
    BOB_RANGE,
    BOB_ECHO,
    BOB_PREDICTED,
    BOB_PREDICTED_STATE,
    BOB_STATE,
    EVE_PATH,
    EVE_STATE,
    EVE_PREDICTED,
    EVE_CLOUD,
    WAYPOINT,
    TRUTH_BOB,
    TRUTH_EVE,
    DIAGNOSTICS,
)


# The topics that carry one message in every slot while their writer is up (stamped with that
# slot, or the next for a prediction): the summary counts, per topic, the slots the bag lacks of
# them. Bob's feedback (once a tracking period), Eve's path (once) and the clock (depth 1: a tick
# may overwrite the last) are not among them.
EVERY_SLOT: tuple[Topic, ...] = (
    ECHOES,
    RADAR_FRAME,
    OTHER_ECHOES,
    UAV_POSE,
    BOB_RANGE,
    BOB_ECHO,
    BOB_PREDICTED,
    BOB_PREDICTED_STATE,
    BOB_STATE,
    EVE_STATE,
    EVE_PREDICTED,
    EVE_CLOUD,
    WAYPOINT,
    TRUTH_BOB,
    TRUTH_EVE,
)

# What the simulator sends sensing_node each slot, by radar.model: one of the two, never both.
RADAR_INPUT = {'measurement': ECHOES, 'waveform': RADAR_FRAME}


def radar_input(model: str) -> Topic:
    """The topic that carries a slot's echoes to sensing under ``radar.model`` = ``model``."""
    return RADAR_INPUT[model]


def unused_under(model: str) -> frozenset[Topic]:
    """The contract's topics that no node publishes under this radar model."""
    return frozenset(t for m, t in RADAR_INPUT.items() if m != model)


def normalise_namespace(namespace: str | None) -> str:
    """'uav1', '/uav1' and '/uav1/' -> '/uav1'; '' and None -> '/'. Refuses what ROS would refuse."""
    body = (namespace or '').strip('/')
    for part in body.split('/') if body else []:
        if not part or not (part[0].isalpha() or part[0] == '_') or not all(c.isalnum() or c == '_' for c in part):
            raise ValueError(
                f"namespace {namespace!r} is not a valid ROS namespace (letters, digits and '_', "
                "each part starting with a letter or '_')"
            )
    ns = '/' + body
    return ns


def node_key(namespace: str | None, node: str) -> str:
    """The name a node's /diagnostics status carries: its fully qualified name without the
    leading slash ('planner_node', 'uav1/planner_node'), so that nodes of several UAVs on the one
    global /diagnostics topic are told apart."""
    ns = normalise_namespace(namespace).strip('/')
    return f'{ns}/{node}' if ns else node


def split(resolved: str) -> tuple[str, Topic] | None:
    """'/uav1/isac/uav/pose' -> ('/uav1', UAV_POSE); '/diagnostics' -> ('/', DIAGNOSTICS); a global
    topic remapped into a namespace ('/uav1/clock', as ``run --namespace`` does) -> ('/uav1', CLOCK);
    None if the name is no topic of the contract."""
    for topic in CONTRACT:
        suffix = topic.name if topic.is_global else '/' + topic.name
        if resolved.endswith(suffix):
            return resolved[: -len(suffix)] or '/', topic
    return None


def namespaces_in(names) -> set[str]:
    """The namespaces of the (non-global) contract topics among ``names``."""
    return {found[0] for name in names if (found := split(name)) is not None and not found[1].is_global}


def endpoints(node: str, jammer: bool = False) -> tuple[list[Topic], list[Topic]]:
    """(published, subscribed) topics of one node of the graph; ``jammer``: of a jammer run, whose
    nodes use the jammer vehicle's topics and the link too (JAMMER_CONTRACT). jammer_node also
    publishes on /diagnostics and follows the one world's clock: not in those topics' lists, which
    are what the simulator and the recorder wait for in every run."""
    contract = CONTRACT + (JAMMER_CONTRACT if jammer else ())
    published = [t for t in contract if node in t.publishers]
    subscribed = [t for t in contract if node in t.subscribers]
    if jammer and node == JAMMER:
        published, subscribed = published + [DIAGNOSTICS], subscribed + [CLOCK]
    return published, subscribed


# The interface packages a message type may come from when a file names it (a bag's schema): the
# contract's and the rest of common_interfaces. A type name is never imported from anywhere else:
# `this/msg/Clock` in a bag must not run Python's `this` module.
INTERFACE_PACKAGES = frozenset(
    {t.type_name.split('/')[0] for t in CONTRACT}
    | {
        'std_msgs',
        'builtin_interfaces',
        'geometry_msgs',
        'sensor_msgs',
        'nav_msgs',
        'diagnostic_msgs',
        'rosgraph_msgs',
        'visualization_msgs',
        'shape_msgs',
        'stereo_msgs',
        'trajectory_msgs',
        'actionlib_msgs',
        'std_srvs',
        'lifecycle_msgs',
        'rcl_interfaces',
        'tf2_msgs',
    }
)
_TYPE_NAME = re.compile(r'([a-z][a-z0-9_]{0,63})/msg/([A-Z][A-Za-z0-9]{0,63})')


def message_class(type_name: str):
    """'pkg/msg/Type' -> the Python message class; ValueError, naming it, for a name that is no
    message type of :data:`INTERFACE_PACKAGES`."""
    match = _TYPE_NAME.fullmatch(type_name) if isinstance(type_name, str) else None
    if match is None or match.group(1) not in INTERFACE_PACKAGES:
        shown = repr(type_name[:80] + ('...' if len(type_name) > 80 else '')) if isinstance(type_name, str) else '?'
        raise ValueError(
            f'{shown} is no message type of the known interface packages ({", ".join(sorted(INTERFACE_PACKAGES))})'
        )
    pkg, name = match.groups()
    cls = getattr(importlib.import_module(f'{pkg}.msg'), name, None)
    if cls is None:
        raise ValueError(f'{pkg}/msg has no message {name}')
    return cls


def markdown_table() -> str:
    """The topic table of docs/topics.md, and the table of what a jammer run adds."""
    head = ['| topic | type | QoS | published by | subscribed by | content |', '|---|---|---|---|---|---|']

    def row(t: Topic) -> str:
        return (
            f'| `{t.name}` | `{t.type_name}` | {t.qos} | {", ".join(t.publishers)} | '
            f'{", ".join(t.subscribers) or "(recorder, viewers)"} | {t.meaning.replace("|", "/")} |'
        )

    rows = head + [row(t) for t in CONTRACT] + ['']
    rows.append(
        "A jammer run (`jammer.enabled: 1`) adds the jammer vehicle's topics, in its namespace "
        '(`jammer.namespace`), and the link between the vehicles (isac_common.link):'
    )
    rows += [''] + head + [row(t) for t in JAMMER_CONTRACT] + ['']
    rows.append(
        'QoS: '
        + '; '.join(
            f'{name}: {", ".join(f"{k} {v}" for k, v in policies.items())}' for name, policies in QOS_POLICIES.items()
        )
        + '.'
    )
    return '\n'.join(rows)
