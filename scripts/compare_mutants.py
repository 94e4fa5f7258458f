"""How far each surviving mutant of isac_planner.subproblem moves the answer: the measure behind
the reasons docs/mutation.md gives for its equivalent survivors ("the same points to 3e-13 m over
4000 slots with the mutant").

    scripts/isac-env python scripts/compare_mutants.py [--only LINE:OCCURRENCE,...] [--slots N]

Each survivor of the session in build/mutate/subproblem.sqlite (or each one named) is applied by
``cosmic-ray apply`` to a copy of the module's source in a temporary directory, never to the
installed module, so a mutation run in the same checkout is not disturbed. The copy and the
module itself then solve the same random slots (six systems, centres at the area's edges and
corners, Eve near and far, alpha at 0, 1 and between, zero to two cuts, half of the slots with a
reach about Bob, five in six of them short of the unrestricted point). Printed per mutant: the
largest distance between their answers (of solve and of nearest), the slots where only one of
them raised, and the difference in roots of Eve's cubic taken (a measure of iterations). Needs
cosmic-ray (requirements-mutate.txt, which make mutate installs)."""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import pathlib
import random
import subprocess
import sys
import tempfile

from mutate import OUT, ROOT, equivalence, tool

from isac_common.params import SystemParams

SOURCE = ROOT / 'ros_ws' / 'src' / 'isac_planner' / 'isac_planner' / 'subproblem.py'


def survivors(session: pathlib.Path, only: set[str] | None) -> list[tuple[int, str, int]]:
    """(line, operator, occurrence) of each survivor of the session: those named in ``only``, or,
    without it, those not yet named equivalent."""
    dump = subprocess.run([tool('cosmic-ray'), 'dump', str(session)], capture_output=True, text=True, check=True)
    found = []
    for line in dump.stdout.splitlines():
        item, result = json.loads(line)
        if result is None or result['worker_outcome'] == 'skipped':
            continue
        if str(result['test_outcome']).lower() != 'survived':
            continue
        mutation = item['mutations'][0]
        key = (mutation['start_pos'][0], mutation['operator_name'], mutation['occurrence'])
        if only is not None:
            if f'{key[0]}:{key[2]}' in only:
                found.append(key)
        elif not equivalence('subproblem', key[0], key[1].split('/')[-1]):
            found.append(key)
    return found


def load(path: pathlib.Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def slots(count: int, seed: int):
    """(system, q^r, Bob, Eve, centre, alpha, cuts, reach or None, u in [0, 1)) of ``count`` slots;
    a reach of None is set below from the original's unrestricted answer (u of its distance, x1.2)."""
    rng = random.Random(seed)
    systems = [
        SystemParams(),
        SystemParams(altitude_m=10.0),
        SystemParams(altitude_m=200.0),
        SystemParams(area_x_m=300.0, area_y_m=80.0),
        SystemParams(v_max_mps=1.0),
        SystemParams(v_max_mps=200.0),
    ]
    for _ in range(count):
        system = rng.choice(systems)
        size = (system.area_x_m, system.area_y_m)
        step = system.v_max_mps * system.slot_s
        if rng.random() < 0.3:  # at an edge or a corner
            centre = tuple(rng.choice([0.0, s, rng.uniform(0.0, s)]) for s in size)
        else:
            centre = (rng.uniform(0.0, size[0]), rng.uniform(0.0, size[1]))
        q_r = centre
        if rng.random() < 0.5:
            q_r = (centre[0] + rng.uniform(-0.7, 0.7) * step, centre[1] + rng.uniform(-0.7, 0.7) * step)
        bob = centre if rng.random() < 0.2 else (rng.uniform(-50.0, size[0] + 50.0), rng.uniform(-50.0, size[1] + 50.0))
        if rng.random() < 0.6:
            eve = (q_r[0] + rng.gauss(0.0, 30.0), q_r[1] + rng.gauss(0.0, 30.0))
        else:
            eve = (rng.uniform(0.0, size[0]), rng.uniform(0.0, size[1]))
        if rng.random() < 0.05:
            eve = q_r
        alpha = rng.choice([0.0, 1.0, rng.uniform(0.0, 1.0), rng.uniform(0.05, 0.95), rng.uniform(0.05, 0.95)])
        cuts = []
        for _ in range(rng.choice([0, 0, 1, 2])):
            angle = rng.uniform(0.0, 2.0 * math.pi)
            nx, ny = math.cos(angle), math.sin(angle)
            cuts.append((nx, ny, nx * centre[0] + ny * centre[1] + rng.uniform(-step, step)))
        reach = math.inf if rng.random() < 0.5 else None
        yield system, q_r, bob, eve, centre, alpha, tuple(cuts), reach, rng.random()


def answers(module, original, count: int, seed: int) -> list:
    """Per slot: (solve's answer, nearest's answer, Eve's roots taken), or (the error, None, roots)."""
    roots = [0]
    real = module._eve_root

    def counting(*args):
        roots[0] += 1
        return real(*args)

    module._eve_root = counting
    found = []
    try:
        for system, q_r, bob, eve, centre, alpha, cuts, reach, u in slots(count, seed):
            if reach is None:
                free = original.ExactSubproblem(system).solve(q_r, bob, eve, centre, alpha, cuts)
                reach = 1.2 * u * math.hypot(free[0] - bob[0], free[1] - bob[1])
            roots[0] = 0
            exact = module.ExactSubproblem(system)
            try:
                found.append(
                    (exact.solve(q_r, bob, eve, centre, alpha, cuts, reach), exact.nearest(bob, centre), roots[0])
                )
            except (ArithmeticError, ValueError) as error:
                found.append((repr(error), None, roots[0]))
    finally:
        module._eve_root = real
    return found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--session', type=pathlib.Path, default=OUT / 'subproblem.sqlite')
    parser.add_argument('--only', help='LINE:OCCURRENCE,... (default: the survivors not named equivalent)')
    parser.add_argument('--slots', type=int, default=4000)
    parser.add_argument('--seed', type=int, default=1)
    options = parser.parse_args(argv)
    if not options.session.is_file():
        parser.error(f'no mutation session at {options.session}: make mutate MUTATE_MODULES=subproblem first')
    only = set(options.only.split(',')) if options.only else None
    original = load(SOURCE, '_subproblem_original')
    # The original's roots are counted on a copy of its own, so that both sides count alike.
    baseline = answers(load(SOURCE, '_subproblem_baseline'), original, options.slots, options.seed)
    with tempfile.TemporaryDirectory() as scratch:
        for line, operator, occurrence in survivors(options.session, only):
            copy = pathlib.Path(scratch) / f'subproblem_{line}_{occurrence}.py'
            copy.write_bytes(SOURCE.read_bytes())
            subprocess.run(
                [tool('cosmic-ray'), 'apply', str(copy), operator, str(occurrence)], check=True, capture_output=True
            )
            mutant = answers(load(copy, f'_subproblem_{line}_{occurrence}'), original, options.slots, options.seed)
            largest, raised, extra = 0.0, 0, 0
            for mine, theirs in zip(baseline, mutant):
                extra += theirs[2] - mine[2]
                if isinstance(mine[0], str) or isinstance(theirs[0], str):
                    raised += isinstance(mine[0], str) != isinstance(theirs[0], str)
                    continue
                for a, b in ((mine[0], theirs[0]), (mine[1], theirs[1])):
                    gap = math.hypot(a[0] - b[0], a[1] - b[1])
                    largest = math.inf if math.isnan(gap) else max(largest, gap)  # a NaN answer: the largest
            name = operator.split('/')[-1]
            print(
                f'line {line} {name}#{occurrence}: largest move {largest:.3g} m, raised on {raised} slots, '
                f"{extra:+d} of Eve's roots",
                flush=True,
            )
    return 0


if __name__ == '__main__':
    sys.exit(main())
