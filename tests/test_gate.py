"""The tracker's gate (isac_tracker.gate): what counts as a measurement, at its exact edges. Written
against the mutants that survived make mutate (docs/mutation.md)."""

from __future__ import annotations

import math

import pytest

from isac_common.params import SystemParams
from isac_tracker.gate import (
    MAX_RANGE_RATE_MPS,
    InnovationGate,
    check_range,
    check_range_rate,
    range_bounds_m,
)
from isac_tracker.updater import Innovation

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()


def test_a_range_rate_of_exactly_1000_m_s_is_a_measurement_and_a_hair_more_is_not():
    assert MAX_RANGE_RATE_MPS == 1000.0
    assert check_range_rate(1000.0) is None and check_range_rate(-1000.0) is None
    assert 'beyond 1000 m/s' in check_range_rate(1000.001)
    assert 'not finite' in check_range_rate(math.nan)


def test_the_gate_accepts_an_innovation_exactly_at_its_quantile():
    gate = InnovationGate(0.99)
    assert gate.threshold == pytest.approx(6.6349, abs=1e-4)  # chi-square, 1 dof, 99 %
    gate.threshold = 4.0  # a quantile an innovation can meet exactly: 2^2 / 1
    assert Innovation(residual_m=2.0, variance_m2=1.0).nis == 4.0
    assert gate.accepts(Innovation(residual_m=2.0, variance_m2=1.0))
    assert not gate.accepts(Innovation(residual_m=2.0, variance_m2=0.999))
    assert InnovationGate(0.0).threshold == math.inf  # off


def test_a_range_may_fall_six_sigma_past_either_end_of_the_area():
    low, high = range_bounds_m(SYSTEM, 2.0)
    assert (low, high) == (SYSTEM.altitude_m - 12.0, SYSTEM.max_range_m + 12.0)
    assert check_range(low, SYSTEM, 2.0) is None and check_range(high, SYSTEM, 2.0) is None
    assert 'below the altitude' in check_range(math.nextafter(low, 0.0), SYSTEM, 2.0)
    assert 'beyond the largest range' in check_range(math.nextafter(high, math.inf), SYSTEM, 2.0)


@pytest.mark.parametrize(
    'range_m, reason', [(-0.5, 'negative'), (0.0, 'below the altitude'), (0.5, 'below the altitude')]
)
def test_only_a_range_under_zero_is_called_negative(range_m, reason):
    assert reason in check_range(range_m, SYSTEM, 2.0)
