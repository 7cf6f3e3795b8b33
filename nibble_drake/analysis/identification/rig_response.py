"""Describing-function response of the steering modal-test rig (the shared piece).

Model: the full steering (rack + pinion, housing, wheel; :func:`steering_matrices`) in the
modal-test rig, the rack-housing element stuck (its force stays far below its breakaway in
the rig; the time-domain check reports it), the Iwan element on the steering wheel (the
thesis's rack-pinion friction place, eq. 5.11). For a shaker force amplitude F and
frequency w the first-harmonic balance is exact in the linear parts and uses the
describing function k_eq(A) of the smoothed Jenkins bank (tabulated from the very element
law the time-domain systems integrate), A the wheel-angle amplitude:

    theta/F = h31(w) / (1 + k_eq(A) h33(w)),   h = (K - w^2 M + i w C)^-1 without the Iwan,

solved for A on a dense amplitude grid (upper branch). The resonance is the frequency of
the largest steering-wheel acceleration amplitude w^2 A, as read off in the modal test
(:func:`df_resonance_hz`). Both the identification
(:mod:`~nibble_drake.analysis.identification.identify_steering`) and the time-domain
backbone (:mod:`~nibble_drake.analysis.identification.backbone`, its bracket) use it; it
imports neither.
"""

import math

import numpy as np

from nibble_drake.errors import InputError
from nibble_drake.systems.friction import (
    bank_complex_stiffness,
    iwan_bank,
)
from nibble_drake.systems.steering import steering_matrices


def _linear_receptance(vehicle, frequencies_hz, *, rack_housing_stiffness):
    """h31, h33 of the steering without the Iwan element (rad/N, rad/(N m))."""
    M, K, C = steering_matrices(vehicle.steering)
    K = K.copy()
    rel = np.array([1.0, -1.0, 0.0])
    K += rack_housing_stiffness * np.outer(rel, rel)
    w = 2 * math.pi * np.asarray(frequencies_hz, dtype=float)
    Z = K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * C[None]
    H = np.linalg.inv(Z)
    return H[:, 2, 0], H[:, 2, 2]


def df_response(vehicle, force_n, frequencies_hz, *, iwan=None, amplitudes=None):
    """Describing-function steady response of the rig (upper branch).

    Args:
        vehicle: the vehicle (steering params and ``friction.iwan`` unless ``iwan``).
        force_n: shaker force amplitude (N), scalar or array (one curve per force).
        frequencies_hz: frequency grid (Hz).
        iwan: an :class:`~nibble_drake.params.IwanFrictionParams` to use instead.
        amplitudes: wheel-angle amplitude grid (rad) to solve on.

    Returns:
        (sw_angle_amplitude rad, sw_accel_amplitude rad/s^2), arrays (n_force, n_freq);
        NaN where no solution lies on the amplitude grid.
    """
    iw = vehicle.friction.iwan if iwan is None else iwan
    if iw.location != "mesh":
        raise InputError("friction.iwan.location: the identification supports 'mesh' only")
    f = np.asarray(frequencies_hz, dtype=float)
    w = 2 * math.pi * f
    h31, h33 = _linear_receptance(vehicle, f, rack_housing_stiffness=iw.rack_housing_stiffness)
    A = np.geomspace(1e-7, 0.2, 700) if amplitudes is None else np.asarray(amplitudes)
    k, fs = iwan_bank(iw)
    ke = bank_complex_stiffness(A, k, fs, n=iw.smoothing_exponent)
    need = A[None, :] * np.abs(1 + ke[None, :] * h33[:, None]) / np.abs(h31[:, None])
    forces = np.atleast_1d(np.asarray(force_n, dtype=float))
    theta = np.full((forces.size, f.size), np.nan)
    lA = np.log(A)
    for m, F in enumerate(forces):
        has, j, t = _upper_branch(need - F)
        theta[m] = np.where(has, np.exp(lA[j] + t * (lA[j + 1] - lA[j])), np.nan)
    return theta, w[None, :] ** 2 * theta


def _upper_branch(d):
    """Largest-amplitude root of ``d(A) = 0`` per row (frequency) of ``d`` (amplitude
    grid along axis 1): (has a root, grid index j below it, fraction t in [j, j + 1])."""
    rows = np.arange(d.shape[0])
    cross = d[:, :-1] * d[:, 1:] < 0
    has = cross.any(axis=1)
    j = cross.shape[1] - 1 - np.argmax(cross[:, ::-1], axis=1)
    r0, r1 = d[rows, j], d[rows, j + 1]
    return has, j, -r0 / (r1 - r0)


def _parabolic_peak(f, a):
    i = int(np.nanargmax(a))
    if 0 < i < len(a) - 1 and np.all(np.isfinite(a[i - 1:i + 2])):
        y0, y1, y2 = a[i - 1:i + 2]
        den = y0 - 2 * y1 + y2
        if den < 0:
            return float(f[i] + 0.5 * (y0 - y2) / den * (f[1] - f[0]))
    return float(f[i])


TOP_FRACTION = 0.01
""":func:`top_fit_peak`: the points within this fraction of the maximum carry the fit."""


def top_fit_peak(f, a, *, top=TOP_FRACTION):
    """The peak of a sampled curve ``a(f)`` as the vertex of a weighted quadratic fitted
    to its top: every point within ``top`` (relative) of the maximum, weighted by how far
    above that level it lies (``(a / a_max - (1 - top)) / top``, 0 at the level, so a point
    enters the fit continuously); the three-point parabola where fewer than four points
    lie there (a sharp peak).

    Why: at large shaker forces the rig's SW-acceleration curve is flat over 2 Hz (20 lbf:
    within 0.3 % from 10.5 to 12.5 Hz), and the 1e-4 ripple of the describing function's
    tabulated interpolation moves the grid maximum and its three-point parabola by up to
    0.25 Hz when a parameter changes by 0.5 %; the top's vertex changes smoothly
    (docs/calibration.md, "The rig resonance's instrument").
    """
    f = np.asarray(f, dtype=float)
    a = np.asarray(a, dtype=float)
    i = int(np.nanargmax(a))
    amax = a[i]
    w = np.clip((np.nan_to_num(a, nan=0.0) - (1.0 - top) * amax) / (top * amax), 0.0, None)
    m = w > 0
    if m.sum() < 4:
        return _parabolic_peak(f, a)
    c = np.polyfit(f[m] - f[i], a[m], 2, w=np.sqrt(w[m]))
    if c[0] >= 0:
        return _parabolic_peak(f, a)
    return float(f[i] - c[1] / (2.0 * c[0]))


PEAKS = ("parabola", "top")


def df_resonance_hz(vehicle, forces_n, *, iwan=None, lo_hz=4.0, hi_hz=30.0, step_hz=0.05,
                    peak="parabola"):
    """Describing-function resonance (peak SW acceleration), Hz, per force amplitude (N).

    ``peak``: "parabola" (the grid maximum's three-point parabola, what the
    identification was fitted with) or "top" (:func:`top_fit_peak`, smooth in the
    parameters: what the calibration differentiates)."""
    if peak not in PEAKS:
        raise InputError(f"peak {peak!r}: expected one of {', '.join(PEAKS)}")
    f = np.arange(lo_hz, hi_hz + step_hz / 2, step_hz)
    _, acc = df_response(vehicle, forces_n, f, iwan=iwan)
    one = _parabolic_peak if peak == "parabola" else top_fit_peak
    return np.array([one(f, row) for row in acc])
