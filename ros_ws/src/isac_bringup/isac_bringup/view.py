"""What the Foxglove view shows, slot by slot, made from the graph's messages (no rclpy): the
live view (``foxglove_view``, a node) and a recorded bag (``foxglove-mcap``, a file) both go
through :class:`FlightView`, so that one layout opens both with the same panels.

Channels (topics of the view, beside the graph's own):

- ``/isac/view/scene`` (``foxglove.SceneUpdate``): the area, the UAV at altitude H, Bob (truth, and
  the tracker's estimate with its 2-sigma covariance ellipse), Eve, the trail of each, and the
  planned waypoint, in the ``map`` frame; in a jammer run (jammer.enabled) the jammer UAV too, at
  its altitude H_j, where the world has it, its sphere larger the more power it sends.
- ``/isac/view/metrics`` (JSON): per slot Bob's and Eve's rates and the secrecy rate (from the
  simulator's truth, as the summary computes them: with a jammer, its noise in both SINRs) and the
  tracking error; in a jammer run, the jammer's power.
- ``/diagnostics`` (``diagnostic_msgs/msg/DiagnosticArray``, the graph's own CDR): for the
  diagnostics panels.
- ``/isac/view/range_doppler`` (``foxglove.RawImage``, mono8; ``radar.model: waveform``): each
  slot's range-Doppler map as the front end makes it from the received frame, in dB, range cells
  down (to the area's largest range), Doppler across with zero in the middle, the strongest cell
  white and RANGE_DOPPLER_SPAN_DB below it black.

Every message is logged at its slot's time t_n, live or from a bag.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

import numpy as np

from isac_common import jamming
from isac_common.model import link_rates_bps
from isac_common.params import JammerParams, SystemParams

SCENE_TOPIC = '/isac/view/scene'
RANGE_DOPPLER_TOPIC = '/isac/view/range_doppler'
RANGE_DOPPLER_SPAN_DB = 40.0  # the map's shown dynamic range: clutter and Bob at 20-40 dB above the noise
METRICS_TOPIC = '/isac/view/metrics'
DIAGNOSTICS_TOPIC = '/diagnostics'
FRAME = 'map'
TRAIL_SLOTS = 2000  # points kept per trail: a long flight's view stays bounded
# When a slot that lacks an input is given up and shown with what it has. Each topic arrives in
# order, so once a newer slot has an input of a kind this one lacks, this one's will not come.
# Topics do not arrive in step with each other: a view that joins a flight late gets each topic's
# history (200 slots deep) in turn, the UAV's poses before the tracker's states. So a slot is held
# (not merely until some newer slot has input) until a newer slot has each kind it lacks, or for
# HOLD_S of the live view's time (a node that is down sends nothing newer), or until it is
# PENDING_SLOTS older than the newest slot (bounded memory).
PENDING_SLOTS = 400
HOLD_S = 3.0

# One type per field, no unions: Foxglove Studio 1.48 fails to parse a schema with
# "type": ["number", "null"] and leaves every plot of the channel empty (issue 29). A value a slot
# does not have (the tracking error before Bob's first estimate) is left out, not null.
METRICS_SCHEMA = {
    'type': 'object',
    'title': 'isac.SlotMetrics',
    'properties': {
        'slot': {'type': 'integer'},
        't_s': {'type': 'number'},
        'rate_bob_mbps': {'type': 'number'},
        'rate_eve_mbps': {'type': 'number'},
        'secrecy_mbps': {'type': 'number'},
        'tracking_error_m': {'type': 'number'},
        'uav_x_m': {'type': 'number'},
        'uav_y_m': {'type': 'number'},
        'jammer_power_mw': {'type': 'number'},  # a jammer run's only
    },
    'required': ['slot', 't_s', 'rate_bob_mbps', 'rate_eve_mbps', 'secrecy_mbps', 'uav_x_m', 'uav_y_m'],
}


@dataclass
class SlotFrame:
    """Everything shown for one slot."""

    slot: int
    uav_xy: np.ndarray
    bob_xy: np.ndarray
    eve_xy: np.ndarray
    estimate_xy: np.ndarray | None = None
    estimate_cov: np.ndarray | None = None  # 2 x 2, of the position
    waypoint_xy: np.ndarray | None = None  # q[n+1], planned in slot n
    metrics: dict = field(default_factory=dict)
    jammer_xy: np.ndarray | None = None  # a jammer run's: where the world has the jammer, and its power
    jammer_power_w: float | None = None


class FlightView:
    """Collects the graph's per-slot inputs and hands out a :class:`SlotFrame` per slot once it
    is complete (the UAV pose, Bob's and Eve's truth, the tracker's state and the next waypoint; in
    a jammer run the jammer's truth too), or once newer slots show it will stay incomplete."""

    KINDS = ('pose', 'bob', 'eve', 'state', 'waypoint')

    def __init__(self, system: SystemParams, jammer: JammerParams | None = None) -> None:
        self.system = system
        # A jammer run's view (jammer.enabled): the rates count its noise, so no slot is shown without it.
        self.jammer = jammer if jammer is not None and jammer.enabled else None
        self.kinds = self.KINDS + (('jammer',) if self.jammer is not None else ())
        self.shown_with = ('pose', 'bob', 'eve') + (('jammer',) if self.jammer is not None else ())
        self.pending: dict[int, dict] = {}
        self.first_input_s: dict[int, float | None] = {}  # when each held slot had its first input
        self.newest_slot_of: dict[str, int] = {}  # by kind: the newest slot with an input of it
        trails = ('uav', 'bob', 'eve', 'estimate') + (('jammer',) if self.jammer is not None else ())
        self.trails = {name: collections.deque(maxlen=TRAIL_SLOTS) for name in trails}
        self.last_done = -1

    def add(
        self, kind: str, slot: int, xy, cov=None, now_s: float | None = None, power_w: float | None = None
    ) -> list[SlotFrame]:
        """One input (``cov``: the 2 x 2 covariance of the tracker's position estimate; ``power_w``:
        the jammer's; ``now_s``: the live view's monotonic time, None from a bag); returns the frames
        it completes, oldest first. Inputs of a slot already shown, or not finite, are dropped (the
        graph's own checks count those)."""
        if kind not in self.kinds:
            raise ValueError(f'unknown kind {kind!r}')
        if kind == 'jammer' and (power_w is None or not math.isfinite(power_w) or power_w < 0.0):
            return self._ready(now_s)
        if kind == 'waypoint':
            slot -= 1  # q[n+1] is shown with slot n, where it was planned
        xy = np.asarray(xy, dtype=float)
        if slot <= self.last_done or xy.shape != (2,) or not np.all(np.isfinite(xy)):
            return self._ready(now_s)
        if slot not in self.pending:
            self.pending[slot] = {}
            self.first_input_s[slot] = now_s
        entry = self.pending[slot]
        entry[kind] = xy
        self.newest_slot_of[kind] = max(self.newest_slot_of.get(kind, slot), slot)
        if kind == 'state' and cov is not None:
            entry['cov'] = np.asarray(cov, dtype=float)
        if kind == 'jammer':
            entry['jammer_power_w'] = float(power_w)
        return self._ready(now_s)

    def tick(self, now_s: float | None = None) -> list[SlotFrame]:
        """The frames that time alone completes (a held slot given up after HOLD_S): what an input
        that is dropped before it reaches add (a message that cannot be read) still releases."""
        return self._ready(now_s)

    def _given_up(self, slot: int, entry: dict, now_s: float | None) -> bool:
        """An incomplete slot whose missing inputs will not come (see PENDING_SLOTS)."""
        if max(self.pending) - slot >= PENDING_SLOTS:
            return True
        since = self.first_input_s.get(slot)
        if now_s is not None and since is not None and now_s - since >= HOLD_S:
            return True
        return all(self.newest_slot_of.get(k, slot) > slot for k in self.kinds if k not in entry)

    def _ready(self, now_s: float | None = None) -> list[SlotFrame]:
        out = []
        while self.pending:
            slot = min(self.pending)
            entry = self.pending[slot]
            complete = all(k in entry for k in self.kinds)
            if not (complete or self._given_up(slot, entry, now_s)):
                break
            del self.pending[slot]
            self.first_input_s.pop(slot, None)
            self.last_done = slot
            if all(k in entry for k in self.shown_with):
                out.append(self._frame(slot, entry))
        return out

    def flush(self) -> list[SlotFrame]:
        """Every slot still held, with what it has (the end of a bag)."""
        out = []
        for slot in sorted(self.pending):
            entry = self.pending.pop(slot)
            self.first_input_s.pop(slot, None)
            self.last_done = slot
            if all(k in entry for k in self.shown_with):
                out.append(self._frame(slot, entry))
        return out

    def _frame(self, slot: int, entry: dict) -> SlotFrame:
        q, b, w = entry['pose'], entry['bob'], entry['eve']
        j, power = entry.get('jammer'), entry.get('jammer_power_w')
        if self.jammer is not None:
            rate_bob, rate_eve, secrecy = jamming.link_rates_bps(self.system, self.jammer, q, b, w, j, power)
        else:
            rate_bob, rate_eve, secrecy = link_rates_bps(self.system, q, b, w)
        estimate = entry.get('state')
        cov = entry.get('cov')
        error = float(np.hypot(*(estimate - b))) if estimate is not None else None
        frame = SlotFrame(
            slot,
            q,
            b,
            w,
            estimate,
            cov if cov is not None and cov.shape == (2, 2) else None,
            entry.get('waypoint'),
            {
                'slot': slot,
                't_s': slot * self.system.slot_s,
                'rate_bob_mbps': float(rate_bob) / 1e6,
                'rate_eve_mbps': float(rate_eve) / 1e6,
                'secrecy_mbps': float(secrecy) / 1e6,
                **({} if error is None else {'tracking_error_m': error}),
                'uav_x_m': float(q[0]),
                'uav_y_m': float(q[1]),
                **({} if power is None else {'jammer_power_mw': power * 1e3}),
            },
            j,
            power,
        )
        self.trails['uav'].append(q)
        self.trails['bob'].append(b)
        self.trails['eve'].append(w)
        if estimate is not None:
            self.trails['estimate'].append(estimate)
        if j is not None and self.jammer is not None:
            self.trails['jammer'].append(j)
        return frame

    def scene(self, frame: SlotFrame):
        """The frame as a foxglove SceneUpdate (entities with fixed ids: each replaces the last)."""
        from foxglove.messages import (
            Color,
            LinePrimitive,
            LinePrimitiveLineType,
            Point3,
            Pose,
            Quaternion,
            SceneEntity,
            SceneUpdate,
            SpherePrimitive,
            Timestamp,
            Vector3,
        )

        ns = int(round(frame.slot * self.system.slot_s * 1e9))
        stamp = Timestamp(sec=ns // 10**9, nsec=ns % 10**9)
        h = self.system.altitude_m
        colours = {
            'uav': Color(r=0.2, g=0.4, b=1.0, a=1.0),
            'bob': Color(r=0.1, g=0.8, b=0.2, a=1.0),
            'estimate': Color(r=0.6, g=1.0, b=0.6, a=0.9),
            'eve': Color(r=1.0, g=0.2, b=0.2, a=1.0),
            'waypoint': Color(r=1.0, g=0.85, b=0.1, a=1.0),
            'jammer': Color(r=0.7, g=0.2, b=0.9, a=1.0),
            'area': Color(r=0.7, g=0.7, b=0.7, a=1.0),
        }
        identity = Pose(position=Vector3(x=0.0, y=0.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))

        def sphere(xy, z, colour, size):
            return SpherePrimitive(
                pose=Pose(
                    position=Vector3(x=float(xy[0]), y=float(xy[1]), z=float(z)),
                    orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                ),
                size=Vector3(x=size, y=size, z=size),
                color=colours[colour],
            )

        def line(points, z, colour, kind=LinePrimitiveLineType.LineStrip, thickness=2.0):
            return LinePrimitive(
                type=kind,
                pose=identity,
                thickness=thickness,
                scale_invariant=True,
                points=[Point3(x=float(p[0]), y=float(p[1]), z=float(z)) for p in points],
                color=colours[colour],
            )

        def entity(name, spheres=(), lines=()):
            return SceneEntity(timestamp=stamp, frame_id=FRAME, id=name, spheres=list(spheres), lines=list(lines))

        area = [
            (0.0, 0.0),
            (self.system.area_x_m, 0.0),
            (self.system.area_x_m, self.system.area_y_m),
            (0.0, self.system.area_y_m),
        ]
        entities = [
            entity('area', lines=[line(area, 0.0, 'area', LinePrimitiveLineType.LineLoop, 1.0)]),
            entity('uav', [sphere(frame.uav_xy, h, 'uav', 12.0)], [line(self.trails['uav'], h, 'uav')]),
            entity('bob', [sphere(frame.bob_xy, 0.0, 'bob', 8.0)], [line(self.trails['bob'], 0.0, 'bob')]),
            entity('eve', [sphere(frame.eve_xy, 0.0, 'eve', 8.0)], [line(self.trails['eve'], 0.0, 'eve')]),
        ]
        if frame.estimate_xy is not None:
            lines = [line(self.trails['estimate'], 0.0, 'estimate', thickness=1.0)]
            if frame.estimate_cov is not None:
                lines.append(
                    line(
                        ellipse(frame.estimate_xy, frame.estimate_cov), 0.0, 'estimate', LinePrimitiveLineType.LineLoop
                    )
                )
            entities.append(entity('bob_estimate', [sphere(frame.estimate_xy, 0.0, 'estimate', 6.0)], lines))
        if frame.jammer_xy is not None and self.jammer is not None:
            # Its sphere from 6 m silent to 14 m at p_max: how hard it jams, at a glance.
            share = (frame.jammer_power_w or 0.0) / jamming.max_power_w(self.jammer)
            h_j = float(self.jammer.altitude_m)
            entities.append(
                entity(
                    'jammer',
                    [sphere(frame.jammer_xy, h_j, 'jammer', 6.0 + 8.0 * min(max(share, 0.0), 1.0))],
                    [line(self.trails['jammer'], h_j, 'jammer')],
                )
            )
        if frame.waypoint_xy is not None:
            entities.append(
                entity(
                    'waypoint',
                    [sphere(frame.waypoint_xy, h, 'waypoint', 6.0)],
                    [line([frame.uav_xy, frame.waypoint_xy], h, 'waypoint')],
                )
            )
        return SceneUpdate(entities=entities)


class RangeDopplerView:
    """Each slot's received frame as its range-Doppler map, an 8-bit image (radar.model: waveform):
    the front end's own map (isac_sensing.frontend), so that what is shown is what it detected in."""

    def __init__(self, system: SystemParams, radar) -> None:
        from isac_common import ofdm_radar
        from isac_sensing.frontend import front_end_for

        self.radar = radar
        self.front_end = front_end_for(system, radar)
        num = self.front_end.num
        # Range cells beyond the area's largest range hold noise only: not shown.
        self.rows = min(num.subcarriers, int(math.ceil(system.max_range_m / num.range_bin_m)) + 1)
        self.refused: dict[str, int] = collections.Counter()  # frames not shown, by ofdm_radar's reason
        self._read = ofdm_radar.frame_from_message
        self._symbols = ofdm_radar.transmit_symbols

    def image(self, data: bytes, slot_s: float) -> tuple[int, np.ndarray] | None:
        """(slot, rows x M uint8) of a serialized frame message; None (counted) if it is refused."""
        from isac_common.slots import slot_of

        read = self._read(data, self.front_end.num)
        if read.frame is None or read.stamp is None:
            self.refused[read.refused] += 1
            return None
        slot = slot_of(read.stamp[0] + read.stamp[1] * 1e-9, slot_s)
        _, power = self.front_end.range_doppler_map(
            read.frame, self._symbols(self.radar.symbol_seed, slot, self.front_end.num)
        )
        return slot, range_doppler_image(power, self.rows)


def range_doppler_image(power: np.ndarray, rows: int, span_db: float = RANGE_DOPPLER_SPAN_DB) -> np.ndarray:
    """A map's power as 8-bit grey: its first ``rows`` range cells, in dB, the strongest cell 255
    and ``span_db`` below it 0, zero Doppler in the middle column."""
    db = 10.0 * np.log10(np.maximum(power[:rows], np.finfo(float).tiny))
    grey = np.clip((db - (db.max() - span_db)) * (255.0 / span_db), 0.0, 255.0)
    return np.fft.fftshift(np.round(grey).astype(np.uint8), axes=1)


def ellipse(centre_xy, cov_xy, sigmas: float = 2.0, points: int = 36) -> np.ndarray:
    """The ``sigmas``-sigma ellipse of a 2 x 2 position covariance, as a closed polygon."""
    values, vectors = np.linalg.eigh(0.5 * (cov_xy + cov_xy.T))
    radii = sigmas * np.sqrt(np.clip(values, 0.0, None))
    angles = np.linspace(0.0, 2.0 * math.pi, points, endpoint=False)
    unit = np.stack([np.cos(angles), np.sin(angles)])
    return (vectors @ (radii[:, None] * unit)).T + np.asarray(centre_xy)


class ViewChannels:
    """The view's channels in a foxglove Context: a live server's, or an MCAP file's."""

    def __init__(self, context, diagnostics_definition: str) -> None:
        import foxglove
        from foxglove.channels import SceneUpdateChannel

        self.context = context
        self.range_doppler = None
        self.scene = SceneUpdateChannel(SCENE_TOPIC, context=context)
        self.metrics = foxglove.Channel(METRICS_TOPIC, schema=METRICS_SCHEMA, context=context)
        self.diagnostics = foxglove.Channel(
            DIAGNOSTICS_TOPIC,
            schema=foxglove.Schema(
                name='diagnostic_msgs/msg/DiagnosticArray', encoding='ros2msg', data=diagnostics_definition.encode()
            ),
            message_encoding='cdr',
            context=context,
        )

    def log_frame(self, view: FlightView, frame: SlotFrame) -> None:
        log_ns = int(round(frame.slot * view.system.slot_s * 1e9))
        self.scene.log(view.scene(frame), log_time=log_ns)
        self.metrics.log(frame.metrics, log_time=log_ns)

    def log_diagnostics(self, cdr: bytes, log_ns: int) -> None:
        self.diagnostics.log(bytes(cdr), log_time=log_ns)

    def log_range_doppler(self, slot: int, image: np.ndarray, slot_s: float) -> None:
        from foxglove.channels import RawImageChannel
        from foxglove.messages import RawImage, Timestamp

        if self.range_doppler is None:  # made at the first map: a measurement-model view has none
            self.range_doppler = RawImageChannel(RANGE_DOPPLER_TOPIC, context=self.context)
        log_ns = int(round(slot * slot_s * 1e9))
        height, width = image.shape
        self.range_doppler.log(
            RawImage(
                timestamp=Timestamp(sec=log_ns // 1_000_000_000, nsec=log_ns % 1_000_000_000),
                frame_id='range_doppler',
                width=width,
                height=height,
                encoding='mono8',
                step=width,
                data=image.tobytes(),
            ),
            log_time=log_ns,
        )


def layout_json(system: SystemParams | None = None) -> str:
    """The Foxglove layout of the view (shipped as foxglove/isac.json): the 3D scene beside the
    rates, the tracking error and the diagnostics. It names only the view's channels, so that
    it opens the live server and a foxglove-mcap file alike."""
    import foxglove.layouts as L

    system = system or SystemParams()
    centre = (system.area_x_m / 2.0, system.area_y_m / 2.0, 0.0)

    def series(field, label, colour):
        return L.PlotSeries(
            value=f'{METRICS_TOPIC}.{field}', label=label, color=colour, enabled=True, timestamp_method='receiveTime'
        )

    scene = L.ThreeDeePanel(
        title='Flight (map frame)',
        config=L.ThreeDeeConfig(
            follow_tf=FRAME,
            fixed_frame=FRAME,
            topics={SCENE_TOPIC: L.BaseRendererSceneUpdateTopicSettings(visible=True)},
            camera_state=L.ThreeDeeCameraState(
                distance=1.6 * max(system.area_x_m, system.area_y_m),
                perspective=True,
                phi=40.0,
                target=centre,
                theta_offset=0.0,
            ),
        ),
    )
    rates = L.PlotPanel(
        title='Rates [Mbit/s]',
        config=L.PlotConfig(
            paths=[
                series('rate_bob_mbps', "Bob's rate R_b", '#1f77b4'),
                series('rate_eve_mbps', "Eve's rate R_w", '#d62728'),
                series('secrecy_mbps', 'secrecy rate', '#2ca02c'),
            ],
            show_legend=True,
        ),
    )
    error = L.PlotPanel(
        title='Tracking error [m]',
        config=L.PlotConfig(paths=[series('tracking_error_m', '|x - truth|', '#9467bd')], show_legend=True),
    )
    diagnostics = L.DiagnosticsSummaryPanel(
        title='Diagnostics', config=L.DiagnosticsSummaryConfig(topic_to_render=DIAGNOSTICS_TOPIC, sort_by_level=True)
    )
    range_doppler = L.ImagePanel(
        title='Range-Doppler map [dB] (radar.model: waveform)',
        config=L.ImageConfig(image_mode=L.ImageModeConfig(image_topic=RANGE_DOPPLER_TOPIC)),
    )
    right = L.SplitContainer(
        direction='column',
        items=[
            L.SplitItem(content=rates),
            L.SplitItem(content=error),
            L.SplitItem(content=range_doppler),
            L.SplitItem(content=diagnostics),
        ],
    )
    return L.Layout(
        content=L.SplitContainer(
            direction='row', items=[L.SplitItem(proportion=1.4, content=scene), L.SplitItem(content=right)]
        )
    ).to_json()


# Foxglove Studio 1.x (the web app on npm, @foxglove/studio-base 1.48) reads another layout
# format than the current app: panels by id in configById ('3D!a'), laid out by a binary
# react-mosaic tree, each panel type under its 1.x name. studio_layout_json converts the one
# definition above into it, so that both files show the same panels with the same topics.
STUDIO_PANEL_TYPES = {
    'ThreeDee': '3D',
    'Plot': 'Plot',
    'DiagnosticsSummary': 'DiagnosticSummary',
    'Image': 'ImageViewPanel',
}


def _studio_config(panel_type: str, config: dict) -> dict:
    """A panel's settings as 1.x names them (what each 1.x panel reads; the rest take defaults)."""
    if panel_type == 'ThreeDee':
        camera = {
            # 1.x looks at targetOffset from the followed frame (the current app names it target).
            'targetOffset': list(config['cameraState']['target']),
            'targetOrientation': [0.0, 0.0, 0.0, 1.0],
            'fovy': 45.0,
            'near': 0.5,
            'far': 5000.0,
            **config['cameraState'],
        }
        return {**config, 'cameraState': camera}
    if panel_type == 'Plot':
        return {
            'paths': config['paths'],
            'showLegend': config.get('showLegend', True),
            'legendDisplay': 'floating',
            'showPlotValuesInLegend': False,
            'showXAxisLabels': True,
            'showYAxisLabels': True,
            'isSynced': True,
            'xAxisVal': 'timestamp',
        }
    if panel_type == 'DiagnosticsSummary':
        return {
            'topicToRender': config['topicToRender'],
            'sortByLevel': config.get('sortByLevel', True),
            'minLevel': 0,
            'pinnedIds': [],
            'hardwareIdFilter': '',
        }
    if panel_type == 'Image':
        return {'cameraTopic': config['imageMode']['imageTopic']}
    raise ValueError(f'no Foxglove Studio 1.x form of the panel type {panel_type!r}')


def studio_layout(layout: dict) -> dict:
    """The layout ``layout`` (the current app's format, as layout_json writes it) in Foxglove
    Studio 1.x's format: the same panels, configs and proportions."""
    config_by_id: dict[str, dict] = {}

    def node(content: dict):
        if content['type'] == 'panel':
            kind = content['panelType']
            panel_id = f'{STUDIO_PANEL_TYPES[kind]}!isac{len(config_by_id)}'
            config_by_id[panel_id] = {**_studio_config(kind, content['config']), 'foxglovePanelTitle': content['title']}
            return panel_id
        if content['type'] != 'split':
            raise ValueError(f'no Foxglove Studio 1.x form of the layout node {content["type"]!r}')
        items = [(float(item.get('proportion', 1)), node(item['content'])) for item in content['items']]

        def fold(items):  # a split of n items as nested binary splits, keeping each item's share
            if len(items) == 1:
                return items[0][1]
            head, rest = items[0], items[1:]
            total = head[0] + sum(p for p, _ in rest)
            return {
                'direction': content['direction'],
                'first': head[1],
                'second': fold(rest),
                'splitPercentage': 100.0 * head[0] / total,
            }

        return fold(items)

    tree = node(layout['content'])
    return {
        'configById': config_by_id,
        'globalVariables': {},
        'userNodes': {},
        'playbackConfig': {'speed': 1.0},
        'layout': tree,
    }


def studio_layout_json(system: SystemParams | None = None) -> str:
    """The view's layout for Foxglove Studio 1.x (shipped as foxglove/isac-studio-1.x.json)."""
    import json

    return json.dumps(studio_layout(json.loads(layout_json(system))), indent=2)
