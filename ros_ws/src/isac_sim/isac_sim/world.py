"""The world of one run: Bob's road, Eve's known path, UAV kinematics, echoes and uplink feedback.

Core code (numpy, no rclpy), used slot by slot by both the ROS ``sim_node`` and the batch loop
(:mod:`isac_sim.loop`), so that the two see the same world for the same seed. Each source of
randomness has a generator of its own, spawned from the scenario's seed: what one consumer draws
never shifts what another one sees.
"""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml

from isac_common import jamming, model, ofdm_radar, topics
from isac_common.params import (
    EveParams,
    JammerParams,
    ParameterError,
    PlannerParams,
    RadarParams,
    ScenarioParams,
    SensingParams,
    SystemParams,
    TrackerParams,
)
from isac_tracker.initiator import FeedbackReport


@dataclass(frozen=True)
class Turn:
    slot: int
    velocity_mps: np.ndarray


@dataclass(frozen=True)
class Scenario:
    system: SystemParams = field(default_factory=SystemParams)
    tracker: TrackerParams = field(default_factory=TrackerParams)
    planner: PlannerParams = field(default_factory=PlannerParams)
    sensing: SensingParams = field(default_factory=SensingParams)
    run: ScenarioParams = field(default_factory=ScenarioParams)
    eve: EveParams = field(default_factory=EveParams)
    radar: RadarParams = field(default_factory=RadarParams)
    jammer: JammerParams = field(default_factory=JammerParams)
    bob_start_xy: np.ndarray = field(default_factory=lambda: np.array([350.0, 470.0]))
    bob_velocity_mps: np.ndarray = field(default_factory=lambda: np.array([10.0, 10.0]))
    bob_turns: tuple[Turn, ...] = (Turn(75, np.array([10.0 * math.sqrt(2.0), 0.0])),)
    eve_start_xy: np.ndarray = field(default_factory=lambda: np.array([650.0, 300.0]))
    eve_velocity_mps: np.ndarray = field(default_factory=lambda: np.array([-3.0, 4.0]))
    uav_start_xy: np.ndarray | None = None  # None: the midpoint between Bob and Eve (Section V)
    # None: with the ISAC UAV, above its start (at its own altitude): no head start over Eve tracked.
    jammer_start_xy: np.ndarray | None = None
    name: str = 'paper-default'

    @property
    def uav_start(self) -> np.ndarray:
        if self.uav_start_xy is not None:
            return np.asarray(self.uav_start_xy, dtype=float)
        return 0.5 * (self.bob_start_xy + self.eve_start_xy)

    @property
    def jammer_start(self) -> np.ndarray:
        if self.jammer_start_xy is not None:
            return np.asarray(self.jammer_start_xy, dtype=float)
        return self.uav_start

    @property
    def waveform(self) -> bool:
        """Echoes as the OFDM frame of eq. (1) and the front end's detections, not eq. (4)'s ranges."""
        return self.radar.model == 'waveform'

    @property
    def numerology(self) -> ofdm_radar.Numerology:
        return ofdm_radar.numerology(self.system, self.radar)

    @property
    def largest_range_rate_mps(self) -> float:
        """What a ground target's echo can show of range rate: the UAV at V_max and the fastest of
        Bob's velocities (his start and his turns) and Eve's, all towards each other."""
        speeds = [np.hypot(*self.bob_velocity_mps), np.hypot(*self.eve_velocity_mps)]
        speeds += [float(np.hypot(*t.velocity_mps)) for t in self.bob_turns]
        return self.system.v_max_mps + float(max(speeds))

    @property
    def has_eve_echo(self) -> bool:
        return bool(self.run.eve_echo) or self.eve.source == 'tracked'

    def eve_xy(self, slot: int) -> np.ndarray:
        """Eve's known trajectory: a straight walk at constant velocity, held inside the area."""
        xy = self.eve_start_xy + slot * self.system.slot_s * self.eve_velocity_mps
        return np.clip(xy, 0.0, [self.system.area_x_m, self.system.area_y_m])


_SECTIONS: dict[str, Any] = {  # section -> its parameter class (each has from_mapping)
    'system': SystemParams,
    'tracker': TrackerParams,
    'planner': PlannerParams,
    'sensing': SensingParams,
    'run': ScenarioParams,
    'eve': EveParams,
    'radar': RadarParams,
    'jammer': JammerParams,
}
_VECTORS = ('bob_start_xy', 'bob_velocity_mps', 'eve_start_xy', 'eve_velocity_mps', 'uav_start_xy', 'jammer_start_xy')


def short(value: Any, limit: int = 60) -> str:
    """A value as an error message shows it: its repr, cut short (a file may hold megabytes)."""
    text = repr(value)
    return text if len(text) <= limit else f'{text[:limit]}... ({len(text)} characters)'


def _vector(value: Any, where: str) -> np.ndarray:
    arr = None
    if isinstance(value, (list, tuple)) and len(value) == 2:
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            arr = None
    if arr is None or arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ParameterError(f'{where} = {short(value)} must be a list of two finite numbers [x, y]')
    return arr


def scenario_from_dict(data: dict, *, name: str = 'scenario') -> Scenario:
    """Build and check a scenario; every error names the field, the value and what is allowed."""
    if not isinstance(data, dict):
        raise ParameterError(f'{name}: a scenario file must hold a mapping, got {type(data).__name__}')
    known = set(_SECTIONS) | set(_VECTORS) | {'bob_turns', 'name'}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ParameterError(f'{name}: unknown field(s) {", ".join(unknown)}; known: {", ".join(sorted(known))}')
    kwargs: dict[str, Any] = {}
    for section, cls in _SECTIONS.items():
        values = data.get(section) or {}
        if not isinstance(values, dict):
            raise ParameterError(f"{name}: '{section}' must be a mapping of parameter: value")
        kwargs[section] = cls.from_mapping(values, where=f'{name}: {section}')
    for key in _VECTORS:
        if key in data and data[key] is not None:
            kwargs[key] = _vector(data[key], f"{name}: '{key}'")
    if 'bob_turns' in data:
        if not isinstance(data['bob_turns'], (list, type(None))) or len(data['bob_turns'] or []) > MAX_TURNS:
            raise ParameterError(f'{name}: bob_turns must be a list of at most {MAX_TURNS} turns')
        turns = []
        for k, turn in enumerate(data['bob_turns'] or []):
            if not isinstance(turn, dict) or set(turn) != {'slot', 'velocity_mps'}:
                raise ParameterError(
                    f'{name}: bob_turns[{k}] = {short(turn)} must be {{slot: N, velocity_mps: [vx, vy]}}'
                )
            slot = turn['slot']
            if isinstance(slot, bool) or not isinstance(slot, int) or slot < 1:
                raise ParameterError(f'{name}: bob_turns[{k}].slot = {short(slot)} must be a whole number >= 1')
            turns.append(Turn(slot, _vector(turn['velocity_mps'], f'{name}: bob_turns[{k}].velocity_mps')))
        kwargs['bob_turns'] = tuple(sorted(turns, key=lambda t: t.slot))
    scenario_name = data.get('name', name)
    if not isinstance(scenario_name, str) or len(scenario_name) > MAX_NAME_CHARS:
        raise ParameterError(
            f"{name}: 'name' = {short(scenario_name)} must be a string of at most {MAX_NAME_CHARS} characters"
        )
    kwargs['name'] = scenario_name
    scenario = Scenario(**kwargs)
    area = np.array([scenario.system.area_x_m, scenario.system.area_y_m])
    for key in ('bob_start_xy', 'eve_start_xy', 'uav_start_xy', 'jammer_start_xy'):
        xy = getattr(scenario, key)
        if xy is not None and (np.any(xy < 0) or np.any(xy > area)):
            raise ParameterError(
                f"{name}: '{key}' = {xy.tolist()} lies outside the area [0, {area[0]:g}] x [0, {area[1]:g}]"
            )
    if scenario.jammer.enabled:
        _check_jammer_planning(scenario, name)
    if scenario.waveform:
        try:
            ofdm_radar.check_numerology(
                scenario.numerology, scenario.system.max_range_m, scenario.largest_range_rate_mps
            )
            # Here, not when the first slot's front end is built: a batch of runs fails at once.
            ofdm_radar.check_cfar_window(
                scenario.numerology, scenario.radar.cfar_guard_cells, scenario.radar.cfar_training_cells
            )
        except ParameterError as exc:
            raise ParameterError(f'{name}: {exc}') from None
    return scenario


def _check_jammer_planning(scenario: Scenario, name: str) -> None:
    """What the joint planner of both UAVs (isac_planner.jammer_plan) plans: the paper's greedy
    slot with the exact subproblem, keeping Bob's track or not, not the horizon, a CasADi solver or
    the search for Eve."""
    planner = scenario.planner
    wanted = {
        'planner.solver': (planner.solver, ('exact',)),
        'planner.horizon_slots': (planner.horizon_slots, (1,)),
        'planner.objective': (planner.objective, ('mean',)),
        'planner.eve_position_std_m': (planner.eve_position_std_m, (0.0,)),
        'planner.sensing': (planner.sensing, ('none', 'bob')),
    }
    wrong = [f'{k} = {v!r} (needs {" or ".join(map(repr, ok))})' for k, (v, ok) in wanted.items() if v not in ok]
    if wrong:
        raise ParameterError(
            f'{name}: jammer.enabled = 1 plans both UAVs by block coordinate descent: ' + ', '.join(wrong)
        )


SCENARIO_DIR_NAME = 'scenarios'


def default_scenario_path() -> pathlib.Path:
    """The paper-default scenario shipped in isac_sim's share folder (or its source tree)."""
    here = pathlib.Path(__file__).resolve().parent
    candidates = [here.parent / SCENARIO_DIR_NAME / 'paper_default.yaml']
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.insert(
            0, pathlib.Path(get_package_share_directory('isac_sim')) / SCENARIO_DIR_NAME / 'paper_default.yaml'
        )
    except Exception:  # not on an ament path: the source tree's copy serves
        pass
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError('the default scenario paper_default.yaml was not found: ' + ', '.join(map(str, candidates)))


# Scenario files come from anywhere: bounded before they are parsed. The shipped ones are ~1 KB.
MAX_SCENARIO_BYTES = 1 << 20
MAX_SCENARIO_DEPTH = 10  # mappings and lists within each other; the format needs 4
MAX_TURNS = 10_000
MAX_NAME_CHARS = 200


def _check_nesting(text: str, path: pathlib.Path) -> None:
    """Refuses deep nesting, and aliases (which can multiply a small file into a huge structure),
    from the token stream, which (unlike composing) does not recurse."""
    depth = 0
    try:
        for token in yaml.scan(text, Loader=yaml.SafeLoader):
            if isinstance(token, yaml.AliasToken):
                raise ParameterError(f'scenario file {path}: YAML aliases (*name) are not allowed in a scenario')
            if isinstance(
                token,
                (
                    yaml.BlockMappingStartToken,
                    yaml.BlockSequenceStartToken,
                    yaml.FlowMappingStartToken,
                    yaml.FlowSequenceStartToken,
                ),
            ):
                depth += 1
                if depth > MAX_SCENARIO_DEPTH:
                    raise ParameterError(f'scenario file {path} nests deeper than {MAX_SCENARIO_DEPTH} levels')
            elif isinstance(token, (yaml.BlockEndToken, yaml.FlowMappingEndToken, yaml.FlowSequenceEndToken)):
                depth -= 1
    except yaml.YAMLError as exc:
        raise ParameterError(f'scenario file {path} is not valid YAML: {exc}') from None


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing a key repeated within one mapping (it would keep the last
    silently: a file with two `alpha`s flew with the second)."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                repeated = key in seen
            except TypeError:  # an unhashable key: construct_mapping below says so
                break
            if repeated:
                raise yaml.constructor.ConstructorError(
                    None, None, f'the key {short(key)} appears twice', key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def read_scenario_file(path: pathlib.Path) -> dict:
    """A scenario file's mapping, refusing a file over MAX_SCENARIO_BYTES or nested too deeply."""
    try:
        size = path.stat().st_size
        if size > MAX_SCENARIO_BYTES:
            raise ParameterError(f'scenario file {path} is {size} bytes; at most {MAX_SCENARIO_BYTES} are read')
        with open(path, 'rb') as f:
            raw = f.read(MAX_SCENARIO_BYTES + 1)  # the file may grow after the stat
    except FileNotFoundError:
        raise ParameterError(f'scenario file {path} does not exist') from None
    except OSError as exc:
        raise ParameterError(f'scenario file {path} cannot be read: {exc.strerror}') from None
    if len(raw) > MAX_SCENARIO_BYTES:
        raise ParameterError(f'scenario file {path} is over {MAX_SCENARIO_BYTES} bytes')
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError:
        raise ParameterError(f'scenario file {path} is not UTF-8 text') from None
    _check_nesting(text, path)
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader) or {}  # noqa: S506 (a safe loader)
    except yaml.YAMLError as exc:
        raise ParameterError(f'scenario file {path} is not valid YAML: {exc}') from None
    if not isinstance(data, dict):
        raise ParameterError(f'scenario file {path} must hold a mapping, got {type(data).__name__}')
    return data


def scenario_data(path: str | pathlib.Path | None = None, overrides: dict | None = None) -> dict:
    """A scenario file's contents with overrides applied, unchecked: what :func:`load_scenario`
    checks, and what a run writes down as the scenario it ran.

    Overrides are dotted (``{'planner.alpha': 0.8}``) or nested by section
    (``{'run': {'seed': 4}}``); either way only the fields named change, the rest of the section
    stays as the file has it."""
    path = pathlib.Path(path) if path else default_scenario_path()
    data = read_scenario_file(path)
    for dotted, value in (overrides or {}).items():
        section, _, key = str(dotted).partition('.')
        if key:
            value = {key: value}
        elif not (section in _SECTIONS and isinstance(value, dict)):
            data[section] = value  # a vector, bob_turns or the name: replaced whole
            continue
        current = data.get(section)
        data[section] = dict(current if isinstance(current, dict) else {}, **value)
    return data


def parse_overrides(items: list[str]) -> dict:
    """``--set SECTION.NAME=VALUE`` items (run, isac-reproduce) as dotted overrides, each value
    read as YAML (``0.8``, ``[1, 2]``, ``true``)."""
    overrides = {}
    for item in items:
        key, sep, value = item.partition('=')
        if not sep or '.' not in key:
            raise ParameterError(f'--set {item!r}: expected SECTION.NAME=VALUE, e.g. planner.alpha=0.8')
        try:
            overrides[key] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise ParameterError(f'--set {item!r}: the value is not valid YAML') from None
    return overrides


def check_graph_run(scenario: Scenario) -> None:
    """What the node graph cannot fly, refused before anything is built, naming the value and the
    way out: a run longer than Eve's whole path in one message (topics.EVE_PATH_MAX_POSES)."""
    most = topics.EVE_PATH_MAX_POSES - 1
    if scenario.run.slots > most:
        raise ParameterError(
            f'run.slots = {scenario.run.slots}: a run of the node graph flies at most {most} slots '
            f"(Eve's path goes out as one message of a pose per slot); set run.slots (run --slots N) "
            'or use the batch loop (isac-reproduce), which has no such bound'
        )


def load_scenario(path: str | pathlib.Path | None = None, overrides: dict | None = None) -> Scenario:
    path = pathlib.Path(path) if path else default_scenario_path()
    return scenario_from_dict(scenario_data(path, overrides), name=str(path))


@dataclass
class SlotWorld:
    """Everything the world shows in slot n."""

    slot: int
    uav_xy: np.ndarray
    bob_state: np.ndarray  # truth x[n] = [x_b, v_x, y_b, v_y]
    eve_xy: np.ndarray
    echo_delay_s: np.ndarray
    echo_doppler_hz: np.ndarray
    echo_snr_db: np.ndarray
    feedback: FeedbackReport | None
    # radar.model: waveform: the slot's received frame Y[k, m] (the echo arrays above are then
    # empty: what the radar sees of the echoes is the front end's to find in the frame).
    radar_frame: np.ndarray | None = None
    # jammer.enabled: the jammer UAV's j[n] and the power it sends in slot n (NaN without one).
    jammer_xy: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    jammer_power_w: float = math.nan


class World:
    """Steps the world one slot at a time: :meth:`observe` slot n, then :meth:`advance` with q[n+1]."""

    BOB_ECHO = 0  # Bob's echo is the first of a slot's echoes, then Eve's (if she has one), then the clutter
    EVE_ECHO = 1

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        # A sixth generator for the Doppler noise, a seventh for Eve's echo, an eighth for the radar
        # frame's phases and noise: the first five children are the same whatever the count, so
        # adding them left every earlier draw (and the paper's figures) as it was.
        seeds = np.random.SeedSequence(scenario.run.seed).spawn(8)
        (
            self.motion_rng,
            self.echo_rng,
            self.feedback_rng,
            self.clutter_rng,
            eve_rng,
            self.doppler_rng,
            self.eve_echo_rng,
            self.radar_rng,
        ) = (np.random.default_rng(s) for s in seeds)
        self.eve_offset_xy = scenario.run.eve_path_error_std_m * eve_rng.standard_normal(2)
        self.slot = 0
        start = scenario.bob_start_xy
        self.bob_state = np.array([start[0], scenario.bob_velocity_mps[0], start[1], scenario.bob_velocity_mps[1]])
        self.uav_xy = np.clip(scenario.uav_start, 0.0, [scenario.system.area_x_m, scenario.system.area_y_m])
        self.uav_velocity_xy = np.zeros(2)
        # A jammer UAV (jammer.enabled) starts where the scenario puts it, silent until its first plan.
        self.jammer_xy, self.jammer_power_w = np.full(2, np.nan), math.nan
        if scenario.jammer.enabled:
            self.jammer_xy = np.clip(scenario.jammer_start, 0.0, [scenario.system.area_x_m, scenario.system.area_y_m])
            self.jammer_power_w = 0.0
        self._turns = {t.slot: t.velocity_mps for t in scenario.bob_turns}
        self._phi = np.eye(4)
        self._phi[model.IX, model.IVX] = self._phi[model.IY, model.IVY] = scenario.system.slot_s
        pos, vel = scenario.run.bob_position_noise_std_m, scenario.run.bob_velocity_noise_std_mps
        self._q_std = np.zeros(4)
        self._q_std[[model.IX, model.IY]], self._q_std[[model.IVX, model.IVY]] = pos, vel

    def is_feedback_slot(self, slot: int) -> bool:
        return slot % self.scenario.tracker.tracking_period_slots == 0

    def observe(self, radar_interference_w: float | None = None) -> SlotWorld:
        """Slot n as the UAV sees it. ``radar_interference_w``: noise from outside at the UAV's own
        radar receiver, white over the band (None: the world's jammer's, isac_common.jamming.at_radar_w;
        none without one): it lowers every echo's SNR in the waveform model's frame (the measurement
        model has no SNR)."""
        sc, sys_ = self.scenario, self.scenario.system
        n = self.slot
        if radar_interference_w is None:
            radar_interference_w = (
                jamming.at_radar_w(sys_, sc.jammer, self.uav_xy, self.jammer_xy, self.jammer_power_w)
                if sc.jammer.enabled
                else 0.0
            )
        jammer_xy, jammer_power_w = self.jammer_xy.copy(), self.jammer_power_w
        bob_xy = model.state_position_xy(self.bob_state)
        true_range = float(model.slant_range_m(self.uav_xy, bob_xy, sys_.altitude_m))
        measured = true_range + sc.run.echo_noise_std_m * self.echo_rng.standard_normal()
        rate = float(
            model.range_rate_mps(
                self.uav_xy, self.uav_velocity_xy, bob_xy, model.state_velocity_xy(self.bob_state), sys_.altitude_m
            )
        )
        ranges = [measured]
        true_ranges = [true_range]  # what the waveform model's frame is made of (no eq. (4) error)
        dopplers = [float(model.doppler_from_range_rate_hz(rate, sys_.carrier_hz))]
        snrs = [sc.run.echo_snr_db]
        eve_xy = self.eve_xy(n)
        eve_doppler_noise = 0.0
        if sc.has_eve_echo:  # second, after Bob's (World.EVE_ECHO)
            noise = self.eve_echo_rng.standard_normal(2)
            true_ranges.append(float(model.slant_range_m(self.uav_xy, eve_xy, sys_.altitude_m)))
            ranges.append(true_ranges[-1] + sc.run.echo_noise_std_m * noise[0])
            eve_rate = model.range_rate_mps(
                self.uav_xy, self.uav_velocity_xy, eve_xy, self.eve_velocity_xy(n), sys_.altitude_m
            )
            dopplers.append(float(model.doppler_from_range_rate_hz(eve_rate, sys_.carrier_hz)))
            snrs.append(sc.run.eve_echo_snr_db)
            eve_doppler_noise = sc.run.echo_doppler_std_hz * noise[1]
        for _ in range(sc.run.clutter_echoes):
            ranges.append(float(self.clutter_rng.uniform(sys_.altitude_m, sys_.max_range_m)))
            true_ranges.append(ranges[-1])
            dopplers.append(float(self.clutter_rng.normal(0.0, 50.0)))
            snrs.append(float(self.clutter_rng.uniform(0.0, sc.run.echo_snr_db)))
        # Every echo's Doppler carries the same noise, drawn whatever the std so that the stream does
        # not shift with it; Eve's from her own generator, so that her echo shifts no other draw.
        doppler_hz = np.array(dopplers)
        not_eve = [k for k in range(len(doppler_hz)) if not (sc.has_eve_echo and k == self.EVE_ECHO)]
        doppler_hz[not_eve] += sc.run.echo_doppler_std_hz * self.doppler_rng.standard_normal(len(not_eve))
        if sc.has_eve_echo:
            doppler_hz[self.EVE_ECHO] += eve_doppler_noise
        feedback = None
        if self.is_feedback_slot(n):
            noise = self.feedback_rng.standard_normal(4)
            pos_std, vel_std = sc.run.feedback_position_std_m, sc.run.feedback_velocity_std_mps
            feedback = FeedbackReport(
                position_xy=bob_xy + pos_std * noise[[0, 2]],
                velocity_xy=model.state_velocity_xy(self.bob_state) + vel_std * noise[[1, 3]],
                cov=np.diag([pos_std**2, vel_std**2, pos_std**2, vel_std**2]),
            )
        if sc.waveform:
            # The frame of eq. (1): every reflector at its true range and Doppler, its strength from
            # the radar equation, its phase uniform; the error is what the front end makes of it.
            rcs = [sc.radar.bob_rcs_dbsm] + [sc.radar.eve_rcs_dbsm] * sc.has_eve_echo
            rcs += [sc.radar.clutter_rcs_dbsm] * sc.run.clutter_echoes
            return SlotWorld(
                slot=n,
                uav_xy=self.uav_xy.copy(),
                bob_state=self.bob_state.copy(),
                eve_xy=eve_xy,
                echo_delay_s=np.empty(0),
                echo_doppler_hz=np.empty(0),
                echo_snr_db=np.empty(0, dtype=np.float32),
                feedback=feedback,
                radar_frame=self.radar_frame(
                    n, np.array(true_ranges), np.array(dopplers), np.array(rcs), radar_interference_w
                ),
                jammer_xy=jammer_xy,
                jammer_power_w=jammer_power_w,
            )
        return SlotWorld(
            slot=n,
            uav_xy=self.uav_xy.copy(),
            bob_state=self.bob_state.copy(),
            eve_xy=eve_xy,
            echo_delay_s=model.delay_from_range_s(np.array(ranges)),
            echo_doppler_hz=doppler_hz,
            echo_snr_db=np.array(snrs, dtype=np.float32),
            feedback=feedback,
            jammer_xy=jammer_xy,
            jammer_power_w=jammer_power_w,
        )

    def radar_frame(
        self,
        slot: int,
        ranges_m: np.ndarray,
        dopplers_hz: np.ndarray,
        rcs_dbsm: np.ndarray,
        interference_w: float = 0.0,
    ) -> np.ndarray:
        """The received frame of a slot's sensing symbols, its noise and phases from radar_rng; the
        frame's noise is the receiver's plus ``interference_w`` (each SNR scaled by N / (N + I))."""
        sc = self.scenario
        num = sc.numerology
        symbols = ofdm_radar.transmit_symbols(sc.radar.symbol_seed, slot, num)
        snr = ofdm_radar.echo_snr(sc.system, sc.radar, ranges_m, rcs_dbsm)
        if interference_w > 0.0:
            receiver_w = ofdm_radar.noise_power_w(sc.system.bandwidth_hz, sc.radar.noise_figure_db)
            snr = snr * receiver_w / (receiver_w + interference_w)
        phases = np.exp(2j * np.pi * self.radar_rng.uniform(size=len(ranges_m)))
        return ofdm_radar.synthesise(
            symbols, model.delay_from_range_s(ranges_m), dopplers_hz, np.sqrt(snr) * phases, num, self.radar_rng
        )

    def eve_velocity_xy(self, slot: int) -> np.ndarray:
        """Eve's true velocity over slot n: her path is straight, held at the area's edge."""
        return (self.eve_xy(slot + 1) - self.eve_xy(slot)) / self.scenario.system.slot_s

    def eve_xy(self, slot: int) -> np.ndarray:
        """Where Eve truly is: her known path, off by the run's error, inside the area."""
        return np.clip(
            self.scenario.eve_xy(slot) + self.eve_offset_xy,
            0.0,
            [self.scenario.system.area_x_m, self.scenario.system.area_y_m],
        )

    def fly_to(self, waypoint_xy: np.ndarray | None, start_xy=None, step_m: float | None = None) -> np.ndarray:
        """The flight controller: from ``start_xy`` (the ISAC UAV's q[n]) towards the waypoint, at most
        ``step_m`` (V_max dt), never out of the area; no usable waypoint: it holds."""
        sys_ = self.scenario.system
        start = self.uav_xy if start_xy is None else start_xy
        step_m = sys_.step_m if step_m is None else step_m
        target = start if waypoint_xy is None or not np.all(np.isfinite(waypoint_xy)) else waypoint_xy
        step = np.asarray(target, dtype=float) - start
        dist = float(np.hypot(*step))
        if dist > step_m:
            step = step * (step_m / dist)
        return np.clip(start + step, 0.0, [sys_.area_x_m, sys_.area_y_m])

    def advance(
        self,
        waypoint_xy: np.ndarray | None,
        jammer_waypoint_xy: np.ndarray | None = None,
        jammer_power_w: float | None = None,
    ) -> None:
        """Slot n + 1: the ISAC UAV flies to q[n+1]; a jammer UAV to its waypoint (its own step),
        and sends its power from then on. A jammer given no waypoint holds; given no usable power
        (none, or not in [0, p_max]) its radio falls silent: a dead man's switch, for noise sent
        with nobody planning for it falls on Bob as much as on Eve."""
        sys_ = self.scenario.system
        if self.scenario.jammer.enabled:
            jammer = self.scenario.jammer
            self.jammer_xy = self.fly_to(jammer_waypoint_xy, self.jammer_xy, jammer.v_max_mps * sys_.slot_s)
            if jammer_power_w is not None and 0.0 <= jammer_power_w <= jamming.max_power_w(jammer) * (1.0 + 1e-9):
                self.jammer_power_w = float(jammer_power_w)
            else:
                self.jammer_power_w = 0.0
        new_uav = self.fly_to(waypoint_xy)
        self.uav_velocity_xy = (new_uav - self.uav_xy) / sys_.slot_s
        self.uav_xy = new_uav
        x = self._phi @ self.bob_state
        noise = self.motion_rng.standard_normal(4)
        if self.scenario.run.bob_process_noise:
            x = x + self._q_std * noise
        self.slot += 1
        if self.slot in self._turns:
            x[model.IVX], x[model.IVY] = self._turns[self.slot]
        # Bob keeps to the area: his road does not leave it.
        x[model.IX] = min(max(x[model.IX], 0.0), sys_.area_x_m)
        x[model.IY] = min(max(x[model.IY], 0.0), sys_.area_y_m)
        self.bob_state = x
