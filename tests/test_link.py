"""The link between the two vehicles (issue 28, part 3): what one vehicle writes on link/plan and
link/jammer the other reads back exactly; a message from outside is refused with its reason before
it is believed, whatever its layout or contents; the jammer's own decision from a shared plan (the
proposal where it can fly it, else its own blocks against a dense grid of its step disk); and the
world's rules for a jammer's flight and radio."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2, PointField

from isac_common import jamming
from isac_common.link import JAMMER_FIELDS, PLAN_FIELDS, JammerCommand, SharedPlan, command_problem, plan_problem
from isac_common.params import JammerParams, PlannerParams, SystemParams
from isac_planner.geometry import is_feasible
from isac_planner.jammer_plan import JointPlanner
from isac_ros.echo_cloud import MalformedCloud
from isac_ros.link_cloud import command_cdr, plan_cdr, read_command, read_plan
from test_jamming import jammed_objective

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
JAMMER = JammerParams(enabled=1)
SLOT_S = float(SYSTEM.slot_s)
AREA = (float(SYSTEM.area_x_m), float(SYSTEM.area_y_m))
P_MAX = jamming.max_power_w(JAMMER)


def stamp_of(slot: int) -> int:
    return round(slot * SLOT_S * 1e9)


def a_plan(slot=7, proposal=True) -> SharedPlan:
    nan = math.nan
    return SharedPlan(
        slot,
        np.array([410.5, 398.25]),
        np.array([430.0, 401.0]),
        np.array([610.0, 350.0]),
        0.6,
        np.array([600.0, 360.0]) if proposal else np.array([nan, nan]),
        0.5 * P_MAX if proposal else nan,
    )


def plan_message(plan: SharedPlan) -> PointCloud2:
    return deserialize_message(plan_cdr(plan, stamp_of(plan.slot)), PointCloud2)


def command_message(command: JammerCommand) -> PointCloud2:
    return deserialize_message(command_cdr(command, stamp_of(command.slot)), PointCloud2)


@pytest.mark.parametrize('proposal', [True, False], ids=['joint', 'alone'])
def test_what_the_isac_planner_shares_the_jammer_reads_back_exactly(proposal):
    plan = a_plan(proposal=proposal)
    msg = plan_message(plan)
    assert [f.name for f in msg.fields] == list(PLAN_FIELDS) and msg.width * msg.height == 1
    back = read_plan(msg, SLOT_S)
    assert back.slot == plan.slot and back.proposes is proposal
    np.testing.assert_array_equal(back.row(), plan.row())  # NaN where NaN: array_equal counts them equal
    assert plan_problem(back, *AREA, P_MAX) is None


def test_what_the_jammer_commands_the_planner_and_the_world_read_back_exactly():
    command = JammerCommand(12, np.array([123.5, 876.25]), 0.25 * P_MAX)
    msg = command_message(command)
    assert [f.name for f in msg.fields] == list(JAMMER_FIELDS)
    back = read_command(msg, SLOT_S)
    assert back.slot == 12 and back.row() == command.row()
    assert command_problem(back, *AREA, P_MAX) is None


def edited(msg: PointCloud2, edit) -> PointCloud2:
    edit(msg)
    return msg


def with_two_rows(msg: PointCloud2) -> None:
    msg.data = bytes(msg.data) * 2
    msg.width, msg.row_step = 2, 2 * msg.point_step


def with_float32(msg: PointCloud2) -> None:
    msg.fields[2].datatype = PointField.FLOAT32


@pytest.mark.parametrize(
    'edit, text',
    [
        (lambda m: setattr(m, 'fields', m.fields[:3]), "no field 'bob_y'"),
        (with_float32, "field 'bob_x' has datatype 7"),
        (with_two_rows, 'at most 1'),
        (lambda m: setattr(m, 'data', bytes(m.data)[:40]), 'truncated'),
        (lambda m: setattr(m, 'is_bigendian', True), 'big-endian'),
        (lambda m: setattr(m, 'width', 10**9), 'at most 1'),
        (lambda m: setattr(m, 'width', 0), 'has 0 rows'),
        (lambda m: setattr(m, 'row_step', 7), 'row_step'),
        (lambda m: setattr(m, 'point_step', 16), 'does not fit'),
    ],
)  # fmt: skip
def test_a_shared_plan_that_breaks_the_contract_is_refused_with_its_reason(edit, text):
    msg = edited(plan_message(a_plan()), edit)
    with pytest.raises(MalformedCloud, match=text):
        read_plan(msg, SLOT_S)


def test_a_jammer_command_that_breaks_the_contract_is_refused_with_its_reason():
    good = JammerCommand(3, np.array([10.0, 20.0]), 0.0)
    with pytest.raises(MalformedCloud, match="no field 'power_w'"):
        read_command(edited(command_message(good), lambda m: setattr(m, 'fields', m.fields[:2])), SLOT_S)
    with pytest.raises(MalformedCloud, match='at most 1'):
        read_command(edited(command_message(good), with_two_rows), SLOT_S)


def replaced(plan: SharedPlan, **changes) -> SharedPlan:
    values = {name: getattr(plan, name) for name in plan.__dataclass_fields__}
    values.update(changes)
    return SharedPlan(**values)


@pytest.mark.parametrize(
    'changes, text',
    [
        ({'uav_xy': np.array([math.nan, 1.0])}, 'uav position is not finite'),
        ({'bob_xy': np.array([-0.5, 10.0])}, 'bob position .* outside the area'),
        ({'eve_xy': np.array([10.0, AREA[1] + 1.0])}, 'eve position .* outside the area'),
        ({'alpha': 1.5}, 'alpha = 1.5'),
        ({'alpha': math.nan}, 'alpha = nan'),
        ({'jammer_power_w': math.nan}, 'neither whole nor absent'),
        ({'jammer_xy': np.array([math.inf, 1.0])}, 'neither whole nor absent'),
        ({'jammer_xy': np.array([AREA[0] + 5.0, 1.0])}, 'proposed jammer waypoint is outside'),
        ({'jammer_power_w': 2.0 * P_MAX}, 'proposed jammer power'),
        ({'jammer_power_w': -1e-6}, 'proposed jammer power'),
    ],
)
def test_a_shared_plan_the_jammer_cannot_use_is_named(changes, text):
    problem = plan_problem(replaced(a_plan(), **changes), *AREA, P_MAX)
    assert problem is not None and __import__('re').search(text, problem), problem


@pytest.mark.parametrize(
    'command, text',
    [
        (JammerCommand(1, np.array([math.nan, 0.0]), 0.0), 'not finite'),
        (JammerCommand(1, np.array([0.0, -1.0]), 0.0), 'outside the area'),
        (JammerCommand(1, np.array([1.0, 1.0]), math.nan), 'jammer power nan'),
        (JammerCommand(1, np.array([1.0, 1.0]), 1.01 * P_MAX), 'jammer power'),
        (JammerCommand(1, np.array([1.0, 1.0]), -1e-9), 'jammer power'),
    ],
)
def test_a_jammer_command_the_planner_cannot_use_is_named(command, text):
    problem = command_problem(command, *AREA, P_MAX)
    assert problem is not None and text in problem, problem
    # The bounds are the bounds: the corners of the area and p_max itself are commands.
    assert command_problem(JammerCommand(1, np.array(AREA), P_MAX), *AREA, P_MAX) is None


floats = st.floats(allow_nan=True, allow_infinity=True, width=64)


@st.composite
def plan_clouds(draw) -> PointCloud2:
    """Half the contract's layout with any values and rows, half any layout at all."""
    msg = PointCloud2()
    msg.header.stamp.sec = draw(st.integers(0, 10**6))
    width = len(PLAN_FIELDS)
    if draw(st.booleans()):
        rows = draw(st.integers(0, 3))
        values = draw(st.lists(floats, min_size=width * rows, max_size=width * rows))
        msg.fields = [PointField(name=n, offset=8 * k, datatype=8, count=1) for k, n in enumerate(PLAN_FIELDS)]
        msg.data = np.array(values, dtype='<f8').tobytes()
        msg.point_step, msg.width, msg.height, msg.row_step = 8 * width, rows, 1, 8 * width * rows
    else:
        names = draw(st.lists(st.sampled_from([*PLAN_FIELDS, '']), max_size=12))
        msg.fields = [
            PointField(name=n, offset=draw(st.integers(0, 120)), datatype=draw(st.integers(0, 9)), count=draw(st.integers(0, 2)))
            for n in names
        ]  # fmt: skip
        msg.point_step = draw(st.integers(0, 120))
        msg.width, msg.height = draw(st.integers(0, 10**9)), draw(st.integers(0, 3))
        msg.row_step = draw(st.one_of(st.just(msg.point_step * msg.width), st.integers(0, 5000)))
        msg.data = draw(st.binary(max_size=1024))
    msg.is_bigendian = draw(st.booleans()) and draw(st.booleans())
    return msg


@settings(max_examples=300, deadline=None, derandomize=True)
@given(plan_clouds())
def test_a_plan_from_outside_is_malformed_refused_or_usable_and_never_raises_otherwise(msg):
    try:
        plan = read_plan(msg, SLOT_S)
    except MalformedCloud:
        return
    if plan_problem(plan, *AREA, P_MAX) is not None:
        return
    # What passes both checks is a plan the jammer can act on: every decision it makes is flyable.
    decision = JointPlanner(SYSTEM, PlannerParams(solver='exact'), JAMMER).reply(np.array([500.0, 500.0]), plan)
    assert is_feasible(decision.jammer_xy, np.array([500.0, 500.0]), JAMMER.v_max_mps * SLOT_S, *AREA)
    assert 0.0 <= decision.power_w <= P_MAX * (1 + 1e-9)


# The jammer's decision -------------------------------------------------------------------------


def planner_for(jammer: JammerParams = JAMMER) -> JointPlanner:
    return JointPlanner(SYSTEM, PlannerParams(solver='exact'), jammer)


def test_the_proposal_is_taken_where_the_jammer_can_fly_it_and_replanned_where_it_cannot():
    planner = planner_for()
    plan = a_plan()
    j_now = plan.jammer_xy - np.array([0.6, 0.0]) * planner.jammer_step_m
    taken = planner.reply(j_now, plan)
    assert taken.how == 'proposal'
    np.testing.assert_array_equal(taken.jammer_xy, plan.jammer_xy)
    assert taken.power_w == plan.jammer_power_w
    # The same proposal, the jammer 3 steps away from where the ISAC UAV thought: its own plan,
    # flyable from where it is.
    far = plan.jammer_xy + np.array([3.0 * planner.jammer_step_m, 0.0])
    own = planner.reply(far, plan)
    assert own.how == 'replanned'
    assert is_feasible(own.jammer_xy, far, planner.jammer_step_m, *AREA)
    # The ISAC UAV planned alone (no proposal): the jammer plans its own blocks too.
    assert planner.reply(j_now, a_plan(proposal=False)).how == 'replanned'


def jammer_grid_best(planner: JointPlanner, q, j, b, w, alpha, n=61) -> float:
    """The best of (17) with the jamming, q fixed, over a grid of the jammer's step disk, the power
    exact for each point (or p_max where it is fixed)."""
    s, jam = SYSTEM, planner.jammer
    xs = np.linspace(-planner.jammer_step_m, planner.jammer_step_m, n)
    x, y = np.meshgrid(xs, xs)
    inside = x**2 + y**2 <= planner.jammer_step_m**2
    js = np.column_stack([x[inside], y[inside]]) + j
    js = js[(js[:, 0] >= 0) & (js[:, 0] <= AREA[0]) & (js[:, 1] >= 0) & (js[:, 1] <= AREA[1])]
    sig_b = s.tx_power_w * s.rho0 / (s.altitude_m**2 + np.sum((q - b) ** 2))
    sig_w = s.tx_power_w * s.rho0 / (s.altitude_m**2 + np.sum((q - w) ** 2))
    g_b = np.zeros(len(js)) if jam.bob_cancels else s.rho0 / (jam.altitude_m**2 + np.sum((js - b) ** 2, axis=1))
    g_w = s.rho0 / (jam.altitude_m**2 + np.sum((js - w) ** 2, axis=1))
    return float(np.max(jammed_objective(planner, sig_b, sig_w, g_b, g_w, alpha)))


@pytest.mark.parametrize(
    'jammer',
    [JAMMER, JammerParams(enabled=1, power='fixed'), JammerParams(enabled=1, bob_cancels=1)],
    ids=['planned', 'fixed', 'bob-cancels'],
)
def test_the_jammers_own_plan_reaches_a_dense_grid_of_its_step_disk_on_hard_instances(jammer):
    """Replanned against the ISAC UAV's planned q (no proposal): flyable, its power in range, and
    never more than 1 bit/s below the best of a dense grid of the jammer's step disk with the exact
    power (the issue asks 1 kbit/s; measured here: 0.0 at most, and 1.9e-7 bit/s against a 201 x 201
    grid, docs/jammer.md; a reply that keeps its first power after moving falls 69 bit/s short)."""
    from bench.planner import hard_jammer_instances

    planner = planner_for(jammer)
    shortfalls = []
    for q, j, b, w, alpha in hard_jammer_instances(100, seed=5):
        planned_q = planner.plan(q, j, b, w, alpha).uav_xy
        shared = SharedPlan(0, planned_q, b, w, alpha, np.full(2, math.nan), math.nan)
        decision = planner.reply(j, shared)
        assert decision.how == 'replanned'
        assert is_feasible(decision.jammer_xy, j, planner.jammer_step_m, *AREA)
        assert 0.0 <= decision.power_w <= planner.max_power_w
        got = planner.objective(planned_q, decision.jammer_xy, decision.power_w, b, w, alpha)
        shortfalls.append(jammer_grid_best(planner, planned_q, j, b, w, alpha) - got)
    assert max(shortfalls) <= 1.0, sorted(shortfalls)[-5:]


def test_a_jammer_alone_is_silent_and_flies_towards_eves_last_estimate_or_holds():
    planner = planner_for()
    j = np.array([100.0, 100.0])
    eve = np.array([400.0, 500.0])
    alone = planner.alone(j, eve)
    assert alone.how == 'alone' and alone.power_w == 0.0
    np.testing.assert_allclose(alone.jammer_xy, j + planner.jammer_step_m * (eve - j) / np.hypot(*(eve - j)))
    # Right over her it stays; with no estimate (none shared yet, or not finite) it holds.
    np.testing.assert_allclose(planner.alone(eve, eve).jammer_xy, eve)
    for none in (None, np.array([math.nan, 1.0])):
        held = planner.alone(j, none)
        np.testing.assert_array_equal(held.jammer_xy, j)
        assert held.power_w == 0.0


# The world's jammer ----------------------------------------------------------------------------


def test_the_world_flies_a_jammer_its_own_step_and_silences_its_radio_without_a_usable_power():
    from isac_sim.world import World, load_scenario

    scenario = load_scenario(None, {'jammer.enabled': 1})
    world = World(scenario)
    step = scenario.jammer.v_max_mps * SLOT_S
    start = world.jammer_xy.copy()
    assert world.jammer_power_w == 0.0  # silent until its first command
    far = start + np.array([10 * step, 0.0])
    world.advance(world.uav_xy, far, 0.5 * P_MAX)
    np.testing.assert_allclose(world.jammer_xy, start + np.array([step, 0.0]))
    assert world.jammer_power_w == 0.5 * P_MAX
    # No waypoint: it holds; no power, or one out of range or NaN: the radio falls silent (a
    # dead man's switch: the link or the jammer's node lost), and sends again when told.
    here = world.jammer_xy.copy()
    for bad_power in (None, math.nan, -1.0, 2.0 * P_MAX):
        world.advance(world.uav_xy, here, 0.5 * P_MAX)
        assert world.jammer_power_w == 0.5 * P_MAX
        world.advance(world.uav_xy, None, bad_power)
        np.testing.assert_array_equal(world.jammer_xy, here)
        assert world.jammer_power_w == 0.0, bad_power
    world.advance(world.uav_xy, here, P_MAX)
    assert world.jammer_power_w == P_MAX
    # The jammer is in what the world observes, its noise at the ISAC radar counted where it sends.
    observed = world.observe()
    np.testing.assert_array_equal(observed.jammer_xy, world.jammer_xy)
    assert observed.jammer_power_w == P_MAX
