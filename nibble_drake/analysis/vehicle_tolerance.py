"""Admissible tire nonuniformity for the vehicle: imbalance (g) and T1H (N) per speed.

The response is the linearised order-1 steering-wheel acceleration
(:mod:`nibble_drake.analysis.vehicle_response`: friction stuck, curb). It is proportional
to the excitation amplitude, so the generic solver
(:func:`~nibble_drake.analysis.tolerance.admissible_amplitude`) takes its one-evaluation
linear shortcut (``linear=True``); the bracketing solver would be needed only for an
amplitude-dependent (describing-function) response.

- Imbalance: a wheel weight at the rim radius R_H on the left wheel (rigid-ring tire),
  ``admissible_imbalance_g[k] = threshold / r_per_g(v_k)``.
- T1H: a first-harmonic tangential (fore-aft) hub force of amplitude T1H at each speed
  (speed-independent amplitude; R1H = 0), with the tire replaced by the measured blocked
  force as in HSU-driven runs (``tire="force_source"``, like ``simulate --hsu``).
- A tire given by its HSU results passes when its response stays at or below the
  threshold at every speed (HSU amplitudes scaled with speed by their ``source``).
"""

import numpy as np

from nibble_drake.analysis.tolerance import DEFAULT_THRESHOLD_DEG_S2, admissible_amplitude, passes
from nibble_drake.analysis.vehicle_response import frf_over_speeds, speed_sweep
from nibble_drake.errors import InputError
from nibble_drake.units import rad_to_deg


def _per_speed(speeds_mph, per_unit, threshold):
    table = dict(zip((float(s) for s in speeds_mph), (float(r) for r in per_unit),
                     strict=True))
    return admissible_amplitude(lambda a, s: a * table[float(s)], list(table), threshold,
                                linear=True, probe=1.0)


def tolerance(vehicle, *, speeds_mph, threshold_dps2=DEFAULT_THRESHOLD_DEG_S2,
              model="corner", hsu=None):
    """Largest imbalance (g) and T1H (N) with order-1 SW acceleration <= ``threshold_dps2``.

    Returns a dict: ``speeds_mph``, ``admissible_imbalance_g`` and ``admissible_t1h_N``
    (per speed), ``max_imbalance_g`` / ``max_t1h_N`` (the minimum over the speeds),
    ``limiting_speed_mph`` (where the imbalance minimum is), ``t1h_limiting_speed_mph``,
    ``threshold_dps2``, ``sw_accel_per_g_dps2`` and ``sw_accel_per_t1h_N_dps2`` (the
    linear gains), ``response_model``; with ``hsu``, ``hsu`` = pass/fail of that tire.
    """
    speeds = np.atleast_1d(np.asarray(speeds_mph, dtype=float))
    if speeds.size == 0:
        raise InputError("--speeds-mph: expected at least one speed")
    if len(set(speeds.tolist())) != speeds.size:
        raise InputError("--speeds-mph: speeds must be distinct")
    if not (threshold_dps2 > 0 and np.isfinite(threshold_dps2)):
        raise InputError(f"--threshold-dps2: expected a positive number, got {threshold_dps2}")
    per_g = speed_sweep(vehicle, speeds, imbalance_g=1.0, model=model).sw_accel_dps2
    _, H, _ = frf_over_speeds(vehicle, speeds, model=model, tire="force_source")
    per_t1h = rad_to_deg(np.abs(H[:, 0]))
    imb = _per_speed(speeds, per_g, threshold_dps2)
    t1h = _per_speed(speeds, per_t1h, threshold_dps2)
    out = {
        "max_imbalance_g": imb["overall"],
        "max_t1h_N": t1h["overall"],
        "limiting_speed_mph": imb["limiting_speed"],
        "t1h_limiting_speed_mph": t1h["limiting_speed"],
        "admissible_imbalance_g": [p.admissible for p in imb["per_speed"]],
        "admissible_t1h_N": [p.admissible for p in t1h["per_speed"]],
        "speeds_mph": speeds.tolist(),
        "threshold_dps2": float(threshold_dps2),
        "sw_accel_per_g_dps2": per_g.tolist(),
        "sw_accel_per_t1h_N_dps2": per_t1h.tolist(),
        "model": model,
        "response_model": "linearised vehicle, friction stuck (linear), curb",
    }
    if hsu is not None:
        out["hsu"] = hsu_pass_fail(vehicle, hsu, speeds_mph=speeds,
                                   threshold_dps2=threshold_dps2, model=model)
    return out


def hsu_pass_fail(vehicle, hsu, *, speeds_mph, threshold_dps2=DEFAULT_THRESHOLD_DEG_S2,
                  model="corner"):
    """Pass/fail of a tire given by its HSU results (order-1 harmonics) over the speeds.

    Returns ``{"pass", "max_sw_accel_dps2", "speed_of_max_mph", "margin_dps2",
    "sw_accel_dps2": [...]}``.
    """
    r = speed_sweep(vehicle, speeds_mph, hsu=hsu, model=model)
    table = dict(zip(r.speeds_mph.tolist(), r.sw_accel_dps2.tolist(), strict=True))
    verdict = passes(lambda s: table[float(s)], r.speeds_mph.tolist(), threshold_dps2)
    return {"pass": verdict["pass"], "max_sw_accel_dps2": verdict["max_response"],
            "speed_of_max_mph": verdict["speed_of_max"], "margin_dps2": verdict["margin"],
            "sw_accel_dps2": r.sw_accel_dps2.tolist()}
