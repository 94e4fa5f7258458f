"""Scenario files: the shipped ones load, bad ones are refused with the field named; the world steps."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from isac_common.params import ParameterError
from isac_sim.world import World, default_scenario_path, load_scenario, scenario_from_dict

pytestmark = pytest.mark.unit

SHIPPED = sorted(default_scenario_path().parent.glob('*.yaml'))


@pytest.mark.parametrize('path', SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_scenarios_load(path):
    scenario = load_scenario(path)
    assert scenario.run.slots > 0


def test_paper_default_is_the_papers_setting():
    sc = load_scenario()
    np.testing.assert_array_equal(sc.bob_start_xy, [350.0, 470.0])
    np.testing.assert_array_equal(sc.bob_velocity_mps, [10.0, 10.0])
    np.testing.assert_array_equal(sc.uav_start, 0.5 * (sc.bob_start_xy + sc.eve_start_xy))
    assert sc.tracker.tracking_period_slots == 10 and sc.system.altitude_m == 50.0


def test_paper_default_file_spells_out_the_built_in_defaults():
    # The file is what people read and edit; the dataclass defaults are what a field left out of
    # any scenario file takes. They must be the same values.
    from isac_sim.world import Scenario

    loaded, built_in = load_scenario(), Scenario()
    for section in ('system', 'tracker', 'planner', 'sensing', 'run'):
        assert getattr(loaded, section) == getattr(built_in, section), section
    for key in ('bob_start_xy', 'bob_velocity_mps', 'eve_start_xy', 'eve_velocity_mps'):
        np.testing.assert_array_equal(getattr(loaded, key), getattr(built_in, key))
    assert [(t.slot, t.velocity_mps.tolist()) for t in loaded.bob_turns] == [
        (t.slot, t.velocity_mps.tolist()) for t in built_in.bob_turns
    ]
    assert loaded.uav_start_xy is None and built_in.uav_start_xy is None


def test_shipped_variants_change_only_what_they_name():
    folder = default_scenario_path().parent
    eve_close = load_scenario(folder / 'eve_close.yaml')
    assert eve_close.system.noise_eve_dbm == -103.0 and eve_close.bob_turns[0].slot == 75
    cluttered = load_scenario(folder / 'cluttered.yaml')
    assert cluttered.run.clutter_echoes == 5 and cluttered.run.slots == 300


def base():
    return yaml.safe_load(default_scenario_path().read_text())


@pytest.mark.parametrize(
    'edit, text',
    [
        (lambda d: d.pop('bob_start_xy') and d.update(bob_start_xy=[1.0]), "'bob_start_xy' = \\[1.0\\]"),
        (lambda d: d.update(bob_start_xy=[2000.0, 10.0]), "'bob_start_xy' = \\[2000.0, 10.0\\] lies outside"),
        (lambda d: d['run'].update(slots=0), "'slots' = 0"),
        (lambda d: d['run'].update(echo_noise_std_m=-1.0), "'echo_noise_std_m' = -1"),
        (lambda d: d.update(system={'altitude_m': 0.0}), "'altitude_m' = 0"),
        (lambda d: d.update(planner={'alpha': 2.0}), "'alpha' = 2"),
        (lambda d: d.update(planner={'alfa': 0.5}), 'unknown parameter.*alfa'),
        (lambda d: d.update(bob_turns=[{'slot': 'x', 'velocity_mps': [1, 1]}]), 'bob_turns\\[0\\].slot'),
        (lambda d: d.update(wind=3), 'unknown field.*wind'),
        (lambda d: d.update(uav_start_xy=[1e308, 1e308]), "'uav_start_xy' = \\[1e\\+308, 1e\\+308\\] lies outside"),
    ],
)
def test_invalid_scenario_names_the_field(edit, text):
    data = base()
    edit(data)
    with pytest.raises(ParameterError, match=text):
        scenario_from_dict(data)


def test_a_key_given_twice_is_refused_not_overwritten(tmp_path):
    path = tmp_path / 'twice.yaml'
    path.write_text('planner:\n  alpha: 0.2\n  alpha: 0.9\n')  # it flew with the second
    with pytest.raises(ParameterError, match="the key 'alpha' appears twice"):
        load_scenario(path)
    path.write_text('run: {slots: 10}\nrun: {slots: 20}\n')
    with pytest.raises(ParameterError, match="the key 'run' appears twice"):
        load_scenario(path)


def test_missing_and_unparsable_files(tmp_path):
    with pytest.raises(ParameterError, match='does not exist'):
        load_scenario(tmp_path / 'nope.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('run: [unclosed')
    with pytest.raises(ParameterError, match='not valid YAML'):
        load_scenario(bad)


def test_world_clips_flight_to_speed_and_area():
    sc = load_scenario()
    world = World(sc)
    start = world.uav_xy.copy()
    world.advance(np.array([5000.0, 5000.0]))
    assert np.linalg.norm(world.uav_xy - start) == pytest.approx(sc.system.step_m)
    world.uav_xy = np.array([998.0, 500.0])
    world.advance(np.array([1010.0, 500.0]))
    np.testing.assert_array_equal(world.uav_xy, [1000.0, 500.0])


def test_world_is_deterministic_for_a_seed_and_feeds_back_each_period():
    sc = load_scenario()
    a, b = World(sc), World(sc)
    for n in range(25):
        oa, ob = a.observe(), b.observe()
        np.testing.assert_array_equal(oa.echo_delay_s, ob.echo_delay_s)
        assert (oa.feedback is not None) == (n % 10 == 0)
        a.advance(None)
        b.advance(None)
    np.testing.assert_array_equal(a.bob_state, b.bob_state)


def test_a_nested_override_changes_only_the_fields_it_names():
    nested = load_scenario(None, {'run': {'seed': 4}})
    dotted = load_scenario(None, {'run.seed': 4})
    default = load_scenario()
    assert nested.run.seed == dotted.run.seed == 4
    assert nested.run.slots == default.run.slots == 300  # not reset to the built-in default
    assert nested.run == dotted.run


def test_scenario_files_are_bounded_before_they_are_parsed(tmp_path):
    from isac_sim.world import MAX_SCENARIO_BYTES, MAX_SCENARIO_DEPTH

    deep = tmp_path / 'deep.yaml'
    deep.write_text('a: ' + '{b: ' * 3000 + '1' + '}' * 3000 + '\n')
    with pytest.raises(ParameterError, match=f'nests deeper than {MAX_SCENARIO_DEPTH} levels'):
        load_scenario(deep)
    big = tmp_path / 'big.yaml'
    big.write_text('bob_turns:\n' + '  - {slot: 1, velocity_mps: [1.0, 1.0]}\n' * (MAX_SCENARIO_BYTES // 30))
    with pytest.raises(ParameterError, match=f'at most {MAX_SCENARIO_BYTES} are read'):
        load_scenario(big)
    bomb = tmp_path / 'bomb.yaml'
    bomb.write_text('a: &a [1, 1, 1]\nb: &b [*a, *a, *a]\nbob_turns: [*b, *b]\n')
    with pytest.raises(ParameterError, match='aliases'):
        load_scenario(bomb)
    listed = tmp_path / 'list.yaml'
    listed.write_text('- 1\n- 2\n')
    with pytest.raises(ParameterError, match='must hold a mapping, got list'):
        load_scenario(listed)


def test_a_long_value_is_never_echoed_in_full(tmp_path):
    path = tmp_path / 'long.yaml'
    path.write_text('bob_start_xy: [' + ', '.join(['1.0'] * 20000) + ']\n')
    with pytest.raises(ParameterError) as err:
        load_scenario(path)
    assert len(str(err.value)) < 400 and 'characters)' in str(err.value)
    path.write_text('name: ' + 'x' * 5000 + '\n')
    with pytest.raises(ParameterError, match="'name' = 'xxxx"):
        load_scenario(path)


def test_the_truth_keeps_its_own_noise_when_the_filter_assumes_another():
    from isac_sim.world import World
    from isac_tracker.state import process_noise

    def bob_path(overrides):
        world = World(load_scenario(None, {'run.slots': 50, 'run.seed': 4, **overrides}))
        path = []
        for _ in range(50):
            path.append(world.observe().bob_state)
            world.advance(None)
        return np.array(path)

    default = bob_path({})
    # The paper's truth is what the default filter assumes, to the bit.
    np.testing.assert_array_equal(
        World(load_scenario()).__dict__['_q_std'], np.sqrt(np.diag(process_noise(load_scenario().tracker)))
    )
    np.testing.assert_array_equal(bob_path({'tracker.sigma_x_m': 2.0, 'tracker.sigma_vx_mps': 0.1}), default)
    noisier = bob_path({'run.bob_position_noise_std_m': 2.0})
    assert not np.array_equal(noisier, default)
    steps = np.diff(noisier[:, [0, 2]] - default[:, [0, 2]], axis=0)  # the extra position noise
    assert 0.5 < np.std(steps) < 1.5
