"""Admissible tire nonuniformity for the vehicle: imbalance (g) and T1H (N) per speed.

The response is the order-1 steering-wheel acceleration of
:mod:`nibble_drake.analysis.linear.vehicle.response`:

- ``method="periodic"`` (default): harmonic balance with the vehicle's friction (iwan:
  the Iwan bank's describing function at the self-consistent amplitude). The response
  grows faster than the excitation (the element slips more, the steering-wheel mode
  softens toward the wheel band), so the admissible amplitude is found per speed by
  bracketing (doubling from a probe) and ``scipy.optimize.brentq`` on the monotone
  response (:func:`~nibble_drake.analysis.studies.tolerance.admissible_at_speed`).
- ``method="linear"``: friction stuck, response proportional to the amplitude, one
  evaluation per speed. For comparison: with the fitted iwan element it overestimates
  the admissible imbalance near the limiting speed (docs/sensitivity.md).

One linearisation serves every speed (speed independent for the F-150, checked at the
ends of the sweep) and every amplitude: each evaluation is one harmonic-balance solve.

- Imbalance: a wheel weight at the rim radius R_H on the left wheel, blocked force
  ``m R_H Omega^2 e^{ja} [j, -1]`` injected at the left hub.
- T1H: directly, a first-harmonic tangential (fore-aft) blocked hub force of amplitude
  T1H at each speed (speed-independent amplitude, R1H = 0), as measured on an HSU
  machine (hub held), injected at the left hub with the tire in the model.
  ``t1h_of_max_imbalance_N`` adds the T1H that the admissible imbalance itself produces
  at the limiting speed (``m R_H Omega^2``; it comes with an equal R1H).
- A tire given by its HSU results passes when its response stays at or below the
  threshold at every speed (HSU amplitudes scaled with speed by their ``source``).
"""

import numpy as np

from nibble_drake import units
from nibble_drake.analysis.linear.vehicle import response as vr
from nibble_drake.analysis.studies.tolerance import (
    DEFAULT_THRESHOLD_DEG_S2,
    admissible_amplitude,
    passes,
)
from nibble_drake.errors import InputError

PROBE_G = 10.0  # g, first bracket of the imbalance search
PROBE_T1H_N = 10.0  # N, first bracket of the T1H search


def _admissible(response_of, speeds, models, threshold, *, probe, linear, progress=None):
    """(per speed, index of the limiting speed): the generic search of
    :func:`~nibble_drake.analysis.studies.tolerance.admissible_amplitude`, each speed on its
    own linear model."""
    model_at = dict(zip((float(s) for s in speeds), models, strict=True))

    def mapper(fn, speeds):
        for s in speeds:
            yield fn(s)
            if progress is not None:
                progress()

    out = admissible_amplitude(lambda a, s: response_of(model_at[s], a), speeds, threshold,
                               mapper=mapper, probe=probe, linear=linear, rtol=1e-9)
    per = out["per_speed"]
    return per, [p.speed for p in per].index(out["limiting_speed"])


def tolerance(vehicle, *, speeds_mph, threshold_dps2=DEFAULT_THRESHOLD_DEG_S2,
              model=vr.DEFAULT_MODEL, method=vr.DEFAULT_METHOD, friction_model=None, hsu=None,
              progress=None):
    """Largest imbalance (g) and T1H (N) with order-1 SW acceleration <= ``threshold_dps2``.

    Args:
        vehicle: :class:`~nibble_drake.params.Vehicle`.
        speeds_mph: the speed grid, mph.
        threshold_dps2: order-1 SW acceleration limit, deg/s^2.
        model: "axle" (default, the tested configuration) or "corner".
        method: "periodic" (harmonic balance with the friction, default) or "linear"
            (friction stuck).
        friction_model: "iwan" / "linear" (default the vehicle file's).
        hsu: optional HSU results of a tire to pass or fail.
        progress: optional callable, called once per speed and search (2 x speeds).

    Returns a dict: ``speeds_mph``, ``admissible_imbalance_g`` and ``admissible_t1h_N``
    (per speed), ``max_imbalance_g`` / ``max_t1h_N`` (the minimum over the speeds),
    ``limiting_speed_mph`` (where the imbalance minimum is), ``t1h_limiting_speed_mph``,
    ``t1h_of_max_imbalance_N``, ``sw_accel_per_g_dps2`` / ``sw_accel_per_t1h_N_dps2``
    (the small-amplitude, stuck gains), ``evaluations``, ``threshold_dps2``, ``model``,
    ``method``, ``friction``, ``response_model``; with ``hsu``, ``hsu`` = pass/fail.
    """
    vr.check_method(method)
    speeds = np.atleast_1d(np.asarray(speeds_mph, dtype=float))
    if speeds.size == 0:
        raise InputError("--speeds-mph: expected at least one speed")
    if len(set(speeds.tolist())) != speeds.size:
        raise InputError("--speeds-mph: speeds must be distinct")
    if not (threshold_dps2 > 0 and np.isfinite(threshold_dps2)):
        raise InputError(f"--threshold-dps2: expected a positive number, got {threshold_dps2}")
    models, shared = vr.linear_models(vehicle, speeds, model=model,
                                      friction_model=friction_model)
    linear = method == "linear"

    def imbalance_response(vlm, grams):
        return vr.order1(vlm, vr.imbalance_input(vlm, vehicle, grams),
                         method=method).sw_accel_dps2

    def t1h_response(vlm, t1h):
        return vr.order1(vlm, vr.excitation(vlm, vehicle, t1h_N=t1h), method=method).sw_accel_dps2

    imb, wi = _admissible(imbalance_response, speeds, models, threshold_dps2, probe=PROBE_G,
                          linear=linear, progress=progress)
    t1h, wt = _admissible(t1h_response, speeds, models, threshold_dps2, probe=PROBE_T1H_N,
                          linear=linear, progress=progress)
    per_g = [vr.order1(m, vr.imbalance_input(m, vehicle, 1.0), method="linear").sw_accel_dps2
             for m in models]
    per_n = [vr.order1(m, vr.excitation(m, vehicle, t1h_N=1.0), method="linear").sw_accel_dps2
             for m in models]
    lim = models[wi]
    omega = lim.speed / vehicle.tire.rolling_radius
    grams = imb[wi].admissible
    out = {
        "max_imbalance_g": grams,
        "max_t1h_N": t1h[wt].admissible,
        "limiting_speed_mph": float(speeds[wi]),
        "t1h_limiting_speed_mph": float(speeds[wt]),
        "admissible_imbalance_g": [p.admissible for p in imb],
        "admissible_t1h_N": [p.admissible for p in t1h],
        "speeds_mph": speeds.tolist(),
        "threshold_dps2": float(threshold_dps2),
        "t1h_of_max_imbalance_N": units.g_to_kg(grams) * vehicle.tire.rim_radius * omega ** 2,
        "sw_accel_per_g_dps2": per_g,
        "sw_accel_per_t1h_N_dps2": per_n,
        "evaluations": sum(p.evaluations for p in imb + t1h),
        "shared_linearisation": shared,
        "model": model, "method": method, "friction": models[0].friction_model,
        "response_model": vr.response_model(method, models[0].friction_model),
        "t1h_definition": "first-harmonic tangential blocked hub force (HSU, hub held), "
                          "R1H = 0, injected at the left hub with the tire in the model",
    }
    if hsu is not None:
        out["hsu"] = hsu_pass_fail(vehicle, hsu, speeds_mph=speeds,
                                   threshold_dps2=threshold_dps2, model=model, method=method,
                                   friction_model=friction_model, models=(models, shared))
    return out


def hsu_pass_fail(vehicle, hsu, *, speeds_mph, threshold_dps2=DEFAULT_THRESHOLD_DEG_S2,
                  model=vr.DEFAULT_MODEL, method=vr.DEFAULT_METHOD, friction_model=None,
                  models=None):
    """Pass/fail of a tire given by its HSU results (order-1 harmonics) over the speeds.

    Returns ``{"pass", "max_sw_accel_dps2", "speed_of_max_mph", "margin_dps2",
    "sw_accel_dps2": [...]}``.
    """
    r = vr.speed_sweep(vehicle, speeds_mph, hsu=hsu, model=model, method=method,
                       friction_model=friction_model, models=models)
    table = dict(zip(r.speeds_mph.tolist(), r.sw_accel_dps2.tolist(), strict=True))
    verdict = passes(lambda s: table[float(s)], r.speeds_mph.tolist(), threshold_dps2)
    return {"pass": verdict["pass"], "max_sw_accel_dps2": verdict["max_response"],
            "speed_of_max_mph": verdict["speed_of_max"], "margin_dps2": verdict["margin"],
            "sw_accel_dps2": r.sw_accel_dps2.tolist()}
