"""The live view in a real browser, opened the way a user opens it (issue 29): Foxglove Studio
1.48's web app (the one Foxglove app on the npm registry) in Debian's headless Chromium, driven by
puppeteer-core, connected to `run --foxglove` and then to a recorded flight's `foxglove-mcap` file.
What a user checks by eye is asserted on the page and its screenshot: the data source connected,
the scene drawn (the UAV, Bob's truth and estimate, Eve, each in its colour), the plots' lines
across their panels, every node's status listed with no warning or error. drive.mjs counts the
colours in the page's own screenshots, and waits until they are drawn.

`make test-browser` installs what it needs (tests/browser/package.json, pinned in its
package-lock.json; Debian's chromium) and runs these; `make test` leaves them out. They skip,
saying why, where those are not installed. The screenshots are kept in build/browser/."""

from __future__ import annotations

import json
import os
import pathlib
import re
import shutil
import signal
import subprocess

import pytest

from browser_host import HERE, Host, installed
from conftest import TOP
from procutil import RunProcess, foxglove_mcap, free_port

pytestmark = [pytest.mark.process, pytest.mark.browser]

CHROMIUM = shutil.which('chromium') or '/usr/bin/chromium'
NODE = shutil.which('node') or '/usr/bin/node'
if not installed() or not pathlib.Path(CHROMIUM).exists():
    # make test-browser installs them first and says they are required: there a skip would hide a
    # broken set-up, so it fails instead.
    if os.environ.get('ISAC_BROWSER_REQUIRED'):
        raise RuntimeError(f'the browser test needs Chromium ({CHROMIUM}) and tests/browser/node_modules')
    pytestmark.append(pytest.mark.skip(reason='make test-browser installs Chromium and the web app (npm) first'))

ARTIFACTS = TOP / 'build' / 'browser'
LAYOUT = TOP / 'ros_ws' / 'src' / 'isac_bringup' / 'foxglove' / 'isac-studio-1.x.json'
NODES = ('sim_node', 'sensing_node', 'tracker_node', 'planner_node')
# What must be drawn, by colour (view.FlightView's scene, view.layout_json's plot series, in 8-bit
# RGB). In the 3D panel, hundreds of pixels of each object's colour, each channel within 40 (an
# empty view has none; Bob's estimate is a marker of a few metres beside his truth). In each plot,
# its series' hue (within 12 degrees, on coloured pixels: the app darkens a plot's thin line with
# its point markers) across a third of the panel's width at least (a legend's swatch is a dozen
# columns).
SCENE = 'Flight (map frame)'
RATES, ERROR = 'Rates [Mbit/s]', 'Tracking error [m]'
TARGETS = [
    {'name': 'the UAV', 'panel': SCENE, 'rgb': (51, 102, 255), 'measure': 'pixels', 'atLeast': 100},
    {'name': "Bob's truth", 'panel': SCENE, 'rgb': (26, 204, 51), 'measure': 'pixels', 'atLeast': 100},
    {'name': "Bob's estimate", 'panel': SCENE, 'rgb': (153, 255, 153), 'measure': 'pixels', 'atLeast': 10},
    {'name': 'Eve', 'panel': SCENE, 'rgb': (255, 51, 51), 'measure': 'pixels', 'atLeast': 100},
]
TARGETS = [dict(t, match='rgb', tolerance=40) for t in TARGETS] + [
    {'name': name, 'panel': panel, 'rgb': rgb, 'match': 'hue', 'tolerance': 12, 'measure': 'columns', 'atLeast': 1 / 3}
    for name, panel, rgb in (
        ("Bob's rate", RATES, (0x1F, 0x77, 0xB4)),
        ("Eve's rate", RATES, (0xD6, 0x27, 0x28)),
        ('secrecy rate', RATES, (0x2C, 0xA0, 0x2C)),
        ('tracking error', ERROR, (0x94, 0x67, 0xBD)),
    )
]


def _open(url: str, name: str, steps: list[dict], tmp_path: pathlib.Path) -> dict:
    """The page at ``url`` as drive.mjs saw it after ``steps`` (and everything drawn), its
    screenshot kept as build/browser/NAME.png."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    spec = tmp_path / f'{name}.json'
    spec.write_text(json.dumps({'steps': [*steps, {'drawn': True}], 'targets': TARGETS}))
    versions = subprocess.run([CHROMIUM, '--version'], capture_output=True, text=True, timeout=60).stdout.strip()
    app = json.loads((HERE / 'node_modules' / '@foxglove' / 'studio-base' / 'package.json').read_text())['version']
    (ARTIFACTS / 'versions.txt').write_text(f'{versions}\n@foxglove/studio-base {app}\n')
    result = subprocess.run(
        [NODE, str(HERE / 'drive.mjs'), url, str(ARTIFACTS / f'{name}.png'), '120', str(spec)],
        capture_output=True,
        text=True,
        timeout=240,
        env={'CHROMIUM': CHROMIUM, 'PATH': os.environ.get('PATH', '/usr/bin:/bin'), 'HOME': str(tmp_path)},
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout.strip().splitlines()[-1])


def _check_view(report: dict) -> None:
    """What a user would check by eye."""
    assert report['errors'] == [], report['errors']
    counts = report['counts']
    for t in TARGETS:
        c = counts[t['name']]
        if t['measure'] == 'columns':
            assert c['width'] > 0 and c['columns'] >= t['atLeast'] * c['width'], (t['name'], counts)
        else:
            assert c['pixels'] >= t['atLeast'], (t['name'], counts)
    assert report['notReached'] == [], (report['notReached'], report['text'][:3000])
    # The diagnostics: every node listed, none with a message (ours have one only at WARN or ERROR).
    rows = {row['primary'].split(': ')[-1]: row for row in report['rows']}
    for node in NODES:
        assert node in rows, (node, report['rows'])
        assert rows[node]['secondary'] == '', rows[node]


def test_the_live_view_opens_in_foxglove_studio_with_the_flight_drawn(tmp_path):
    port = free_port()
    run = RunProcess(tmp_path, '--slots', '3000', '--realtime', '--foxglove', '--foxglove-port', str(port))
    try:
        run.wait_for('sim: slot 50/')  # the view serves from the first slot; its trails grow from there
        with Host(LAYOUT.read_text()) as host:
            steps = [{'text': f'isac-uav: {node}'} for node in NODES]
            report = _open(host.url(f'ds=foxglove-websocket&ds.url=ws://127.0.0.1:{port}'), 'live', steps, tmp_path)
        _check_view(report)
        assert f'ws://127.0.0.1:{port}' in report['text'].replace('\n', '')  # the data source, connected
        for channel, schema in (
            ('/isac/view/scene', 'foxglove.SceneUpdate'),
            ('/isac/view/metrics', 'isac.SlotMetrics'),
        ):
            found = re.search(re.escape(f'{channel}\n{schema}\n') + r'(\d+)\n', report['text'])
            assert found and int(found.group(1)) > 0, (channel, report['text'][:2000])
    finally:
        if run.proc.poll() is None:
            run.proc.send_signal(signal.SIGINT)
        status = run.finish()
    assert status in (0, 130), run.output[-3000:]  # stopped by its SIGINT, as a user stops it


def test_a_recorded_flight_opens_from_its_foxglove_mcap_file(tmp_path):
    slots = 300
    run = RunProcess(tmp_path, '--slots', str(slots))
    assert run.finish() == 0, run.output[-3000:]
    mcap = foxglove_mcap(run.run_dir / 'bag', tmp_path / 'view.mcap')
    # Opened 5 s before the end and played, as a user would: the scene then holds the trails of
    # nearly the whole flight, the plots the whole file, and the Diagnostics panel each node's
    # statuses since the start of play.
    start = f'1970-01-01T00:00:{(slots - 50) * 0.1:012.9f}Z'
    steps = [{'text': 'flight.mcap'}, {'text': '/isac/view/metrics'}, {'play': True}]
    steps += [{'text': f'isac-uav: {node}'} for node in NODES]
    with Host(LAYOUT.read_text(), {'flight.mcap': mcap}) as host:
        url = host.url(f'ds=remote-file&ds.url=http://127.0.0.1:{host.port}/flight.mcap&time={start}')
        report = _open(url, 'recorded', steps, tmp_path)
    _check_view(report)
