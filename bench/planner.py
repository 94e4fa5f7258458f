"""Planner benchmark: per-slot solve time of SCA with each subproblem solver (exact, IPOPT,
sqpmethod), on a uniform and a hard seeded instance set, interleaved so that every variant sees the
same machine load; on the uniform set also SCA with the NLP rebuilt every iteration and IPOPT
directly on the non-convex (17)."""

from __future__ import annotations

import math
import time

import numpy as np

from bench.common import Row, print_table

AREA_M = 1000.0
# The slots where SCA works hardest, each common in flight (issue 12).
HARD_KINDS = ('uav_within_5m_of_bob', 'eve_within_30m_of_bob', 'uav_right_above_eve', 'area_corner', 'alpha_near_0')


def uniform_instances(count: int, seed: int = 1):
    """q[n-1], b, w uniform over the area, alpha uniform in [0, 1]."""
    rng = np.random.default_rng(seed)
    return [
        (rng.uniform(0, AREA_M, 2), rng.uniform(0, AREA_M, 2), rng.uniform(0, AREA_M, 2), float(rng.uniform(0, 1)))
        for _ in range(count)
    ]


def hard_instances(count: int, seed: int = 2):
    """Instances cycling through HARD_KINDS, as (q[n-1], b, w, alpha), every point inside the area."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        kind = HARD_KINDS[i % len(HARD_KINDS)]
        q = rng.uniform(0, AREA_M, 2)
        b = rng.uniform(0, AREA_M, 2)
        w = rng.uniform(0, AREA_M, 2)
        alpha = float(rng.uniform(0, 1))
        if kind == 'uav_within_5m_of_bob':
            b = q + rng.uniform(-5, 5, 2)
            if rng.random() < 0.5:
                w = b + rng.uniform(-60, 60, 2)
        elif kind == 'eve_within_30m_of_bob':
            b = q + rng.uniform(-20, 20, 2)
            angle, dist = rng.uniform(0, 2 * np.pi), rng.uniform(0, 30)
            w = b + dist * np.array([np.cos(angle), np.sin(angle)])
        elif kind == 'uav_right_above_eve':
            w = q + rng.normal(0, 1.0, 2)
            if rng.random() < 0.5:
                b = q + rng.uniform(-30, 30, 2)
        elif kind == 'area_corner':
            corner = np.array([rng.choice([0.0, AREA_M]), rng.choice([0.0, AREA_M])])
            q = corner + np.sign(AREA_M / 2 - corner) * rng.uniform(0, 5, 2)
            if rng.random() < 0.5:
                w = q + rng.uniform(-20, 20, 2)
            if rng.random() < 0.5:
                b = q + rng.uniform(-20, 20, 2)
        else:  # alpha_near_0: Eve's leakage dominates, with Bob and Eve close to the UAV
            alpha = float(rng.uniform(0, 0.05))
            b = q + rng.uniform(-30, 30, 2)
            w = q + rng.uniform(-30, 30, 2)
        out.append((np.clip(q, 0, AREA_M), np.clip(b, 0, AREA_M), np.clip(w, 0, AREA_M), alpha))
    return out


# Where the jammer's block works hardest (issue 28): right above Eve, right above Bob, between the
# two, at an area corner, and far from both.
JAMMER_KINDS = ('above_eve', 'above_bob', 'between', 'area_corner', 'far')


def hard_jammer_instances(count: int, seed: int = 3):
    """The hard instances with a jammer's start j[n-1] cycling through JAMMER_KINDS, as
    (q[n-1], j[n-1], b, w, alpha), every point inside the area."""
    rng = np.random.default_rng(seed)
    out = []
    for i, (q, b, w, alpha) in enumerate(hard_instances(count, seed)):
        kind = JAMMER_KINDS[i % len(JAMMER_KINDS)]
        if kind == 'above_eve':
            j = w + rng.normal(0, 1.0, 2)
        elif kind == 'above_bob':
            j = b + rng.normal(0, 1.0, 2)
        elif kind == 'between':
            j = b + rng.uniform(0.2, 0.8) * (w - b) + rng.normal(0, 3.0, 2)
        elif kind == 'area_corner':
            corner = np.array([rng.choice([0.0, AREA_M]), rng.choice([0.0, AREA_M])])
            j = corner + np.sign(AREA_M / 2 - corner) * rng.uniform(0, 5, 2)
        else:
            j = rng.uniform(0, AREA_M, 2)
        out.append((q, np.clip(j, 0, AREA_M), b, w, alpha))
    return out


def direct_ipopt(system):
    """IPOPT on (17) itself, in the same solver units, built once; returns a plan(q, b, w, alpha) function."""
    import casadi as ca

    from isac_planner.geometry import project_feasible
    from isac_planner.sca import LENGTH_UNIT_M, solver_rate

    q = ca.SX.sym('q', 2)
    p = ca.SX.sym('p', 7)
    b, w, q_prev, alpha = p[0:2], p[2:4], p[4:6], p[6]
    rb = solver_rate(system.snr_ref_bob, system.bandwidth_hz, system.altitude_m, ca.sumsqr(q - b))
    rw = solver_rate(system.snr_ref_eve, system.bandwidth_hz, system.altitude_m, ca.sumsqr(q - w))
    solver = ca.nlpsol(
        'direct',
        'ipopt',
        {'x': q, 'p': p, 'f': -(alpha * rb - (1 - alpha) * rw), 'g': ca.sumsqr(q - q_prev)},
        {'ipopt.print_level': 0, 'print_time': False, 'ipopt.sb': 'yes', 'ipopt.tol': 1e-10, 'error_on_fail': False},
    )
    ub = [system.area_x_m / LENGTH_UNIT_M, system.area_y_m / LENGTH_UNIT_M]

    def plan(q0, bob, eve, a):
        par = np.concatenate([bob, eve, q0, [0.0]]) / LENGTH_UNIT_M
        par[6] = a
        sol = solver(
            x0=q0 / LENGTH_UNIT_M, p=par, lbx=[0, 0], ubx=ub, lbg=-ca.inf, ubg=(system.step_m / LENGTH_UNIT_M) ** 2
        )
        xy = np.asarray(sol['x']).ravel() * LENGTH_UNIT_M
        return project_feasible(xy, q0, system.step_m, system.area_x_m, system.area_y_m)

    return plan


def measure(set_name: str, cases, variants: dict, reference: str, extra: dict | None = None) -> list[Row]:
    """Times every variant on every case, interleaved; one row each, with its objective against the
    reference variant's, its SCA iterations and its flagged solves."""
    from isac_common.model import weighted_objective_bps
    from isac_common.params import SystemParams

    system = SystemParams()
    extra = extra or {}
    names = list(variants) + list(extra)
    times = {name: np.empty(len(cases)) for name in names}
    objective = {name: np.empty(len(cases)) for name in names}
    iterations = {name: [] for name in variants}
    flagged = {name: 0 for name in variants}
    restarted = {name: 0 for name in variants}
    checked = {name: 0 for name in variants}
    certified = {name: 0 for name in variants}
    for i, (q, b, w, a) in enumerate(cases):
        for name, plan in variants.items():
            start = time.perf_counter()
            result = plan(q, b, w, a)
            times[name][i] = time.perf_counter() - start
            objective[name][i] = result.objective_bps
            iterations[name].append(result.iterations)
            flagged[name] += bool(result.flagged)
            restarted[name] += result.restarted
            checked[name] += not math.isnan(result.upper_bound_bps)
            certified[name] += result.certified
        for name, plan in extra.items():
            start = time.perf_counter()
            xy = plan(q, b, w, a)
            times[name][i] = time.perf_counter() - start
            objective[name][i] = float(weighted_objective_bps(system, a, xy, b, w))
    rows = []
    for name in names:
        gap = objective[name] - objective[reference]
        note = (
            f'vs {reference.split(",")[1].strip()}: mean {gap.mean():+.2f} bit/s, worst {gap.min():+.1f}, '
            f'best {gap.max():+.1f} bit/s'
        )
        if name in iterations:
            note += (
                f'; SCA iterations mean {np.mean(iterations[name]):.2f}, max {max(iterations[name])}; '
                f'{flagged[name]} flagged'
            )
            if checked[name]:
                note += f'; {certified[name]} certified within the tolerance, {restarted[name]} restarted'
        rows.append(Row(f'{set_name}: {name}', times[name], note))
    return rows


# Each planning mode (issue 14), named as its parameters set it.
MODES = {
    "greedy, mean (the paper's; exact subproblem)": {},
    'H = 5': {'horizon_slots': 5},
    'H = 10': {'horizon_slots': 10},
    'H = 20': {'horizon_slots': 20},
    'H = 1, expected rate': {'objective': 'expected'},
    'H = 1, Eve std 10 m, expected': {'eve_position_std_m': 10.0, 'eve_model': 'expected'},
    'H = 1, Eve std 10 m, worst case': {'eve_position_std_m': 10.0, 'eve_model': 'worst_case'},
    'H = 20, expected rate, Eve std 10 m worst case': {
        'horizon_slots': 20,
        'objective': 'expected',
        'eve_position_std_m': 10.0,
        'eve_model': 'worst_case',
    },
    # planner.sensing (issue 27) on the waveform model, with Bob's position std 4 m a side (a trace
    # of 32 m^2 against the bound's 9 or 4): the restriction in play on every slot.
    'greedy, sensing: bob, 3 m (waveform)': {'sensing': 'bob', 'max_bob_position_std_m': 3.0},
    'greedy, sensing: bob, 2 m (waveform)': {'sensing': 'bob', 'max_bob_position_std_m': 2.0},
    # ... with the tracker measuring the range rate: the second plan that counts it (keep_sensing).
    'greedy, sensing: bob, 3 m (waveform), with the range rate': {'sensing': 'bob', 'max_bob_position_std_m': 3.0},
    # planner.sensing: eve | both (issue 27, part 2), each slot a search: Eve's cloud two mirror modes
    # across a line through the UAV and a background over the area, with the Doppler's variance
    # (the heavier case: range rates at every candidate).
    'greedy, sensing: eve (a cloud of 64, Doppler)': {'sensing': 'eve'},
    'greedy, sensing: both, 3 m (waveform; a cloud of 64, Doppler)': {'sensing': 'both', 'max_bob_position_std_m': 3.0},
}
# The modes planned with the tracker's range rate in the radar's information (tracker.measurement: range_doppler).
DOPPLER_MODES = {'greedy, sensing: bob, 3 m (waveform), with the range rate'}
FLIGHT_SLOTS = 5
SENSING_COV = np.diag([16.0, 1.0, 16.0, 1.0])


def mirror_cloud(rng, uav, eve):
    """Eve's cloud as a search meets it: 40 % about her, 40 % about her mirror image across a line
    through the UAV in a random direction, 20 % anywhere in the area; walking velocities."""
    from isac_common.eve_cloud import CLOUD_POINTS, EveCloud

    heading = rng.uniform(0.0, 2.0 * np.pi)
    u = np.array([np.cos(heading), np.sin(heading)])
    rel = eve - uav
    mirror = uav + 2.0 * (rel @ u) * u - rel
    mode = int(0.4 * CLOUD_POINTS)
    xy = np.vstack(
        [
            eve + rng.normal(0, 3.0, (mode, 2)),
            mirror + rng.normal(0, 3.0, (mode, 2)),
            rng.uniform(0, AREA_M, (CLOUD_POINTS - 2 * mode, 2)),
        ]
    )
    particles = np.zeros((CLOUD_POINTS, 4))
    particles[:, [0, 2]] = np.clip(xy, 0, AREA_M)
    particles[:, [1, 3]] = rng.normal(0, 1.0, (CLOUD_POINTS, 2))
    return EveCloud(particles, 4.0, 0.033, 0.9)


def run_modes(count: int = 200) -> list[Row]:
    """Every planning mode on the same hard instances, each the start of a FLIGHT_SLOTS-slot flight
    (so that the horizon planners warm-start from their shifted plan, as they do in flight), the
    modes interleaved instance by instance. Bob moves at a seeded velocity with a fixed covariance,
    Eve along a seeded walk."""
    from isac_common.params import PlannerParams, RadarParams, SensingParams, SystemParams, TrackerParams
    from isac_planner.horizon import make_planner, plan_next
    from isac_sensing.information import RangeInformation

    system = SystemParams()
    information = RangeInformation(system, RadarParams(model='waveform'), SensingParams())
    with_rate = RangeInformation(
        system, RadarParams(model='waveform'), SensingParams(), TrackerParams(measurement='range_doppler')
    )
    planners = {
        name: make_planner(system, PlannerParams(**mode), with_rate if name in DOPPLER_MODES else information)
        for name, mode in MODES.items()
    }
    times = {name: [] for name in MODES}
    iterations = {name: [] for name in MODES}
    rng = np.random.default_rng(3)
    cloud_rng = np.random.default_rng(5)  # its own draws: the other modes' instances stay as they were
    cov = np.diag([4.0, 1.0, 4.0, 1.0])
    dt = system.slot_s
    for q, b, w, alpha in hard_instances(count):
        velocity, eve_velocity = rng.uniform(-15, 15, 2), rng.uniform(-5, 5, 2)
        for name, planner in planners.items():
            if hasattr(planner, 'reset'):
                planner.reset()
            uav = q
            for n in range(FLIGHT_SLOTS):
                bob = np.clip(b + n * dt * velocity, 0, AREA_M)

                def eve_at(k, n=n):
                    return np.clip(w + (k - 1) * dt * eve_velocity, 0, AREA_M)

                sensing = MODES[name].get('sensing', 'none')
                cloud = mirror_cloud(cloud_rng, uav, eve_at(n + 1)) if sensing in ('eve', 'both') else None
                start = time.perf_counter()
                state_cov = SENSING_COV if sensing != 'none' else cov
                result = plan_next(
                    planner, uav, bob, (bob, velocity, state_cov), eve_at, n + 1, dt, alpha, eve_cloud=cloud
                )
                times[name].append(time.perf_counter() - start)
                iterations[name].append(result.iterations)
                uav = result.uav_xy
    return [
        Row(
            f'modes: {name}',
            np.array(times[name]),
            f'SCA iterations mean {np.mean(iterations[name]):.2f}, max {max(iterations[name])}; '
            f'p99 {"below" if np.percentile(times[name], 99) < system.slot_s else "ABOVE"} the slot',
        )
        for name in MODES
    ]


def run_jammer(count: int = 500) -> list[Row]:
    """Both UAVs planned together (issue 28) on the hard jammer instances, against the paper's
    planner alone on the same slots, interleaved instance by instance (the same machine load)."""
    from isac_common.params import JammerParams, PlannerParams, SystemParams
    from isac_planner.jammer_plan import JointPlanner
    from isac_planner.sca import ScaPlanner

    system = SystemParams()
    params = PlannerParams()
    variants = {
        'jammer: ISAC UAV + jammer + its power (BCD)': JointPlanner(system, params, JammerParams(enabled=1)),
        'jammer: power fixed (BCD)': JointPlanner(system, params, JammerParams(enabled=1, power='fixed')),
        'jammer: Bob cancels (BCD)': JointPlanner(system, params, JammerParams(enabled=1, bob_cancels=1)),
    }
    paper = ScaPlanner(system, params)
    times: dict[str, list[float]] = {name: [] for name in [*variants, 'jammer: the paper alone (same slots)']}
    rounds: dict[str, list[int]] = {name: [] for name in variants}
    for q, j, b, w, alpha in hard_jammer_instances(count):
        for name, planner in variants.items():
            start = time.perf_counter()
            result = planner.plan(q, j, b, w, alpha)
            times[name].append(time.perf_counter() - start)
            rounds[name].append(result.rounds)
        start = time.perf_counter()
        paper.plan(q, b, w, alpha)
        times['jammer: the paper alone (same slots)'].append(time.perf_counter() - start)
    return [
        Row(
            name,
            np.array(values),
            f'rounds mean {np.mean(rounds[name]):.2f}, max {max(rounds[name])}' if name in rounds else 'reference',
        )
        for name, values in times.items()
    ]


def run(count: int = 1000) -> None:
    from isac_common.params import PlannerParams, SystemParams
    from isac_planner.sca import ScaPlanner

    system = SystemParams()
    variants = {
        'SCA, exact subproblem (default)': ScaPlanner(system, PlannerParams(solver='exact')).plan,
        'SCA, IPOPT, NLP built once': ScaPlanner(system, PlannerParams(solver='ipopt')).plan,
        'SCA, sqpmethod+qrqp, NLP built once': ScaPlanner(system, PlannerParams(solver='sqpmethod')).plan,
        'SCA, exact, + global check (2000 boxes)': ScaPlanner(system, PlannerParams(certificate_max_boxes=2000)).plan,
    }
    reference = 'SCA, IPOPT, NLP built once'
    baselines = {
        'SCA, IPOPT, NLP rebuilt every iteration': ScaPlanner(
            system, PlannerParams(solver='ipopt'), rebuild_every_iteration=True
        ).plan
    }
    rows = measure(
        'uniform',
        uniform_instances(count),
        {**variants, **baselines},
        reference,
        extra={'IPOPT directly on non-convex (17)': direct_ipopt(system)},
    )
    rows += measure('hard', hard_instances(count), variants, reference)
    rows += run_modes(count // 5)
    rows += run_jammer(count // 2)
    print_table(
        f'Planner: one slot, {count} seeded instances per set (modes: {count // 5} hard instances, each '
        f'a {FLIGHT_SLOTS}-slot flight; jammer: {count // 2} hard instances, its start {", ".join(JAMMER_KINDS)}; '
        f'epsilon = {PlannerParams().sca_tolerance_bps:g} bit/s; hard: {", ".join(HARD_KINDS)})',
        rows,
    )
