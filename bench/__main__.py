"""Runs the benchmarks named on the command line (default: all) and prints their tables."""

from __future__ import annotations

import importlib
import sys

ALL = ['tracker', 'planner', 'radar', 'messages', 'graph', 'batch', 'sweep', 'faults']


def main(argv: list[str]) -> int:
    names = argv or ALL
    for name in names:
        if name not in ALL:
            print(f'error: unknown benchmark {name!r}; known: {", ".join(ALL)}', file=sys.stderr)
            return 2
    for name in names:
        try:
            module = importlib.import_module(f'bench.{name}')
        except ModuleNotFoundError as exc:
            if exc.name == f'bench.{name}':
                print(f'\n{name}: not written yet')
                continue
            raise
        module.run()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
