"""Parameter specifications: the one place that defines each parameter's default, range and meaning.

Every tunable value of the project is a field of one of the dataclasses below, declared with
:func:`spec_field`. The same specification serves four users, so they cannot drift apart:

* the dataclass's own validation (``__post_init__``), used by the batch runner and the tests;
* the ROS nodes, which declare one ROS parameter per field with a ``ParameterDescriptor``
  built from it (``isac_ros.ros_params``);
* the parameter YAML files under each package's ``config/``, which are rendered from it
  (:func:`render_yaml`) and checked against it by the tests;
* the parameter table of docs/parameters.md.

No rclpy here: this module is core code.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence, cast

import numpy as np

from . import topics


class ParameterError(ValueError):
    """A parameter value outside its allowed range; the message names parameter, value and range."""


@dataclass(frozen=True)
class ParamSpec:
    """What one parameter is, what it defaults to and which values it accepts."""

    name: str
    default: Any
    description: str
    unit: str = ''
    symbol: str = ''
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] | None = None
    dynamic: bool = False

    @property
    def kind(self) -> type:
        return type(self.default)

    def range_text(self) -> str:
        if self.kind is str and self.choices is None:
            return 'any string'
        if self.choices is not None:
            return 'one of ' + ', '.join(repr(c) for c in self.choices)
        lo = '-inf' if self.low is None else _fmt(self.low)
        hi = 'inf' if self.high is None else _fmt(self.high)
        left = '(' if (self.low is None or self.low_open) else '['
        right = ')' if (self.high is None or self.high_open) else ']'
        return f'{left}{lo}, {hi}{right}'

    def check(self, value: Any) -> Any:
        """Return ``value`` converted to this parameter's type, or raise :class:`ParameterError`."""
        where = f"parameter '{self.name}'"
        if self.kind is str:
            if not isinstance(value, str) or (self.choices is not None and value not in self.choices):
                allowed = self.range_text() if self.choices is not None else 'a string'
                raise ParameterError(f'{where} = {value!r} is not allowed: must be {allowed}')
            return value
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            raise ParameterError(
                f'{where} = {value!r} has type {type(value).__name__}: must be a number in {self.range_text()}'
            )
        if self.kind is int:
            if isinstance(value, float) and not value.is_integer():
                raise ParameterError(f'{where} = {value!r} must be a whole number in {self.range_text()}')
            value = int(cast(float, value))  # a Real: int() takes it
        else:
            value = float(value)
        if math.isnan(value) or math.isinf(value):
            raise ParameterError(f'{where} = {value!r} is not a finite number: must lie in {self.range_text()}')
        too_low = self.low is not None and (value <= self.low if self.low_open else value < self.low)
        too_high = self.high is not None and (value >= self.high if self.high_open else value > self.high)
        if too_low or too_high:
            unit = f' {self.unit}' if self.unit else ''
            raise ParameterError(f'{where} = {_fmt(value)}{unit} is outside its allowed range {self.range_text()}')
        return value


def _fmt(x: float) -> str:
    return repr(x) if isinstance(x, int) else f'{x:g}'


def spec_field(
    default: Any,
    description: str,
    *,
    unit: str = '',
    symbol: str = '',
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    choices: Sequence[str] | None = None,
    dynamic: bool = False,
) -> Any:
    """A dataclass field that carries its :class:`ParamSpec` (its name is filled in from the field)."""
    spec = ParamSpec(
        name='',
        default=default,
        description=description,
        unit=unit,
        symbol=symbol,
        low=low,
        high=high,
        low_open=low_open,
        high_open=high_open,
        choices=tuple(choices) if choices is not None else None,
        dynamic=dynamic,
    )
    return field(default=default, metadata={'spec': spec})


def specs_of(cls_or_obj: Any, prefix: str = '') -> tuple[ParamSpec, ...]:
    """The specs of a parameter dataclass, in declaration order, each named after its field (with
    ``prefix`` before it: the ROS name of a group that several nodes declare, ``eve_source``)."""
    return _specs_of_class(cls_or_obj if isinstance(cls_or_obj, type) else type(cls_or_obj), prefix)


@functools.lru_cache(maxsize=None)
def _specs_of_class(cls: type, prefix: str) -> tuple[ParamSpec, ...]:
    # Once per class and prefix: every construction of a parameter set checks its fields against
    # them (the jammer's planner makes a system a block, issue 28), and the specs never change.
    return tuple(
        dataclasses.replace(f.metadata['spec'], name=prefix + f.name)
        for f in dataclasses.fields(cls)
        if 'spec' in f.metadata
    )


class Validated:
    """Mixin: a dataclass whose fields are all checked against their specs on construction."""

    def __post_init__(self) -> None:
        for spec in specs_of(self):
            object.__setattr__(self, spec.name, spec.check(getattr(self, spec.name)))
        self._check_relations()

    def _check_relations(self) -> None:
        """Checks that involve more than one field; overridden where such a rule exists."""

    @classmethod
    def from_mapping(cls, values: dict[str, Any], *, where: str = '') -> Any:
        """Build from a mapping, refusing keys that are not parameters of this class."""
        known = {s.name for s in specs_of(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            prefix = f'{where}: ' if where else ''
            raise ParameterError(
                f'{prefix}unknown parameter(s) {", ".join(unknown)}; known: {", ".join(sorted(known))}'
            )
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        return {s.name: getattr(self, s.name) for s in specs_of(self)}


@dataclass(frozen=True)
class SystemParams(Validated):
    """Shared physical constants of the scenario (the paper's Section V; SI units).

    The paper leaves ``tx_power_dbm`` (p_0) and the carrier frequency unstated: the values
    below are this project's choice (see docs/parameters.md, "Values the paper leaves open").
    """

    area_x_m: float = spec_field(
        1000.0, 'Side of the flight area along x (paper L_x)', unit='m', symbol='L_x', low=0.0, low_open=True, high=1e6
    )
    area_y_m: float = spec_field(
        1000.0, 'Side of the flight area along y (paper L_y)', unit='m', symbol='L_y', low=0.0, low_open=True, high=1e6
    )
    slot_s: float = spec_field(
        0.1, 'Duration of one time slot (paper Delta t)', unit='s', symbol='dt', low=0.0, low_open=True, high=10.0
    )
    altitude_m: float = spec_field(
        50.0, 'Constant UAV altitude (paper H)', unit='m', symbol='H', low=0.0, low_open=True, high=1e4
    )
    v_max_mps: float = spec_field(
        50.0, 'Largest UAV ground speed (paper V_max)', unit='m/s', symbol='V_max', low=0.0, low_open=True, high=1000.0
    )
    rho0_db: float = spec_field(
        -60.0, 'Channel power gain at 1 m (paper rho_0)', unit='dB', symbol='rho_0', low=-200.0, high=0.0
    )
    noise_bob_dbm: float = spec_field(
        -100.0, 'Noise power at Bob (paper sigma^2)', unit='dBm', symbol='sigma^2', low=-250.0, high=50.0
    )
    noise_eve_dbm: float = spec_field(
        -100.0, 'Noise power at Eve (paper sigma_e^2)', unit='dBm', symbol='sigma_e^2', low=-250.0, high=50.0
    )
    bandwidth_hz: float = spec_field(
        1e6, 'Channel bandwidth (paper B)', unit='Hz', symbol='B', low=0.0, low_open=True, high=1e12
    )
    tx_power_dbm: float = spec_field(
        20.0,
        'UAV transmit power (paper p_0; not stated there, chosen)',
        unit='dBm',
        symbol='p_0',
        low=-100.0,
        high=60.0,
    )
    carrier_hz: float = spec_field(
        2.4e9,
        'Carrier frequency, for Doppler (not stated in the paper, chosen)',
        unit='Hz',
        symbol='f_c',
        low=0.0,
        low_open=True,
        high=1e12,
    )

    @property
    def tx_power_w(self) -> float:
        return dbm_to_watt(self.tx_power_dbm)

    @property
    def rho0(self) -> float:
        return db_to_linear(self.rho0_db)

    @property
    def noise_bob_w(self) -> float:
        return dbm_to_watt(self.noise_bob_dbm)

    @property
    def noise_eve_w(self) -> float:
        return dbm_to_watt(self.noise_eve_dbm)

    @property
    def snr_ref_bob(self) -> float:
        """p_0 rho_0 / sigma^2: Bob's SNR at 1 m, the constant in front of every rate formula."""
        return self.tx_power_w * self.rho0 / self.noise_bob_w

    @property
    def snr_ref_eve(self) -> float:
        return self.tx_power_w * self.rho0 / self.noise_eve_w

    @property
    def step_m(self) -> float:
        """V_max * dt: the farthest the UAV flies in one slot (constraint (14))."""
        return self.v_max_mps * self.slot_s

    @property
    def max_range_m(self) -> float:
        """The largest UAV-to-ground range the area allows: a diagonal at altitude H."""
        return math.sqrt(self.altitude_m**2 + self.area_x_m**2 + self.area_y_m**2)


# The Doppler std of one slot's echo: coherent integration over dt = 0.1 s resolves 1 / dt = 10 Hz, and
# a peak taken as its FFT bin (no interpolation) is off by a uniform error over the bin, std
# (1 / dt) / sqrt(12) = 2.89 Hz. Interpolating between bins does better at high SNR (the single-tone
# bound at 20 dB is about 0.4 Hz); the bin-limited value is the conservative default.
DOPPLER_STD_ONE_SLOT_HZ = round(1.0 / (0.1 * math.sqrt(12.0)), 2)
# PDA's clutter model by default, from what the simulator makes: cluttered.yaml's 5 echoes a slot at
# uniform ranges over [H, sqrt(H^2 + L_x^2 + L_y^2)] = [50, 1415] m, and a Doppler of std 50 Hz
# (3.1 m/s of range rate at 2.4 GHz), taken as uniform over 6 std.
CLUTTER_DENSITY_PER_M = round(5.0 / (math.sqrt(50.0**2 + 2 * 1000.0**2) - 50.0), 5)
CLUTTER_RANGE_RATE_WIDTH_MPS = round(6.0 * 50.0 * 299_792_458.0 / (2.0 * 2.4e9), 2)


@dataclass(frozen=True)
class TrackerParams(Validated):
    """EKF of Section IV-A and the uplink feedback of Section V."""

    sigma_x_m: float = spec_field(
        1.0,
        'Process noise std of Bob x position per slot (paper sigma_x)',
        unit='m',
        symbol='sigma_x',
        low=0.0,
        low_open=True,
        high=1e3,
    )
    sigma_y_m: float = spec_field(
        1.0,
        'Process noise std of Bob y position per slot (paper sigma_y)',
        unit='m',
        symbol='sigma_y',
        low=0.0,
        low_open=True,
        high=1e3,
    )
    sigma_vx_mps: float = spec_field(
        0.5,
        'Process noise std of Bob x velocity per slot (paper sigma_vx)',
        unit='m/s',
        symbol='sigma_vx',
        low=0.0,
        low_open=True,
        high=1e3,
    )
    sigma_vy_mps: float = spec_field(
        0.5,
        'Process noise std of Bob y velocity per slot (paper sigma_vy)',
        unit='m/s',
        symbol='sigma_vy',
        low=0.0,
        low_open=True,
        high=1e3,
    )
    sigma_range_m: float = spec_field(
        2.0,
        'Range measurement noise std (paper sigma_d); used when a Range message carries variance 0',
        unit='m',
        symbol='sigma_d',
        low=0.0,
        low_open=True,
        high=1e4,
    )
    measurement: str = spec_field(
        'range',
        "What the EKF updates with: 'range' (the paper) or 'range_doppler' "
        "(range and range rate from the echo's Doppler, a 2-d update; needs the UAV's "
        'velocity, taken from its poses of this slot and the last)',
        choices=('range', 'range_doppler'),
    )
    sigma_doppler_hz: float = spec_field(
        DOPPLER_STD_ONE_SLOT_HZ,
        'Doppler noise std the filter assumes '
        "(range_doppler); the default is that of one slot's coherent "
        'integration (run.echo_doppler_std_hz)',
        unit='Hz',
        symbol='sigma_f',
        low=0.0,
        low_open=True,
        high=1e6,
    )
    association: str = spec_field(
        'nearest',
        "Which echo updates Bob's track: 'nearest' (the one whose range "
        "is nearest his predicted range, the paper's setting) or 'pda' (probabilistic "
        "data association over every echo in sensing's gate, weighted by its likelihood "
        'against clutter)',
        choices=('nearest', 'pda'),
    )
    clutter_density_per_m: float = spec_field(
        CLUTTER_DENSITY_PER_M,
        "PDA: clutter echoes per metre of range (default: cluttered.yaml's 5 a slot over the area's ranges)",
        unit='1/m',
        symbol='lambda',
        low=0.0,
        low_open=True,
        high=1e3,
    )
    clutter_range_rate_width_mps: float = spec_field(
        CLUTTER_RANGE_RATE_WIDTH_MPS,
        'PDA with range_doppler: the '
        'range-rate interval clutter spreads over (its density there '
        "is uniform); default: 6 std of the simulator's 50 Hz",
        unit='m/s',
        low=0.0,
        low_open=True,
        high=1e4,
    )
    detection_probability: float = spec_field(
        0.99,
        "PDA: probability that Bob's echo is among the slot's echoes",
        symbol='P_D',
        low=0.0,
        low_open=True,
        high=1.0,
    )
    tracking_period_slots: int = spec_field(
        10, 'Slots per tracking period; Bob feeds back at each start', unit='slots', symbol='K', low=1, high=100000
    )
    gate_probability: float = spec_field(
        0.0,
        'Innovation gate: chi-square probability (1 dof) above which a range is rejected; 0 turns the gate off',
        symbol='P_G',
        low=0.0,
        high=1.0,
        high_open=True,
    )
    init_position_std_m: float = spec_field(
        1.0,
        'Std of the position in a feedback report that carries no covariance',
        unit='m',
        low=0.0,
        low_open=True,
        high=1e4,
    )
    init_velocity_std_mps: float = spec_field(
        0.5,
        'Std of the velocity in a feedback report that carries no covariance',
        unit='m/s',
        low=0.0,
        low_open=True,
        high=1e3,
    )


@dataclass(frozen=True)
class PlannerParams(Validated):
    """Trajectory design of Sections III and IV-B (problem (17) by SCA through (30))."""

    alpha: float = spec_field(
        0.5, "Weight of Bob's rate against Eve's leakage (paper alpha)", symbol='alpha', low=0.0, high=1.0, dynamic=True
    )
    sca_tolerance_bps: float = spec_field(
        1.0,
        'SCA stop: change of the true objective (17) between iterations (paper epsilon)',
        unit='bit/s',
        symbol='epsilon',
        low=0.0,
        low_open=True,
        high=1e9,
    )
    sca_max_iterations: int = spec_field(
        20, 'SCA stop: most iterations per slot (paper r_max)', symbol='r_max', low=1, high=1000
    )
    solver: str = spec_field(
        'exact',
        "Solver of the convex subproblem (30): 'exact' solves its optimality "
        "conditions directly (isac_planner.subproblem); 'ipopt' and 'sqpmethod' (qrqp) are "
        'CasADi NLP solvers',
        choices=('exact', 'ipopt', 'sqpmethod'),
    )
    certificate_max_boxes: int = spec_field(
        0,
        'Global check of each slot (isac_planner.certificate): branch and '
        'bound over the feasible disk for an upper bound on the optimum of (17), '
        'at most this many boxes; the gap to the flown point goes to '
        '/diagnostics as optimality_gap_bps, and where it finds a point better by '
        'more than certificate_tolerance_bps, SCA runs again from there '
        "(the greedy planner's problem (17) only; a horizon mode reports NaN). "
        "0: off (the paper's planner)",
        unit='boxes',
        low=0,
        high=1_000_000,
        dynamic=True,
    )
    certificate_tolerance_bps: float = spec_field(
        1000.0,
        'The global check stops once its bound is within this of the best point found (1e-3 Mbit/s)',
        unit='bit/s',
        low=0.0,
        low_open=True,
        high=1e9,
        dynamic=True,
    )
    # Beyond the paper (issue 14); each default is the paper's greedy planner, and any other value
    # plans through isac_planner.horizon (one IPOPT NLP over the horizon, rebuilt off the slot path).
    horizon_slots: int = spec_field(
        1,
        'Receding horizon: plan q[n+1..n+H] at once, maximising the sum of the '
        "slots' objectives, and fly the first (1: the paper's greedy slot)",
        unit='slots',
        symbol='H_p',
        low=1,
        high=50,
        dynamic=True,
    )
    horizon_sca_max_iterations: int = spec_field(
        5,
        'SCA stop with horizon_slots > 1: most iterations per slot. The '
        'plan carries over to the next slot as its start, so each slot goes '
        "on with the last one's optimisation (20 instead of 5: p99 solve "
        'time 3x, secrecy the same within its noise; docs/benchmarks.md)',
        low=1,
        high=1000,
        dynamic=True,
    )
    objective: str = spec_field(
        'mean',
        "Bob's rate term: 'mean' at his predicted mean (the paper); 'expected' "
        'over his Gaussian prediction (5 unscented points of its position covariance)',
        choices=('mean', 'expected'),
        dynamic=True,
    )
    eve_position_std_m: float = spec_field(
        0.0,
        "The planner's assumed std of Eve's position about her known path, "
        'per axis (0: the path is exact, as in the paper)',
        unit='m',
        low=0.0,
        high=1e3,
        dynamic=True,
    )
    eve_model: str = spec_field(
        'expected',
        "With eve_position_std_m > 0: 'expected' leakage over her Gaussian "
        "(5 unscented points) or 'worst_case' over her 95 % confidence disk (radius "
        '2.45 eve_position_std_m: the leakage at its nearest point)',
        choices=('expected', 'worst_case'),
        dynamic=True,
    )
    max_prediction_age_slots: int = spec_field(
        3,
        "Failsafe: once Bob's newest prediction is more than this many "
        'slots old, the planner stops waiting for it, holds position and '
        'reports ERROR until a fresh one arrives',
        unit='slots',
        low=1,
        high=100000,
        dynamic=True,
    )
    max_eve_path_poses: int = spec_field(
        topics.EVE_PATH_MAX_POSES,
        'Longest Eve path accepted on /isac/eve/path (a longer one is '
        'refused before it is read; the simulator sends run.slots + 1 poses)',
        unit='poses',
        low=1,
        high=10_000_000,
    )
    # Beyond the paper (issue 27): planning that keeps sensing (isac_planner.keep_sensing).
    sensing: str = spec_field(
        'none',
        "'none': the paper's planner, as if its radar did not depend on where it flies; 'bob': "
        'each waypoint kept where the next range measurement (its information at the SNR the '
        "radar equation gives there, under radar.model: waveform) holds Bob's predicted position "
        "error under max_bob_position_std_m; 'eve' (with eve.source: tracked): while Eve's track is "
        'not usable, the waypoint whose next echo tells most of her, within eve_search_share of the '
        "slot's expected objective (isac_planner.find_eve); 'both': the two together (each needs "
        'solver exact and the greedy mean mode)',
        choices=('none', 'bob', 'eve', 'both'),
        dynamic=True,
    )
    # Picked from 0.01, 0.03 and 0.1 on seeds 1-20 of the paper's scenario (docs/studies.md):
    # 0.03 and 0.1 found her as often and cost 15-280 kbit/s more.
    eve_search_share: float = spec_field(
        0.01,
        "With sensing: eve or both: the share of the slot's best expected objective (17), over "
        "Eve's particle cloud, that the planner may give up to fly where her next echo tells most",
        unit='',
        low=0.0,
        high=1.0,
        dynamic=True,
    )
    max_bob_position_std_m: float = spec_field(
        3.0,
        "With sensing: bob: the bound on Bob's position error (square root of the trace of his "
        'position covariance) after the next measurement, from its least favourable direction',
        unit='m',
        low=0.0,
        low_open=True,
        high=1e4,
        dynamic=True,
    )
    bob_range_rate: int = spec_field(
        1,
        "With sensing: bob or both and tracker.measurement: range_doppler: 1 counts the range rate's "
        'information on Bob too (a second plan, taken where the two together hold the bound and '
        "its objective is no lower, isac_planner.keep_sensing); 0: the range's alone",
        low=0,
        high=1,
        dynamic=True,
    )

    def _check_relations(self) -> None:
        if self.sensing != 'none':
            others = {
                'solver': (self.solver, 'exact'),
                'horizon_slots': (self.horizon_slots, 1),
                'objective': (self.objective, 'mean'),
                'eve_position_std_m': (self.eve_position_std_m, 0.0),
            }
            wrong = [f'{k} = {v!r} (needs {want!r})' for k, (v, want) in others.items() if v != want]
            if wrong:
                raise ParameterError(
                    f'planner.sensing = {self.sensing!r} plans the greedy slot with the exact subproblem: '
                    + ', '.join(wrong)
                )


EVE_PARAM_PREFIX = 'eve_'  # EveParams' ROS names on the nodes that declare them
RADAR_PARAM_PREFIX = (
    'radar_'  # RadarParams' ROS names on sensing_node and planner_node (the simulator reads the scenario)
)
SENSING_PARAM_PREFIX = 'sensing_'  # SensingParams' ROS names on planner_node (sensing_node declares them bare)
# TrackerParams' ROS names on planner_node (tracker_node declares them bare): planner.sensing counts the
# range rate's information on Bob where the tracker measures it, with the variance the tracker assumes.
TRACKER_PARAM_PREFIX = 'tracker_'
# JammerParams' ROS names on planner_node (jammer_node declares them bare): with jammer.enabled the
# ISAC planner plans both UAVs and shares the plan over the link (issue 28).
JAMMER_PARAM_PREFIX = 'jammer_'


@dataclass(frozen=True)
class EveParams(Validated):
    """Where the planner's Eve comes from (issue 13, part 4): her known path (the paper), or a track
    of her from her own echoes (``isac_tracker.eve``). A scenario's ``eve:`` section; on the tracker
    and the planner the ROS parameters are these names with ``eve_`` before them (``eve_source``)."""

    source: str = spec_field(
        'known_path',
        "'known_path': Eve's trajectory is known (isac/eve/path, the paper); "
        "'tracked': she is tracked from her echoes and the planner uses her predicted position "
        '(isac/eve/predicted); the simulator then gives her an echo',
        choices=('known_path', 'tracked'),
    )
    prior_x_m: float = spec_field(
        0.0, "Centre of a prior region for Eve's start, x (with prior_std_m > 0)", unit='m', low=-1e6, high=1e6
    )
    prior_y_m: float = spec_field(0.0, "Centre of a prior region for Eve's start, y", unit='m', low=-1e6, high=1e6)
    prior_std_m: float = spec_field(
        0.0,
        "Std per axis of the prior region for Eve's start; 0: none, she may be anywhere in the area",
        unit='m',
        low=0.0,
        high=1e6,
    )
    particles: int = spec_field(
        2000,
        "Particles of Eve's track: a single moving radar sees her on a ring of ranges, which a Gaussian cannot hold",
        low=100,
        high=100_000,
    )
    particle_seed: int = spec_field(
        0, "Seed of the particle filter's draws (graph and batch loop alike)", low=0, high=2**31 - 1
    )
    init_velocity_std_mps: float = spec_field(
        2.0,
        "Std per axis of Eve's velocity at the start (a pedestrian)",
        unit='m/s',
        low=0.0,
        low_open=True,
        high=100.0,
    )
    position_noise_std_m: float = spec_field(
        0.3,
        "Std per axis and slot of Eve's position in the track's motion model",
        unit='m',
        low=0.0,
        low_open=True,
        high=100.0,
    )
    velocity_noise_std_mps: float = spec_field(
        0.2,
        "Std per axis and slot of Eve's velocity in the track's motion model",
        unit='m/s',
        low=0.0,
        low_open=True,
        high=100.0,
    )
    detection_probability: float = spec_field(
        0.9,
        "Probability that Eve's echo is among a slot's other echoes",
        low=0.0,
        low_open=True,
        high=1.0,
        high_open=True,
    )
    max_position_std_m: float = spec_field(
        10.0,
        "Eve's track is used while its position std (largest axis) is at most this",
        unit='m',
        low=0.0,
        low_open=True,
        high=1e4,
    )
    lost_slots: int = spec_field(
        10,
        "Eve's track is dropped (reported) and started again from the next echoes after this many "
        'slots in a row whose echoes it does not explain (the density it predicts for her echo at '
        "each of them below the clutter's): a wide track is kept, a wrong one is not",
        unit='slots',
        low=1,
        high=100_000,
    )
    path_fallback: int = spec_field(
        1,
        "1: while Eve's track is not usable, the planner takes her known path if "
        'it has one; 0 (or no path): her last usable estimate, held',
        low=0,
        high=1,
    )


@dataclass(frozen=True)
class JammerParams(Validated):
    """A friendly jammer UAV (issue 28): a second UAV at its own altitude that sends Gaussian noise,
    heard by Eve and by Bob through the paper's path loss (isac_common.jamming). A scenario's
    ``jammer:`` section; off by default, so that every figure stays the paper's."""

    enabled: int = spec_field(
        0,
        '1: a jammer UAV flies with the ISAC UAV and its noise counts in both SINRs; 0: the paper (no jammer)',
        low=0,
        high=1,
    )
    power_dbm: float = spec_field(
        10.0,
        "The jammer's transmit power p_j: its most, with power: planned",
        unit='dBm',
        symbol='p_j',
        low=-100.0,
        high=50.0,
    )
    power: str = spec_field(
        'planned',
        "'planned': the jammer's power is a variable of each slot's plan, in [0, power_dbm]; 'fixed': "
        'it always sends at power_dbm',
        choices=('planned', 'fixed'),
    )
    altitude_m: float = spec_field(
        60.0,
        "The jammer's altitude H_j (its own: a vertical separation from the ISAC UAV at the paper's H)",
        unit='m',
        symbol='H_j',
        low=0.0,
        low_open=True,
        high=1e4,
    )
    v_max_mps: float = spec_field(
        50.0,
        "The jammer's largest ground speed",
        unit='m/s',
        low=0.0,
        low_open=True,
        high=1000.0,
    )
    bob_cancels: int = spec_field(
        0,
        "1: Bob knows the jamming sequence and cancels it (the literature's upper case: only Eve hears "
        'the noise); 0: Bob cannot, and the noise counts in his SINR as in hers',
        low=0,
        high=1,
    )
    namespace: str = spec_field(
        'uav2',
        "On the node graph: the jammer vehicle's ROS namespace (its jammer_node, its pose and waypoint, "
        'and the link topic it shares, link/jammer)',
    )
    isac_namespace: str = spec_field(
        'uav1',
        "On the node graph: the ISAC vehicle's ROS namespace, where its planner shares link/plan",
    )
    link_max_age_slots: int = spec_field(
        2,
        'On the node graph: shared state over the link between the vehicles older than this many slots is '
        "never used: the ISAC UAV then plans alone (the paper's planner) and the jammer holds, silent, "
        "over Eve's last shared estimate, until the link is back",
        unit='slots',
        low=0,
        high=1000,
    )

    def _check_relations(self) -> None:
        normalise_namespace = topics.normalise_namespace
        for name in ('namespace', 'isac_namespace'):
            try:
                if normalise_namespace(getattr(self, name)) == '/':
                    raise ValueError(f'{name} must name a namespace: each vehicle has its own')
            except ValueError as exc:
                raise ParameterError(f"parameter '{name}' = {getattr(self, name)!r}: {exc}") from None
        if normalise_namespace(self.namespace) == normalise_namespace(self.isac_namespace):
            raise ParameterError(
                f"parameter 'namespace' = {self.namespace!r} is the ISAC vehicle's too (isac_namespace): "
                'each vehicle has a namespace of its own'
            )


@dataclass(frozen=True)
class InboxParams(Validated):
    """How much a slot node buffers: inputs from outside may claim any slot."""

    max_future_slots: int = spec_field(
        10,
        'An input more than this many slots ahead of the current slot (the clock, '
        'or the newest slot done; on sim time plus the slots of wall time since the '
        'clock last moved) is refused and counted as future_input; the inbox '
        "holds at most 200 (the topics' history depth) + 4x this many slots, a new one "
        'evicting the oldest. No '
        'input of the graph runs more than 2 slots ahead',
        unit='slots',
        low=1,
        high=10000,
    )


@dataclass(frozen=True)
class LifecycleParams(Validated):
    """How an onboard (managed) node starts."""

    autostart: int = spec_field(
        0,
        'Configure and activate at start-up, without a lifecycle manager (1; the node exits '
        'with status 2 when its parameters are invalid); 0 starts unconfigured, as ROS '
        'managed nodes do, for run, launch or `ros2 lifecycle set` to drive',
        low=0,
        high=1,
    )


def db_to_linear(db: Any) -> Any:
    """10^(dB/10); works on scalars and arrays alike."""
    return 10.0 ** (np.asarray(db, dtype=float) / 10.0)


def linear_to_db(linear: Any) -> Any:
    return 10.0 * np.log10(np.asarray(linear, dtype=float))


def dbm_to_watt(dbm: Any) -> Any:
    """dBm to W: 0 dBm is 1 mW."""
    return db_to_linear(dbm) * 1e-3


def watt_to_dbm(watt: Any) -> Any:
    return linear_to_db(watt) + 30.0


def render_yaml(sections: Iterable[tuple[Any, ...]]) -> str:
    """A ROS 2 parameter file for the given (node-name, params-class) sections, documenting every
    parameter from its spec. ``'/**'`` as the node name applies to every node (shared constants)."""
    lines = [
        '# Generated from the parameter specs in isac_common/params.py; the tests check it matches.',
        '# Every value here is the default. Copy this file and pass it with --params-file to change one.',
    ]
    for node, cls, *prefix in sections:
        lines += [f'{node}:', '  ros__parameters:']
        for spec in specs_of(cls, *prefix):
            unit = f' [{spec.unit}]' if spec.unit else ''
            lines.append(
                f'    # {spec.description}{unit}; allowed {spec.range_text()}'
                + ('; may be changed while running' if spec.dynamic else '')
            )
            value = spec.default
            lines.append(f'    {spec.name}: {value!r}' if isinstance(value, str) else f'    {spec.name}: {value}')
    return '\n'.join(lines) + '\n'


# The node-specific parameter sections: sensing_node's, the scenario's run section, sim_node's
# pacing and the live view's server. Defined here with every other spec, so that each parameter of
# the project is defined once, in this file.


@dataclass(frozen=True)
class SensingParams(Validated):
    gate_m: float = spec_field(
        25.0, "Half-width of the range gate around Bob's predicted range", unit='m', low=0.0, low_open=True, high=1e5
    )
    sigma_range_m: float = spec_field(
        2.0,
        'Range noise std published as the Range variance (paper sigma_d)',
        unit='m',
        low=0.0,
        low_open=True,
        high=1e4,
    )
    max_prediction_age_slots: int = spec_field(
        3,
        "Once Bob's newest prediction is more than this many slots old "
        '(the tracker is down), stop waiting for it and pick the strongest '
        'echo, so that a restarted tracker gets ranges again',
        unit='slots',
        low=1,
        high=100000,
    )


@dataclass(frozen=True)
class RadarParams(Validated):
    """The UAV's OFDM radar (isac_common.ofdm_radar): the waveform that carries Bob's data and
    whose echoes it processes. ``model: measurement`` is the paper's eq. (4) (a range with a fixed
    Gaussian error); ``waveform`` synthesises each slot's echo frame and detects in it."""

    model: str = spec_field(
        'measurement',
        "How echoes are made: 'measurement' (the paper's eq. (4)) or 'waveform' (the frame of eq. (1), "
        'processed by the front end)',
        choices=('measurement', 'waveform'),
    )
    subcarriers: int = spec_field(
        256, 'OFDM subcarriers N over the bandwidth B (spacing B / N)', unit='', low=8, high=4096
    )
    symbols: int = spec_field(
        56, 'OFDM symbols M of a slot used for sensing (the coherent processing interval)', unit='', low=2, high=4096
    )
    cyclic_prefix_s: float = spec_field(
        12e-6,
        'Cyclic prefix; it must exceed the longest round-trip delay of the area (no inter-symbol interference)',
        unit='s',
        low=0.0,
        high=1e-2,
    )
    noise_figure_db: float = spec_field(
        7.0, 'Receiver noise figure (noise power k T0 B F)', unit='dB', low=0.0, high=40.0
    )
    antenna_gain_dbi: float = spec_field(
        0.0, 'Gain of the transmit and of the receive antenna (monostatic: the same)', unit='dBi', low=-20.0, high=40.0
    )
    bob_rcs_dbsm: float = spec_field(
        0.0, "Bob's radar cross-section (a person or a handset)", unit='dBsm', low=-60.0, high=40.0
    )
    eve_rcs_dbsm: float = spec_field(0.0, "Eve's radar cross-section", unit='dBsm', low=-60.0, high=40.0)
    clutter_rcs_dbsm: float = spec_field(
        0.0, 'Radar cross-section of each clutter scatterer', unit='dBsm', low=-60.0, high=40.0
    )
    cfar_pfa: float = spec_field(
        1e-6, 'Design false-alarm probability of the CA-CFAR detector, per cell', unit='', low=1e-12, high=0.1
    )
    cfar_guard_cells: int = spec_field(
        2, 'CFAR guard cells on each side of the cell under test, in range and in Doppler', unit='cells', low=0, high=64
    )
    cfar_training_cells: int = spec_field(
        8,
        'CFAR training cells beyond the guard cells on each side, in range and in Doppler',
        unit='cells',
        low=1,
        high=256,
    )
    max_detections: int = spec_field(
        16, 'Most detections kept a slot (the strongest; the rest are cut and counted)', unit='', low=1, high=1024
    )
    symbol_seed: int = spec_field(
        7,
        'Seed of the QPSK data symbols (the transmitter and the radar receiver share them)',
        unit='',
        low=0,
        high=2**31 - 1,
    )


@dataclass(frozen=True)
class ScenarioParams(Validated):
    """The scalar knobs of a scenario; the vectors (starts, turns, Eve's path) are checked in :class:`Scenario`."""

    slots: int = spec_field(
        300, 'Number of slots N in the run (not stated in the paper, chosen)', symbol='N', low=1, high=10_000_000
    )
    seed: int = spec_field(1, 'Seed of every random draw of the run', low=0, high=2**63 - 1)
    bob_process_noise: int = spec_field(
        1,
        "1: Bob's motion carries the paper's transition noise (sigma_x ...); 0: he follows his road exactly",
        low=0,
        high=1,
    )
    # The truth's own noise, apart from the tracker's Q (tracker.sigma_*, the filter's assumption):
    # the two default to the paper's values, and a model-mismatch study sets one without the other.
    bob_position_noise_std_m: float = spec_field(
        1.0,
        "Std of Bob's true position noise per slot and axis (the "
        "truth's sigma_x; the filter assumes tracker.sigma_x_m)",
        unit='m',
        low=0.0,
        high=1e4,
    )
    bob_velocity_noise_std_mps: float = spec_field(
        0.5,
        "Std of Bob's true velocity noise per slot and axis (the "
        "truth's sigma_v; the filter assumes tracker.sigma_vx_mps)",
        unit='m/s',
        low=0.0,
        high=1e3,
    )
    eve_path_error_std_m: float = spec_field(
        0.0,
        "Std per axis of the offset between Eve's true position and her "
        'known path (isac/eve/path), drawn once a run: the error the planner '
        'assumes with planner.eve_position_std_m',
        unit='m',
        low=0.0,
        high=1e3,
    )
    echo_noise_std_m: float = spec_field(
        2.0, "Std of the range noise on Bob's echo (paper sigma_d)", unit='m', low=0.0, high=1e4
    )
    echo_doppler_std_hz: float = spec_field(
        DOPPLER_STD_ONE_SLOT_HZ,
        "Std of the noise on each echo's Doppler "
        "(Bob's and the clutter's): one slot's coherent integration, its FFT bin "
        '1/dt = 10 Hz wide, gives (1/dt)/sqrt(12); 0: exact',
        unit='Hz',
        low=0.0,
        high=1e6,
    )
    feedback_position_std_m: float = spec_field(
        1.0, "Std of Bob's reported position", unit='m', low=0.0, low_open=True, high=1e4
    )
    feedback_velocity_std_mps: float = spec_field(
        0.5, "Std of Bob's reported velocity", unit='m/s', low=0.0, low_open=True, high=1e3
    )
    clutter_echoes: int = spec_field(0, 'Clutter echoes per slot, at uniform ranges across the area', low=0, high=1000)
    echo_snr_db: float = spec_field(20.0, "SNR reported with Bob's echo", unit='dB', low=-100.0, high=200.0)
    eve_echo: int = spec_field(
        0,
        "1: Eve reflects the UAV's signal too, an echo a slot after Bob's (with the same "
        "range and Doppler noise); 0: no echo of hers (the paper's echo set). On whenever "
        'eve.source is tracked',
        low=0,
        high=1,
    )
    eve_echo_snr_db: float = spec_field(15.0, "SNR reported with Eve's echo", unit='dB', low=-100.0, high=200.0)


@dataclass(frozen=True)
class SimNodeParams(Validated):
    """How sim_node paces the run."""

    scenario_file: str = spec_field('', 'Scenario YAML; empty: the paper default shipped with isac_sim')
    lockstep: int = spec_field(
        1, '1: advance when the next waypoint arrives (deterministic); 0: every dt of wall time', low=0, high=1
    )
    lockstep_timeout_s: float = spec_field(
        5.0,
        'Lockstep: advance anyway after this long without a waypoint (logged)',
        unit='s',
        low=0.0,
        low_open=True,
        high=3600.0,
    )
    start_delay_s: float = spec_field(
        3.0,
        'Wall time to wait before slot 0 (at least; also until every node '
        'is discovered). DDS discovery between processes that start together can '
        'take about 2 s to complete on all pairs',
        unit='s',
        low=0.0,
        high=600.0,
    )
    recorder_wait_s: float = spec_field(
        0.0,
        "Before slot 0, wait up to this long (after the graph is ready) for the recorder's OK status "
        'that it has matched every writer (run sets it): a node that dies before the recorder matched '
        'its writers takes what it published with it. 0: do not wait',
        unit='s',
        low=0.0,
        high=600.0,
    )
    graph_check: int = spec_field(
        1,
        'Lockstep: 1: an onboard node missing from the ROS graph makes the run degraded '
        'at once; 0: only the lockstep timeout does',
        low=0,
        high=1,
    )
    counters_file: str = spec_field(
        '',
        "Where to write the simulator's own counts (JSON) when it is done or "
        'stopped: a record that does not go over DDS, for the run summary. Empty: '
        'none',
    )
    stall_restart_slots: int = spec_field(
        200,
        'An onboard node that sends no status for this many slots while '
        'the simulator flies on is declared stalled (logged, for run to restart '
        "it): past the 200 slots of its inputs' history it could not catch up "
        'exactly. 0: never',
        unit='slots',
        low=0,
        high=1_000_000,
    )
    exit_when_done: int = spec_field(
        1,
        "1: exit after the last slot; 0: stay up, its topics' history still there "
        'for a late recorder, until stopped (run does the stopping)',
        low=0,
        high=1,
    )


@dataclass(frozen=True)
class JammerNodeParams(Validated):
    """How jammer_node ends a run (a jammer vehicle's own ``run --vehicle jammer``)."""

    last_slot: int = spec_field(
        0,
        "The run's last slot (run.slots - 1): once it has decided it, the node says 'done:' in its log, "
        'for a run of the jammer vehicle alone to end on. 0: never (a run of both vehicles ends on '
        "the simulator's word)",
        unit='slots',
        low=0,
        high=100_000_000,
    )


@dataclass(frozen=True)
class FoxgloveViewParams(Validated):
    """The live view's server."""

    port: int = spec_field(
        8765, 'TCP port of the Foxglove WebSocket server (always bound to 127.0.0.1)', low=1, high=65535
    )
