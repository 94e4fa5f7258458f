"""Renders every package's parameter YAML and the parameter table of docs/parameters.md from the
specs, the topic table of docs/topics.md from the topic contract, and the Foxglove layout
(``--check`` only compares).

The specs in code are the one source of each default and range; the YAML files are the
documentation that ships with the packages, so they are generated, never edited by hand.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

from isac_common.params import (
    EVE_PARAM_PREFIX,
    JAMMER_PARAM_PREFIX,
    TRACKER_PARAM_PREFIX,
    EveParams,
    InboxParams,
    JammerNodeParams,
    JammerParams,
    LifecycleParams,
    PlannerParams,
    SystemParams,
    TrackerParams,
    render_yaml,
)

TOP = pathlib.Path(__file__).resolve().parent.parent
SRC = TOP / 'ros_ws' / 'src'


def config_files() -> dict[pathlib.Path, list]:
    files = {
        SRC / 'isac_common' / 'config' / 'system.yaml': [('/**', SystemParams)],
        SRC / 'isac_common' / 'config' / 'inbox.yaml': [('/**', InboxParams)],
        SRC / 'isac_common' / 'config' / 'lifecycle.yaml': [('/**', LifecycleParams)],
        SRC / 'isac_common' / 'config' / 'eve.yaml': [
            ('tracker_node', EveParams, EVE_PARAM_PREFIX),
            ('planner_node', EveParams, EVE_PARAM_PREFIX),
        ],
        SRC / 'isac_tracker' / 'config' / 'tracker.yaml': [
            ('tracker_node', TrackerParams),
            # planner.sensing's model of what the tracker measures: the same group, on the planner.
            ('planner_node', TrackerParams, TRACKER_PARAM_PREFIX),
        ],
        SRC / 'isac_planner' / 'config' / 'planner.yaml': [('planner_node', PlannerParams)],
        # A jammer run: the jammer vehicle's node takes the group bare, the ISAC planner prefixed.
        SRC / 'isac_planner' / 'config' / 'jammer.yaml': [
            ('jammer_node', JammerParams),
            ('jammer_node', JammerNodeParams),
            ('planner_node', JammerParams, JAMMER_PARAM_PREFIX),
        ],
    }
    try:  # the sensing front end and the simulator add their groups once they exist
        from isac_common.params import RADAR_PARAM_PREFIX, SENSING_PARAM_PREFIX, RadarParams, SensingParams

        files[SRC / 'isac_sensing' / 'config' / 'sensing.yaml'] = [
            ('sensing_node', SensingParams),
            ('sensing_node', RadarParams, RADAR_PARAM_PREFIX),
            # planner.sensing's model of the radar: the same groups, on the planner.
            ('planner_node', SensingParams, SENSING_PARAM_PREFIX),
            ('planner_node', RadarParams, RADAR_PARAM_PREFIX),
        ]
    except ImportError:
        pass
    try:
        from isac_common.params import FoxgloveViewParams

        files[SRC / 'isac_bringup' / 'config' / 'foxglove_view.yaml'] = [('foxglove_view', FoxgloveViewParams)]
    except ImportError:
        pass
    try:
        from isac_common.params import SimNodeParams

        files[SRC / 'isac_sim' / 'config' / 'sim.yaml'] = [('sim_node', SimNodeParams)]
    except ImportError:
        pass
    return files


PARAMETERS_PAGE = TOP / 'docs' / 'parameters.md'
TOPICS_PAGE = TOP / 'docs' / 'topics.md'
TABLE_START, TABLE_END = '<!-- PARAMS-TABLE -->', '<!-- /PARAMS-TABLE -->'


def parameters_table() -> str:
    """The parameter table, one row per spec, grouped as the YAML files are."""
    from isac_common.params import specs_of

    rows = [
        TABLE_START,
        '',
        '| file / node | parameter | default | unit | allowed | meaning |',
        '|---|---|---|---|---|---|',
    ]
    for path, sections in config_files().items():
        for node, cls, *prefix in sections:
            for spec in specs_of(cls, *prefix):
                default = repr(spec.default) if isinstance(spec.default, str) else f'{spec.default:g}'
                meaning = spec.description.replace('|', '/') + (' (dynamic)' if spec.dynamic else '')
                rows.append(
                    f'| `{path.relative_to(SRC)}` `{node}` | `{spec.name}` | {default} | {spec.unit} | '
                    f'{spec.range_text()} | {meaning} |'
                )
    from isac_common.params import JammerParams, RadarParams, ScenarioParams

    # The scenario's own sections: what the simulator and the batch loop read (run passes the
    # radar's to sensing_node as its radar_* parameters; the jammer flies in the batch loop).
    for section, cls in (('run', ScenarioParams), ('radar', RadarParams), ('jammer', JammerParams)):
        for spec in specs_of(cls):
            default = repr(spec.default) if isinstance(spec.default, str) else f'{spec.default:g}'
            rows.append(
                f'| scenario YAML `{section}:` | `{spec.name}` | {default} | {spec.unit} | {spec.range_text()} | '
                f'{spec.description.replace("|", "/")} |'
            )
    rows += ['', TABLE_END]
    return '\n'.join(rows)


TOPICS_START, TOPICS_END = '<!-- TOPICS-TABLE -->', '<!-- /TOPICS-TABLE -->'


def topics_table() -> str:
    from isac_common.topics import markdown_table

    return '\n'.join([TOPICS_START, '', markdown_table(), '', TOPICS_END])


def _replace(text: str, start_mark: str, end_mark: str, table: str) -> str:
    start = text.index(start_mark)
    end = text.index(end_mark, start) + len(end_mark) if end_mark in text else start + len(start_mark)
    return text[:start] + table + text[end:]


def rendered_pages() -> dict[pathlib.Path, str]:
    """Each generated page as it must read: its table between its marks, the rest as written."""
    return {
        PARAMETERS_PAGE: _replace(PARAMETERS_PAGE.read_text(), TABLE_START, TABLE_END, parameters_table()),
        TOPICS_PAGE: _replace(TOPICS_PAGE.read_text(), TOPICS_START, TOPICS_END, topics_table()),
    }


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
    from isac_bringup.view import layout_json, studio_layout_json

    # One layout, in the current Foxglove app's format and in Foxglove Studio 1.x's.
    for name, text in (('isac.json', layout_json()), ('isac-studio-1.x.json', studio_layout_json())):
        layout = SRC / 'isac_bringup' / 'foxglove' / name
        if not (layout.exists() and layout.read_text() == text + '\n'):
            stale.append(layout)
            if not args.check:
                layout.parent.mkdir(exist_ok=True)
                layout.write_text(text + '\n')
                print(f'wrote {layout.relative_to(TOP)}')
    for page, rendered in rendered_pages().items():
        if rendered != page.read_text():
            stale.append(page)
            if not args.check:
                page.write_text(rendered)
                print(f'wrote the table of {page.relative_to(TOP)}')
    if args.check and stale:
        print('stale: ' + ', '.join(str(p.relative_to(TOP)) for p in stale), file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
