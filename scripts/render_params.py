"""Renders every package's parameter YAML from the specs (``--check`` only compares).

The specs in code are the one source of each default and range; the YAML files are the
documentation that ships with the packages, so they are generated, never edited by hand.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

from isac_sensing.params import PlannerParams, SystemParams, TrackerParams, render_yaml

TOP = pathlib.Path(__file__).resolve().parent.parent
SRC = TOP / 'ros_ws' / 'src'


def config_files() -> dict[pathlib.Path, list]:
    files = {
        SRC / 'isac_sensing' / 'config' / 'system.yaml': [('/**', SystemParams)],
        SRC / 'isac_tracker' / 'config' / 'tracker.yaml': [('tracker_node', TrackerParams)],
        SRC / 'isac_planner' / 'config' / 'planner.yaml': [('planner_node', PlannerParams)],
    }
    try:  # the sensing front end and the simulator add their groups once they exist
        from isac_sensing.sensing import SensingParams
        files[SRC / 'isac_sensing' / 'config' / 'sensing.yaml'] = [('sensing_node', SensingParams)]
    except ImportError:
        pass
    try:
        from isac_sim.world import SimNodeParams
        files[SRC / 'isac_sim' / 'config' / 'sim.yaml'] = [('sim_node', SimNodeParams)]
    except ImportError:
        pass
    return files


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--check', action='store_true', help='only report files that differ')
    args = parser.parse_args()
    stale = []
    for path, sections in config_files().items():
        text = render_yaml(sections)
        if path.exists() and path.read_text() == text:
            continue
        stale.append(path)
        if not args.check:
            path.write_text(text)
            print(f'wrote {path.relative_to(TOP)}')
    if args.check and stale:
        print('stale: ' + ', '.join(str(p.relative_to(TOP)) for p in stale), file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
