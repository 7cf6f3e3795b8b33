"""Unit conversions at the edges."""

import math

import pytest

from nibble_drake import units


def test_exact_definitions():
    assert units.mph_to_mps(75.0) == pytest.approx(33.528, abs=1e-12)
    assert units.lbf_to_n(10.0) == pytest.approx(44.482216, rel=1e-7)  # f_r = 44.48 N
    assert units.kmh_to_mps(36.0) == pytest.approx(10.0)
    assert units.g_to_kg(28.0) == pytest.approx(0.028)
    assert units.deg_to_rad(180.0) == pytest.approx(math.pi)


@pytest.mark.parametrize("fwd,back,x", [
    (units.mph_to_mps, units.mps_to_mph, 61.3),
    (units.kmh_to_mps, units.mps_to_kmh, 120.0),
    (units.lbf_to_n, units.n_to_lbf, 15.0),
    (units.g_to_kg, units.kg_to_g, 28.0),
    (units.deg_to_rad, units.rad_to_deg, 400.0),
])
def test_round_trip(fwd, back, x):
    assert back(fwd(x)) == pytest.approx(x, rel=1e-14)


def test_wheel_order_frequency_at_75_mph():
    # P275/65R18 rolling radius 0.38195 m: first order near the 13.8 Hz nibble.
    f = units.wheel_frequency_hz(units.mph_to_mps(75.0), 0.38195)
    assert 13.5 < f < 14.2
    assert f == pytest.approx(33.528 / (2 * math.pi * 0.38195))
