"""The closed loop as a plain loop over the core objects: world, sensing front end, EKF, SCA.

The same slot order as the ROS graph (ARCHITECTURE.md, "One slot, in order"), with the same
rounding the wire applies (float32 ranges), so that the graph and this loop agree for a seed.
The batch runner and the figures use this loop; the graph's equivalence test compares with it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from isac_planner.eve_source import PlannerEve
from isac_planner.horizon import make_planner, plan_next
from isac_planner.jammer_plan import JammerDecision, JointPlanner
from isac_sensing.information import RangeInformation
from isac_common import jamming, model, ofdm_radar
from isac_common.link import SharedPlan
from isac_sensing.frontend import echoes_of, front_end_for
from isac_sensing.sensing import pick_bob_echo, predicted_range_m, range_variance
from isac_tracker.ekf import BobTracker
from isac_tracker.eve import EveTracker

from .world import Scenario, World

RECORD_FIELDS = (
    'uav_xy',
    'bob_xy',
    'bob_velocity_xy',
    'eve_xy',
    'range_m',
    'filtered_xy',
    'predicted_next_xy',
    'waypoint_xy',
    'rate_bob_bps',
    'rate_eve_bps',
    'secrecy_bps',
    'solve_time_s',
    'sca_iterations',
    'optimality_gap_bps',
    'nees',
    'bob_echo_chosen',
    'eve_estimate_xy',
    'eve_track_usable',
    'eve_planned_xy',
    'eve_searching',
    'jammer_xy',
    'jammer_power_w',
)


@dataclass
class RunRecord:
    """Per-slot arrays of one run (slot n in row n)."""

    scenario: Scenario
    uav_xy: np.ndarray
    bob_xy: np.ndarray
    bob_velocity_xy: np.ndarray  # the truth's, for the tracking bound (isac_tracker.pcrb)
    eve_xy: np.ndarray
    range_m: np.ndarray
    filtered_xy: np.ndarray
    predicted_next_xy: np.ndarray
    waypoint_xy: np.ndarray
    rate_bob_bps: np.ndarray
    rate_eve_bps: np.ndarray
    secrecy_bps: np.ndarray
    solve_time_s: np.ndarray
    sca_iterations: np.ndarray
    optimality_gap_bps: np.ndarray  # NaN unless planner.certificate_max_boxes > 0
    nees: np.ndarray  # (x - x_hat)^T P^-1 (x - x_hat) of the filtered 4-d state; NaN before the track starts
    # 1 where the echo taken as Bob's (the nearest; with PDA the one of largest weight) was his, 0
    # where it was clutter, NaN where none was taken.
    bob_echo_chosen: np.ndarray
    # eve.source tracked: her filtered position and whether the track was usable (NaN otherwise);
    # always: the Eve the planner planned slot n+1 against (NaN where it planned nothing).
    eve_estimate_xy: np.ndarray
    eve_track_usable: np.ndarray
    eve_planned_xy: np.ndarray
    # planner.sensing: eve or both: 1 where slot n+1's waypoint was the search for her, else 0.
    eve_searching: np.ndarray
    # jammer.enabled: the jammer UAV's position and power in slot n (NaN without a jammer).
    jammer_xy: np.ndarray
    jammer_power_w: np.ndarray

    @property
    def bob_state(self) -> np.ndarray:
        """Bob's true x[n] = [x_b, v_x, y_b, v_y] per slot, shape (N, 4)."""
        state = np.empty((len(self.bob_xy), 4))
        state[:, list(model.POSITION_INDICES)] = self.bob_xy
        state[:, list(model.VELOCITY_INDICES)] = self.bob_velocity_xy
        return state

    @property
    def tracking_error_m(self) -> np.ndarray:
        return np.hypot(*(self.filtered_xy - self.bob_xy).T)


def run_closed_loop(scenario: Scenario, progress: Callable[[int, int], None] | None = None) -> RunRecord:
    world = World(scenario)
    tracker = BobTracker(scenario.system, scenario.tracker)
    eve_tracker = (
        EveTracker(scenario.system, scenario.tracker, scenario.eve) if scenario.eve.source == 'tracked' else None
    )
    planner_eve = PlannerEve(scenario.system, scenario.eve)
    information = (
        RangeInformation(scenario.system, scenario.radar, scenario.sensing, scenario.tracker)
        if scenario.planner.sensing != 'none'
        else None
    )
    planner = make_planner(scenario.system, scenario.planner, information)
    # jammer.enabled: both UAVs planned together (isac_planner.jammer_plan), the jammer deciding its
    # own from the shared plan as jammer_node does. The world flies it (World.jammer_xy).
    joint = (
        JointPlanner(scenario.system, scenario.planner, scenario.jammer, information)
        if scenario.jammer.enabled
        else None
    )
    # radar.model: waveform: each slot's frame through the front end, whose detections stand for
    # the world's echoes, each range with its own variance (the bound at its measured SNR).
    front_end = front_end_for(scenario.system, scenario.radar) if scenario.waveform else None
    n_slots = scenario.run.slots
    rows: dict[str, list] = {k: [] for k in RECORD_FIELDS}

    def eve_known(slot: int) -> np.ndarray:
        # Eve's known path as sim_node publishes it: slots 0..N, its last pose held beyond.
        return scenario.eve_xy(min(slot, n_slots))

    for n in range(n_slots):
        # A jammer's noise reaches the ISAC UAV's own radar too (the waveform model's frame).
        obs = world.observe()
        jammer_xy, jammer_power_w = obs.jammer_xy, obs.jammer_power_w
        jammer_next: JammerDecision | None = None
        echo_delay_s, echo_doppler_hz, echo_snr_db = obs.echo_delay_s, obs.echo_doppler_hz, obs.echo_snr_db
        range_variances = None
        if front_end is not None:
            assert obs.radar_frame is not None
            symbols = ofdm_radar.transmit_symbols(scenario.radar.symbol_seed, n, front_end.num)
            echoes = echoes_of(front_end.process(obs.radar_frame, symbols))
            echo_delay_s, echo_doppler_hz, echo_snr_db = echoes.delay_s, echoes.doppler_hz, echoes.snr_db
            range_variances = echoes.range_var_m2
        prior = tracker.predicted.position_xy if tracker.predicted is not None and n > 0 else None
        pick = pick_bob_echo(
            echo_delay_s,
            echo_snr_db,
            predicted_range_m(prior, obs.uav_xy, scenario.system.altitude_m),
            scenario.sensing,
        )
        # The echoes in sensing's gate, nearest first, as the tracker decodes them from isac/bob/echo:
        # row 0's range rate for the Doppler update, every row for PDA.
        in_gate = list(pick.in_gate)
        candidates = (
            model.echo_measurements(echo_delay_s[in_gate], echo_doppler_hz[in_gate], scenario.system.carrier_hz)
            if in_gate
            else None
        )
        range_rate = None if candidates is None else float(candidates[0, 1])
        slot_variance = range_variance(scenario.sensing, range_variances, pick.index)
        outcome = tracker.step(n, obs.uav_xy, pick.range_m, slot_variance, obs.feedback, range_rate, candidates)
        gap = nees = math.nan
        eve_estimate, eve_usable, eve_predicted, eve_planned = np.full(2, np.nan), math.nan, None, np.full(2, np.nan)
        eve_cloud, searching = None, 0.0
        if eve_tracker is not None:
            # Every echo but the one taken as Bob's, as sensing publishes them on isac/echoes/others.
            others = pick.others(len(echo_delay_s))
            eve = eve_tracker.step(
                n,
                obs.uav_xy,
                model.echo_measurements(echo_delay_s[others], echo_doppler_hz[others], scenario.system.carrier_hz),
            )
            eve_estimate, eve_usable = eve.filtered.position_xy, float(eve.usable)
            # As the planner gets it on isac/eve/predicted (an Odometry).
            eve_predicted = (
                eve.predicted.position_xy,
                eve.predicted.velocity_xy,
                model.without_cross_covariance(eve.predicted.cov),
            )
            eve_cloud = eve.cloud
        chosen = pick.index
        if outcome is not None and outcome.association is not None:
            best = outcome.association.best
            chosen = None if best is None else in_gate[best]
        bob_echo = World.BOB_ECHO
        if front_end is not None:
            # The detection of Bob: the nearest to his true range, if within one range cell of it.
            true_range = float(
                model.slant_range_m(obs.uav_xy, model.state_position_xy(obs.bob_state), scenario.system.altitude_m)
            )
            misses = np.abs(model.range_from_delay_m(echo_delay_s) - true_range)
            bob_echo = int(np.argmin(misses)) if len(misses) and misses.min() <= front_end.num.range_bin_m else -1
        chosen_is_bob = math.nan if chosen is None else float(chosen == bob_echo)
        if outcome is None:
            waypoint, solve_time, iterations = obs.uav_xy, 0.0, 0
            filtered = predicted = np.full(2, np.nan)
        else:
            started = time.perf_counter()
            predicted_belief = outcome.predicted
            # As the planner node gets it on isac/bob/predicted_state (an Odometry).
            state = (
                predicted_belief.position_xy,
                predicted_belief.velocity_xy,
                model.without_cross_covariance(predicted_belief.cov),
            )
            eve_at, eve_from = planner_eve.choose(n + 1, eve_predicted, eve_known)
            assert eve_at is not None  # the batch loop always has Eve's path to fall back on
            eve_planned = eve_at(n + 1)
            if joint is not None:
                keeps_bob = scenario.planner.sensing == 'bob'
                plan = joint.plan(
                    obs.uav_xy,
                    jammer_xy,
                    predicted_belief.position_xy,
                    eve_planned,
                    bob_position_cov=model.position_cov(state[2]) if keeps_bob else None,
                )
                waypoint, iterations = plan.uav_xy, plan.rounds
                jammer_next = joint.reply(
                    jammer_xy,
                    SharedPlan(
                        n + 1,
                        plan.uav_xy,
                        predicted_belief.position_xy,
                        eve_planned,
                        scenario.planner.alpha,
                        plan.jammer_xy,
                        plan.power_w,
                    ),
                )
            else:
                result = plan_next(
                    planner,
                    obs.uav_xy,
                    predicted_belief.position_xy,
                    state,
                    eve_at,
                    n + 1,
                    scenario.system.slot_s,
                    eve_cloud=planner_eve.cloud_to_search(eve_from, eve_cloud),
                )
                searching = float(result.eve_search is not None)
                waypoint, iterations = result.uav_xy, result.iterations
                gap = result.optimality_gap_bps
            solve_time = time.perf_counter() - started
            filtered, predicted = outcome.filtered.position_xy, outcome.predicted.position_xy
            err = obs.bob_state - outcome.filtered.mean
            nees = float(err @ np.linalg.solve(outcome.filtered.cov, err))
        bob_xy = model.state_position_xy(obs.bob_state)
        if joint is not None:
            rate_bob, rate_eve, secrecy = jamming.link_rates_bps(
                scenario.system, scenario.jammer, obs.uav_xy, bob_xy, obs.eve_xy, jammer_xy, jammer_power_w
            )
        else:
            rate_bob, rate_eve, secrecy = model.link_rates_bps(scenario.system, obs.uav_xy, bob_xy, obs.eve_xy)
        for key, value in (
            ('uav_xy', obs.uav_xy),
            ('bob_xy', bob_xy),
            ('bob_velocity_xy', model.state_velocity_xy(obs.bob_state)),
            ('eve_xy', obs.eve_xy),
            ('range_m', pick.range_m),
            ('filtered_xy', filtered),
            ('predicted_next_xy', predicted),
            ('waypoint_xy', waypoint),
            ('rate_bob_bps', float(rate_bob)),
            ('rate_eve_bps', float(rate_eve)),
            ('secrecy_bps', float(secrecy)),
            ('solve_time_s', solve_time),
            ('sca_iterations', iterations),
            ('optimality_gap_bps', gap),
            ('nees', nees),
            ('bob_echo_chosen', chosen_is_bob),
            ('eve_estimate_xy', eve_estimate),
            ('eve_track_usable', eve_usable),
            ('eve_planned_xy', eve_planned),
            ('eve_searching', searching),
            ('jammer_xy', jammer_xy),
            ('jammer_power_w', jammer_power_w),
        ):
            rows[key].append(value)
        # The jammer flies to its waypoint and sends at its planned power (it holds where no plan was made).
        if jammer_next is None:
            world.advance(waypoint)
        else:
            world.advance(waypoint, jammer_next.jammer_xy, jammer_next.power_w)
        if progress is not None:
            progress(n + 1, n_slots)
    return RunRecord(scenario=scenario, **{k: np.asarray(v, dtype=float) for k, v in rows.items()})
