"""Admissible amplitude on an analytic resonance curve (linear and hardening)."""

import math

import numpy as np
import pytest

from nibble_drake.analysis.studies.tolerance import (
    admissible_amplitude,
    admissible_at_speed,
    is_proportional,
    passes,
)
from nibble_drake.errors import InputError, SimulationError

FN_MPH, ZETA = 75.0, 0.05  # resonance speed (a stand-in for the 13.8 Hz critical speed)


def gain(speed):
    """Response per unit amplitude: an imbalance-driven 1-DOF resonance (force ~ speed^2)."""
    r = speed / FN_MPH
    return 100.0 * r**2 / math.sqrt((1 - r**2) ** 2 + (2 * ZETA * r) ** 2)


def linear(a, s):
    return a * gain(s)


def hardening(a, s):
    return a * gain(s) + 0.5 * a**3


SPEEDS = np.arange(60.0, 86.0, 1.0)


def test_linear_shortcut_equals_threshold_over_gain_and_limits_at_resonance():
    out = admissible_amplitude(linear, SPEEDS, 400.0, linear="auto", probe=10.0)
    for t in out["per_speed"]:
        assert t.method == "linear" and t.limited
        assert t.admissible == pytest.approx(400.0 / gain(t.speed), rel=1e-12)
    assert out["limiting_speed"] == SPEEDS[np.argmax([gain(s) for s in SPEEDS])]
    assert out["overall"] == pytest.approx(400.0 / max(gain(s) for s in SPEEDS), rel=1e-12)


def test_bracketing_agrees_with_the_shortcut_and_solves_nonlinear_curves():
    for s in (62.0, 75.0, 84.0):
        lin = admissible_at_speed(linear, s, 400.0, probe=1.0, linear=True)
        bre = admissible_at_speed(linear, s, 400.0, probe=1.0, linear=False)
        assert bre.method == "brentq" and bre.admissible == pytest.approx(lin.admissible,
                                                                          rel=1e-9)
    assert not is_proportional(hardening, 75.0, probe=1.0)
    t = admissible_at_speed(hardening, 75.0, 400.0, probe=1.0, linear="auto")
    assert t.method == "brentq"
    assert hardening(t.admissible, 75.0) == pytest.approx(400.0, rel=1e-9)
    assert t.admissible < 400.0 / gain(75.0)  # hardening term only lowers it


def test_amplitude_cap_and_response_above_threshold_at_zero():
    capped = admissible_at_speed(linear, 60.0, 400.0, probe=1.0, amplitude_max=2.0)
    assert capped.admissible == 2.0 and not capped.limited
    offset = admissible_at_speed(lambda a, s: 500.0 + a, 60.0, 400.0)
    assert offset.admissible == 0.0 and offset.limited
    with pytest.raises(SimulationError, match="not finite"):
        admissible_at_speed(lambda a, s: math.nan, 60.0, 400.0)
    with pytest.raises(InputError, match="--threshold"):
        admissible_at_speed(linear, 60.0, -1.0)


def test_pass_fail_of_a_tire():
    good = passes(lambda s: linear(0.3, s), SPEEDS, 400.0)
    bad = passes(lambda s: linear(0.5, s), SPEEDS, 400.0)
    assert good["pass"] and not bad["pass"]
    assert bad["speed_of_max"] == SPEEDS[np.argmax([gain(s) for s in SPEEDS])]
    assert good["margin"] == pytest.approx(400.0 - good["max_response"])
