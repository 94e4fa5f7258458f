"""Parameter validation: bad values are refused with the parameter's name, the value and the range."""

from __future__ import annotations

import math
import re
import subprocess
import sys

import pytest

from conftest import TOP
from isac_common.params import ParameterError, PlannerParams, SystemParams, TrackerParams, specs_of

pytestmark = pytest.mark.unit


@pytest.mark.parametrize(
    'name, value',
    [
        ('bandwidth_hz', -1e6),
        ('bandwidth_hz', 0.0),
        ('altitude_m', 0.0),
        ('altitude_m', -50.0),
        ('noise_bob_dbm', math.nan),
        ('noise_eve_dbm', math.inf),
        ('area_x_m', 0.0),
        ('area_y_m', -10.0),
        ('slot_s', 0.0),
        ('v_max_mps', -1.0),
        ('rho0_db', 3.0),
        ('tx_power_dbm', math.nan),
    ],
)
def test_invalid_system_parameter_is_named(name, value):
    with pytest.raises(ParameterError) as info:
        SystemParams(**{name: value})
    message = str(info.value)
    assert f"'{name}'" in message
    assert (repr(value) if math.isnan(value) or math.isinf(value) else f'{value:g}') in message
    spec = {s.name: s for s in specs_of(SystemParams)}[name]
    assert spec.range_text() in message


@pytest.mark.parametrize('value', [-0.1, 1.5, math.nan])
def test_alpha_outside_unit_interval_is_refused(value):
    with pytest.raises(ParameterError, match=r"'alpha'.*\[0, 1\]"):
        PlannerParams(alpha=value)


def test_wrong_types_are_refused():
    with pytest.raises(ParameterError, match="'altitude_m' = '50'"):
        SystemParams(altitude_m='50')
    with pytest.raises(ParameterError, match="'tracking_period_slots' = 2.5"):
        TrackerParams(tracking_period_slots=2.5)
    with pytest.raises(ParameterError, match="'solver' = 'cvx'"):
        PlannerParams(solver='cvx')
    with pytest.raises(ParameterError, match="'altitude_m' = True"):
        SystemParams(altitude_m=True)


def test_unknown_parameter_is_refused_by_name():
    with pytest.raises(ParameterError, match='unknown parameter.*altitude\\b'):
        SystemParams.from_mapping({'altitude': 50.0})


def test_defaults_are_the_papers():
    p = SystemParams()
    assert (p.area_x_m, p.area_y_m, p.slot_s, p.altitude_m, p.v_max_mps) == (1000, 1000, 0.1, 50, 50)
    assert (p.rho0_db, p.noise_bob_dbm, p.noise_eve_dbm, p.bandwidth_hz) == (-60, -100, -100, 1e6)
    t = TrackerParams()
    assert (t.sigma_x_m, t.sigma_y_m, t.sigma_vx_mps, t.sigma_vy_mps, t.sigma_range_m) == (1, 1, 0.5, 0.5, 2)
    assert t.tracking_period_slots == 10
    assert p.step_m == pytest.approx(5.0)


def test_every_spec_default_passes_its_own_check():
    for cls in (SystemParams, TrackerParams, PlannerParams):
        for spec in specs_of(cls):
            assert spec.check(spec.default) == spec.default
            assert spec.description and re.match(r'^[a-z][a-z0-9_]*$', spec.name)


@pytest.mark.process
def test_shipped_yaml_files_match_the_specs():
    # The YAML under each package's config/ is rendered from the specs; a hand edit or a
    # changed default without re-rendering fails here.
    result = subprocess.run(
        [sys.executable, str(TOP / 'scripts' / 'render_params.py'), '--check'], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
