"""Planner benchmark: per-slot solve time of SCA (IPOPT, sqpmethod), SCA with the NLP rebuilt every
iteration, and IPOPT directly on the non-convex (17), on the same 1000 seeded instances."""

from __future__ import annotations

import time

import numpy as np

from bench.common import Row, print_table


def instances(count: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(0, 1000, 2), rng.uniform(0, 1000, 2), rng.uniform(0, 1000, 2), float(rng.uniform(0, 1))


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
    solver = ca.nlpsol('direct', 'ipopt', {'x': q, 'p': p, 'f': -(alpha * rb - (1 - alpha) * rw),
                                           'g': ca.sumsqr(q - q_prev)},
                       {'ipopt.print_level': 0, 'print_time': False, 'ipopt.sb': 'yes', 'ipopt.tol': 1e-10,
                        'error_on_fail': False})
    ub = [system.area_x_m / LENGTH_UNIT_M, system.area_y_m / LENGTH_UNIT_M]

    def plan(q0, bob, eve, a):
        par = np.concatenate([bob, eve, q0, [0.0]]) / LENGTH_UNIT_M
        par[6] = a
        sol = solver(x0=q0 / LENGTH_UNIT_M, p=par, lbx=[0, 0], ubx=ub, lbg=-ca.inf,
                     ubg=(system.step_m / LENGTH_UNIT_M) ** 2)
        xy = np.asarray(sol['x']).ravel() * LENGTH_UNIT_M
        return project_feasible(xy, q0, system.step_m, system.area_x_m, system.area_y_m)
    return plan


def run(count: int = 1000) -> None:
    from isac_planner.sca import ScaPlanner
    from isac_common.model import weighted_objective_bps
    from isac_common.params import PlannerParams, SystemParams

    system = SystemParams()
    cases = list(instances(count))
    variants = {
        'SCA, IPOPT, NLP built once (default)': ScaPlanner(system, PlannerParams()).plan,
        'SCA, sqpmethod+qrqp, NLP built once': ScaPlanner(system, PlannerParams(solver='sqpmethod')).plan,
        'SCA, IPOPT, NLP rebuilt every iteration': ScaPlanner(system, PlannerParams(),
                                                              rebuild_every_iteration=True).plan,
    }
    direct = direct_ipopt(system)
    times = {name: np.empty(count) for name in list(variants) + ['IPOPT directly on non-convex (17)']}
    objective = {name: np.empty(count) for name in times}
    iterations = {name: [] for name in variants}
    # Interleaved, so that every variant sees the same machine load.
    for i, (q, b, w, a) in enumerate(cases):
        for name, plan in variants.items():
            start = time.perf_counter()
            result = plan(q, b, w, a)
            times[name][i] = time.perf_counter() - start
            objective[name][i] = result.objective_bps
            iterations[name].append(result.iterations)
        name = 'IPOPT directly on non-convex (17)'
        start = time.perf_counter()
        xy = direct(q, b, w, a)
        times[name][i] = time.perf_counter() - start
        objective[name][i] = float(weighted_objective_bps(system, a, xy, b, w))
    reference = objective['SCA, IPOPT, NLP built once (default)']
    rows = []
    for name in times:
        gap = objective[name] - reference
        note = f'objective vs default: mean {gap.mean():+.2f} bit/s, worst {gap.min():+.1f} bit/s'
        if name in iterations:
            note += f'; SCA iterations mean {np.mean(iterations[name]):.2f}'
        rows.append(Row(name, times[name], note))
    print_table(f'Planner: one slot, {count} seeded instances (epsilon = {PlannerParams().sca_tolerance_bps:g} bit/s)',
                rows)
