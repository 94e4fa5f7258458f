"""Shared test set-up: DDS stays on this machine, in a domain of this test run's own."""

from __future__ import annotations

import os
import pathlib
import sys

# Before anything imports rclpy: loopback discovery only, and a domain picked from the pid so
# that two test runs on one machine do not hear each other. CI sets its own and we keep it.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
# Under pytest-xdist each worker (gw0, gw1, ...) takes the next domains after the one given, so
# that parallel tests never hear each other (the controller itself runs no test).
_WORKER = os.environ.get('PYTEST_XDIST_WORKER', '')
if _WORKER.startswith('gw') and _WORKER[2:].isdigit() and 'ISAC_TEST_BASE_DOMAIN' not in os.environ:
    os.environ['ISAC_TEST_BASE_DOMAIN'] = os.environ['ROS_DOMAIN_ID']
    os.environ['ROS_DOMAIN_ID'] = str(int(os.environ['ROS_DOMAIN_ID']) + 1 + int(_WORKER[2:]))
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
os.environ.setdefault('MPLBACKEND', 'Agg')

TOP = pathlib.Path(__file__).resolve().parent.parent
if str(TOP) not in sys.path:
    sys.path.insert(0, str(TOP))  # bench/ (its instance sets) is importable from the tests
INSTALL = TOP / 'ros_ws' / 'install'
PACKAGES = [
    'isac_common',
    'isac_ros',
    'isac_sensing',
    'isac_tracker',
    'isac_planner',
    'isac_sim',
    'isac_experiments',
    'isac_bringup',
]
LIBRARY_PACKAGES = {'isac_common', 'isac_ros'}  # no executables: no lib/<pkg>/ for ros2 run


# Test tiers: what a test needs, named by one marker each (pytest.ini lists them). A module says
# its tier with ``pytestmark``; a test that needs less says its own. The tier is held to: a
# ``unit`` test that makes an rclpy context or starts a process fails, and so does a ``ros`` test
# that starts a process (``make test-unit`` must stay free of both).
import subprocess  # noqa: E402
import multiprocessing.process  # noqa: E402

import pytest  # noqa: E402

TIERS = ('unit', 'ros', 'process')
# Each test's time limit (pytest-timeout), by tier: a bound on a hang that holds on a loaded
# machine, no speed target (benchmarks measure speed). No wait in a test has a deadline of its own
# (rosutil.spin_until, procutil.WatchedProcess). A test that needs longer says so with
# @pytest.mark.timeout(seconds), with why.
TIME_LIMIT_S = {'unit': 120, 'ros': 300, 'process': 600}


def tier_of(item) -> str | None:
    if os.environ.get('ISAC_TIER_PROBE') in TIERS:  # a survey: which tests pass held to this tier
        return os.environ['ISAC_TIER_PROBE']
    for mark in item.iter_markers():  # the closest first: a test's own marker wins over its module's
        if mark.name in TIERS:
            return mark.name
    return None


def pytest_addoption(parser):
    parser.addoption(
        '--tier',
        choices=TIERS,
        action='append',
        default=[],
        help="run only the tests of this tier (again for more); '-m unit' would also pick a test "
        "whose own marker overrides its module's",
    )


def pytest_collection_modifyitems(config, items):
    untiered = [item.nodeid for item in items if tier_of(item) is None]
    if untiered:
        raise pytest.UsageError('tests without a tier marker (unit, ros or process): ' + ', '.join(untiered[:10]))
    for item in items:
        if item.get_closest_marker('timeout') is None:
            item.add_marker(pytest.mark.timeout(TIME_LIMIT_S[tier_of(item)]))
    wanted = config.getoption('--tier')
    if wanted:
        deselected = [item for item in items if tier_of(item) not in wanted]
        config.hook.pytest_deselected(items=deselected)
        items[:] = [item for item in items if tier_of(item) in wanted]


class _TierBreach(AssertionError):
    pass


# What each test and each fixture did that its tier may forbid: 'ros' (made an rclpy context) and
# 'process' (started one). Observed by wrapping the three calls for the whole session; a fixture's
# needs count for every test that uses it (a module fixture made by an earlier test included).
_NEEDS_OF = {'ros': 1, 'process': 2, 'unit': 0}
_observers: list[set] = []
_forbid: list[int] = []  # the highest need the running test may have, while its body runs


def _observed(need: str, original):
    def call(*args, **kwargs):
        for seen in _observers:
            seen.add(need)
        if _forbid and _NEEDS_OF[need] > _forbid[-1]:
            raise _TierBreach(f'marked {_tier_name(_forbid[-1])!r} but it {_WHAT[need]}: mark it {need!r}')
        return original(*args, **kwargs)

    return call


_WHAT = {'ros': 'makes an rclpy context', 'process': 'starts a process'}


def _tier_name(level: int) -> str:
    return next(name for name, value in _NEEDS_OF.items() if value == level)


def pytest_configure(config):
    import rclpy.context

    # matplotlib builds its font cache at its first import on a machine, running fc-list (a
    # process): built here, before any test is held to its tier, or the unit test that happens to
    # import it first on a fresh machine fails as one that "starts a process" (found 2026-12-22).
    import matplotlib.font_manager  # noqa: F401

    subprocess.Popen.__init__ = _observed('process', subprocess.Popen.__init__)
    multiprocessing.process.BaseProcess.start = _observed('process', multiprocessing.process.BaseProcess.start)
    rclpy.context.Context.init = _observed('ros', rclpy.context.Context.init)


def _stop_observing(seen: set) -> None:
    # By identity: list.remove compares by equality, and two observers that have seen the same (a
    # fixture set up inside a test, request.getfixturevalue) would take each other's place.
    del _observers[next(i for i, observer in enumerate(_observers) if observer is seen)]


@pytest.hookimpl(hookwrapper=True)
def pytest_fixture_setup(fixturedef, request):
    seen: set = set()
    _observers.append(seen)
    try:
        yield
    finally:
        _stop_observing(seen)
        fixturedef.isac_needs = getattr(fixturedef, 'isac_needs', set()) | seen


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    level = _NEEDS_OF[tier_of(item)]
    defs = [d for name in item.fixturenames for d in item._fixtureinfo.name2fixturedefs.get(name, ())]
    needed = {need for d in defs for need in getattr(d, 'isac_needs', ())}
    above = sorted(need for need in needed if _NEEDS_OF[need] > level)
    if above:
        pytest.fail(
            f'{item.nodeid} is marked {tier_of(item)!r} but a fixture it uses {_WHAT[above[-1]]}: mark it '
            f'{above[-1]!r}',
            pytrace=False,
        )
    seen: set = set()
    _observers.append(seen)
    _forbid.append(level)
    try:
        yield
    finally:
        _forbid.pop()
        _stop_observing(seen)
    above = sorted(need for need in seen if _NEEDS_OF[need] > level)
    if above:  # raised in the test, and failed here should the code under test have caught it
        pytest.fail(
            f'{item.nodeid} is marked {tier_of(item)!r} but it {_WHAT[above[-1]]}: mark it {above[-1]!r}', pytrace=False
        )


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """A failed test's report holds the output of every process it started and watched (the end of
    it): what a run said before it hung or failed, also when the time limit stopped the test."""
    outcome = yield
    report = outcome.get_result()
    procutil = sys.modules.get('procutil')
    if report.failed and procutil is not None:
        for watched in procutil.WatchedProcess.started[getattr(item, '_isac_watched_before', 0) :]:
            text = watched.output
            cut = f'[... {len(text) - 20000} characters before]\n' if len(text) > 20000 else ''
            report.sections.append((f'output of {" ".join(watched.cmd[:3])}', cut + text[-20000:]))


@pytest.fixture(autouse=True)
def _no_process_outlives_its_test(request):
    """A run a test started and did not finish (it failed first) is ended after the test, so that a
    failure stays one failure: the next test on this worker would meet its nodes on the domain."""
    procutil = sys.modules.get('procutil')
    before = len(procutil.WatchedProcess.started) if procutil else 0
    request.node._isac_watched_before = before
    yield
    procutil = sys.modules.get('procutil')
    if procutil is not None:
        procutil.end_started_since(before)
