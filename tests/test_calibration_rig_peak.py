"""The rig resonance's instrument in the calibration (``rig_response.top_fit_peak``): the
vertex of the top of a flat curve follows the curve's true peak smoothly, where the grid
maximum's three-point parabola jumps with a 1e-4 ripple; on the steering rig's
describing-function curves at 10-20 lbf the top's resonance changes smoothly with the
friction's residual stiffness, the parabola's by jumps (why the fit stalled, issue 26)."""

import numpy as np
import pytest

from nibble_drake.analysis.calibration.priors import load_priors, vehicle_at
from nibble_drake.analysis.identification.rig_response import (
    _parabolic_peak,
    df_resonance_hz,
    top_fit_peak,
)
from nibble_drake.errors import InputError
from nibble_drake.vehicle import load_vehicle

LBF = 4.4482216152605


def _flat_peak(f, centre):
    """A 2 Hz-wide flat top (0.3 % down at +-1 Hz) with a 1e-4 ripple of 0.37 Hz."""
    return 1.0 - 0.003 * (f - centre) ** 2 + 1e-4 * np.sin(2 * np.pi * f / 0.37)


def test_top_fit_follows_a_flat_peak_that_the_parabola_loses():
    f = np.arange(4.0, 30.0, 0.05)
    centres = np.arange(11.30, 11.50, 0.002)
    top = np.array([top_fit_peak(f, _flat_peak(f, c)) for c in centres])
    par = np.array([_parabolic_peak(f, _flat_peak(f, c)) for c in centres])
    # the top's vertex: within 0.03 Hz of the true peak, steps of at most 3x the centre's
    assert np.max(np.abs(top - centres)) < 0.03
    assert np.max(np.abs(np.diff(top))) < 3 * 0.002
    # the parabola's: off by more, and by jumps
    assert np.max(np.abs(par - centres)) > 0.05
    assert np.max(np.abs(np.diff(par))) > 0.05


def test_top_fit_of_a_sharp_peak_is_the_parabola():
    """Fewer than four points within 1 % of the maximum: the three-point parabola."""
    f = np.arange(4.0, 30.0, 0.05)
    a = 1.0 / ((f - 19.23) ** 2 + 0.01)  # a sharp resonance
    assert top_fit_peak(f, a) == _parabolic_peak(f, a)
    assert top_fit_peak(f, a) == pytest.approx(19.23, abs=0.01)


def test_rig_resonance_smooth_in_the_residual_stiffness_with_the_top_fit():
    """10, 15, 20 lbf over residual-stiffness scales 0.58-0.66 (steps of 0.01): the
    top's resonance moves by < 0.03 Hz per step (measured <= 0.019), the parabola's jumps
    by > 0.1 Hz somewhere (measured 0.24 Hz at 15 lbf between 0.63 and 0.64: 1.6 sigma of
    a rig fact)."""
    truck = load_vehicle()
    priors = load_priors("f150", vehicle=truck)
    forces = np.array([10.0, 15.0, 20.0]) * LBF
    top, par = [], []
    for s in np.arange(0.58, 0.665, 0.01):
        v = vehicle_at(truck, priors, {"friction.iwan.residual_stiffness": float(s)})
        top.append(df_resonance_hz(v, forces, peak="top"))
        par.append(df_resonance_hz(v, forces, peak="parabola"))
    top, par = np.array(top), np.array(par)
    assert np.max(np.abs(np.diff(top, axis=0))) < 0.03
    assert np.max(np.abs(np.diff(par, axis=0))) > 0.1
    # both estimate the same resonance (a flat top's centre vs its grid maximum)
    assert np.max(np.abs(top - par)) < 0.3


def test_unknown_peak_estimate_is_refused():
    with pytest.raises(InputError, match="peak 'max'"):
        df_resonance_hz(load_vehicle(), [10 * LBF], peak="max")
