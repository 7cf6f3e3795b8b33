"""Parameter sensitivity of the vehicle's speed-sweep response, with semi-analytic gradients.

The response is the linearised order-1 steering-wheel acceleration of a rim weight over a
speed sweep (:mod:`nibble_drake.analysis.vehicle_response`: uniform tire, stuck friction,
curb). Its metrics (:func:`sweep_metrics`): the peak (deg/s^2), the critical speed (mph)
and the resonance frequency (Hz, the wheel frequency at the critical speed), with the
maximum refined by the parabola through the grid maximum and its neighbours
(:func:`~nibble_drake.analysis.sensitivity.speed_sweep_metrics`).

Gradients (:func:`gradients`), how they are obtained, honestly:

- ``dA/dlog p``, ``dB``, ``dC``, ``dD`` of the state-space matrices come from **central
  differences of the linearisation** (the matrices themselves are exact AutoDiffXd
  Jacobians of the Diagram, but the parameters enter the systems as plain floats at
  construction, so AutoDiff cannot see them). Step: 1e-4 relative (``rel_step``). The
  matrices are smooth in the parameters, so this part is accurate to ~1e-8.
- From there everything is **exact**: the FRF derivative ``dH = dC X + L dA X + L dB +
  dD`` with ``X = (jwI - A)^-1 B``, ``L = C (jwI - A)^-1``; the explicit dependence of
  the excitation (``w = v / R``: rolling radius; ``F = m R_H w^2``: rim radius) by hand;
  ``d|y| = Re(conj(y) dy) / |y|``; and the parabola-vertex peak and critical speed
  propagated with AutoDiffXd (one derivative component per parameter: every parameter in
  one pass over the speeds).

The test checks these against central differences of the whole pipeline (rebuild,
re-linearise, re-sweep) within 2 % for the parameters that matter.
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.autodiffutils import AutoDiffXd

from nibble_drake import units
from nibble_drake.analysis.sensitivity import speed_sweep_metrics, vehicle_with
from nibble_drake.analysis.vehicle_response import (
    linear_models,
    linear_vehicle,
    rim_weight_phasor,
)
from nibble_drake.errors import InputError

DEFAULT_SPEEDS_MPH = tuple(float(s) for s in range(60, 86))
DEFAULT_IMBALANCE_G = 28.0
RESPONSES = ("peak_sw_accel_dps2", "critical_speed_mph", "resonance_frequency_hz")

THESIS_VARIATIONS = (
    # (vehicle-file key, +-percent, thesis figure, thesis finding)
    ("steering.column_bearing_damping", 50.0, "7.7",
     "little effect except at the 75 mph critical speed, where more damping limits the "
     "resonant response"),
    ("steering.sw_inertia", 25.0, "7.8",
     "noticeable: shifts the resonant frequency (and so the critical speed)"),
    ("friction.iwan.stiffness", 20.0, "7.9",
     "significant: moves the resonant frequency (how much sticking)"),
    ("steering.torsion_bar_stiffness", 20.0, "7.10",
     "relatively small despite the large change; not a key parameter"),
)

# Sections and keys left out of "every parameter", with the reason.
EXCLUDED_PREFIXES = {
    "operating.": "the operating point (speed, nonuniformity), not a design parameter",
    "sensors.": "instrumentation, not in the response",
    "friction.thesis.": "the thesis friction model is not used (friction stuck: linear)",
    "tire.literature.": "the literature tire is not the integration tire",
    "suspension.geometry.": "hard points are vectors (vary them with with_parameter)",
}
EXCLUDED_KEYS = {
    "friction.iwan.breakaway": "slip force: no effect with friction stuck",
    "friction.iwan.chi": "Iwan slip density: no effect with friction stuck",
    "friction.iwan.beta": "Iwan macroslip share: no effect with friction stuck",
    "friction.iwan.smoothing_exponent": "slider smoothing: no effect with friction stuck",
    "friction.iwan.rack_housing_breakaway": "slip force: no effect with friction stuck",
    "friction.iwan.n_elements": "an element count, not a physical parameter",
    "suspension.ball_joint_stiffness": "numerical loop-closure penalty, not physical",
    "suspension.ball_joint_damping": "numerical loop-closure penalty, not physical",
    "suspension.wheel_travel_range": "used only by the kinematic reports",
    "suspension.tie_rod_free_length": "checked against the hard points at curb",
    "suspension.corner_lateral_offset": "only positions the corners of the axle",
    "steering.other_side_stiffness": "0 = derived from the mirrored corner at build time",
}


def parameter_names(vehicle):
    """Every numeric, nonzero, physically meaningful vehicle-file key (dotted names)."""
    names = []

    def walk(obj, prefix):
        for f in dc.fields(obj):
            value = getattr(obj, f.name)
            name = prefix + f.name
            if dc.is_dataclass(value):
                walk(value, name + ".")
            elif (isinstance(value, int | float) and not isinstance(value, bool)
                  and value != 0 and math.isfinite(value)):
                if name in EXCLUDED_KEYS or any(name.startswith(p) for p in EXCLUDED_PREFIXES):
                    continue
                names.append(name)

    walk(vehicle, "")
    return names


def _metrics_from_amplitudes(speeds_mph, amplitudes_dps2, rolling_radius):
    m = speed_sweep_metrics(speeds_mph, amplitudes_dps2)
    return {"peak_sw_accel_dps2": m["peak"], "critical_speed_mph": m["critical_speed_mph"],
            "resonance_frequency_hz": units.mph_to_mps(m["critical_speed_mph"])
            / (2 * math.pi * rolling_radius),
            "on_edge": m["on_edge"]}


def sweep_metrics(vehicle, *, speeds_mph=DEFAULT_SPEEDS_MPH, imbalance_g=DEFAULT_IMBALANCE_G,
                  model="corner", check_speed_dependence=True):
    """Peak order-1 SW acceleration (deg/s^2), critical speed (mph), resonance frequency
    (Hz) of the linearised speed sweep with a rim weight of ``imbalance_g``."""
    from nibble_drake.analysis.vehicle_response import speed_sweep

    r = speed_sweep(vehicle, speeds_mph, imbalance_g=imbalance_g, model=model,
                    check_speed_dependence=check_speed_dependence)
    return _metrics_from_amplitudes(r.speeds_mph, r.sw_accel_dps2,
                                    vehicle.tire.rolling_radius)


def metrics_function(vehicle, **kwargs):
    """``fn(params) -> metrics`` for :func:`~nibble_drake.analysis.sensitivity.finite_variations`
    (``params``: dotted vehicle-file names -> SI values, applied over ``vehicle``)."""

    def fn(params):
        m = sweep_metrics(vehicle_with(vehicle, params), **kwargs)
        return {k: m[k] for k in RESPONSES}

    return fn


# ------------------------------------------------------------------ gradients
def _vertex_ad(s, v):
    """Parabola-refined maximum of AutoDiff values ``v`` on grid ``s`` (as speed_sweep_metrics)."""
    vals = np.array([x.value() for x in v])
    i = int(np.argmax(vals))
    if i == 0 or i == len(s) - 1:
        return v[i], AutoDiffXd(float(s[i]), np.zeros(v[i].derivatives().size))
    x0, x1, x2 = (float(x) for x in s[i - 1:i + 2])
    y0, y1, y2 = v[i - 1], v[i], v[i + 1]
    d0, d2 = (y1 - y0) / (x1 - x0), (y2 - y1) / (x2 - x1)
    curv = (d2 - d0) / (x2 - x0)
    if not curv.value() < 0:
        return y1, AutoDiffXd(x1, np.zeros(y1.derivatives().size))
    crit = (x0 + x1) / 2 - d0 / (2 * curv)
    if crit.value() < x0 or crit.value() > x2:
        crit = AutoDiffXd(min(max(crit.value(), x0), x2), np.zeros(y1.derivatives().size))
    peak = y0 + d0 * (crit - x0) + curv * (crit - x0) * (crit - x1)
    return peak, crit


def gradients(vehicle, names=None, *, speeds_mph=DEFAULT_SPEEDS_MPH,
              imbalance_g=DEFAULT_IMBALANCE_G, model="corner", rel_step=1e-4, progress=None):
    """d metric / d log(parameter) of every metric for every parameter in ``names``.

    See the module docstring for how the derivatives are obtained. ``names`` defaults to
    :func:`parameter_names`.

    Returns:
        ``{"base": metrics, "gradients": {response: {name: d response / d log p}}}``
        (response units per unit of log p, i.e. the change for a small relative change
        times that change).
    """
    names = list(parameter_names(vehicle) if names is None else names)
    speeds = np.atleast_1d(np.asarray(speeds_mph, dtype=float))
    v = units.mph_to_mps(speeds)
    R, RH = vehicle.tire.rolling_radius, vehicle.tire.rim_radius
    omega = v / R
    lins = linear_models(vehicle, v, model=model)
    shared = all(lv is lins[0] for lv in lins)
    F = np.array([rim_weight_phasor(mass_kg=units.g_to_kg(imbalance_g), omega=w,
                                    rim_radius=RH) for w in omega])
    # Resolvent pieces per speed: X = (jwI - A)^-1 B, L = C (jwI - A)^-1.
    Xs, Ls, H = [], [], []
    for lv, w in zip(lins, omega, strict=True):
        M = 1j * w * np.eye(lv.A.shape[0]) - lv.A
        X = np.linalg.solve(M, lv.B.astype(complex))
        L = np.linalg.solve(M.T, lv.C.T.astype(complex)).T
        Xs.append(X)
        Ls.append(L)
        H.append((lv.C @ X + lv.D)[0])
    H = np.array(H)
    y = np.sum(H * F, axis=1)
    amp = np.abs(y)
    n = len(names)
    dy = np.zeros((len(speeds), n), dtype=complex)
    for j, name in enumerate(names):
        p = _value_of(vehicle, name)
        plus = _perturbed(vehicle_with(vehicle, {name: p * (1 + rel_step)}), v, model, shared)
        minus = _perturbed(vehicle_with(vehicle, {name: p * (1 - rel_step)}), v, model, shared)
        dlogw = -1.0 if name == "tire.rolling_radius" else 0.0  # w = v / R
        dlogF = (1.0 if name == "tire.rim_radius" else 0.0) + 2.0 * dlogw
        for k in range(len(speeds)):
            dA, dB, dC, dD = ((a - b) / (2 * rel_step) for a, b in
                              zip(plus[k].matrices(), minus[k].matrices(), strict=True))
            X, L = Xs[k], Ls[k]
            dH = (dC @ X + L @ dA @ X + L @ dB + dD)[0]
            if dlogw:
                # dH/dw = -j L X (from d/dw (jwI - A)^-1 = -j (jwI - A)^-2)
                dH = dH + (-1j * (L @ X)[0]) * omega[k] * dlogw
            dy[k, j] = np.dot(dH, F[k]) + y[k] * dlogF
        if progress is not None:
            progress(j + 1, n)
    damp = np.real(np.conj(y)[:, None] * dy) / amp[:, None]
    scale = units.rad_to_deg(1.0)
    vals = np.array([AutoDiffXd(scale * a, scale * d) for a, d in zip(amp, damp, strict=True)],
                    dtype=object)
    peak, crit = _vertex_ad(speeds, vals)
    dlogR = np.array([1.0 if nm == "tire.rolling_radius" else 0.0 for nm in names])
    f_res = units.mph_to_mps(crit.value()) / (2 * math.pi * R)
    df = f_res * (crit.derivatives() / crit.value() - dlogR)
    base = _metrics_from_amplitudes(speeds, scale * amp, R)
    grads = {
        "peak_sw_accel_dps2": dict(zip(names, peak.derivatives().tolist(), strict=True)),
        "critical_speed_mph": dict(zip(names, crit.derivatives().tolist(), strict=True)),
        "resonance_frequency_hz": dict(zip(names, df.tolist(), strict=True)),
    }
    return {"base": base, "gradients": grads, "names": names,
            "shared_linearisation": shared}


def _perturbed(vehicle, speeds, model, shared):
    """Linearisations of a perturbed vehicle: one (reused) when the base is speed
    independent (checked at the ends of the sweep for the base), else one per speed."""
    if shared:
        lv = linear_vehicle(vehicle, speed=speeds[0], model=model)
        return [lv] * len(speeds)
    return [linear_vehicle(vehicle, speed=s, model=model) for s in speeds]


def _value_of(vehicle, name):
    from nibble_drake.analysis.sensitivity import vehicle_parameters

    value = vehicle_parameters(vehicle, [name])[name]
    if value == 0.0:
        raise InputError(f"parameter '{name}': base value 0 has no logarithmic derivative")
    return value


# ------------------------------------------------------------------ variations
def run_variations(vehicle, names, variation_pct, *, speeds_mph=DEFAULT_SPEEDS_MPH,
                   imbalance_g=DEFAULT_IMBALANCE_G, model="corner"):
    """Finite +-``variation_pct`` variations of ``names`` (one at a time) on the sweep.

    Returns the :class:`~nibble_drake.analysis.sensitivity.Variation` list.
    """
    from nibble_drake.analysis.sensitivity import finite_variations, vehicle_parameters

    base = vehicle_parameters(vehicle, names)
    fn = metrics_function(vehicle, speeds_mph=speeds_mph, imbalance_g=imbalance_g,
                          model=model)
    return finite_variations(fn, base, names, variation_pct)


def variation_rows(variations):
    """The CLI's rows: one per (parameter, sign) with the changes of the metrics."""
    rows = []
    for var in variations:
        for sign, res, value in ((-1, var.low, var.low_value), (+1, var.high, var.high_value)):
            b = var.base
            rows.append({
                "name": var.name, "variation_pct": sign * var.pct, "value": value,
                "peak_sw_accel_dps2": res["peak_sw_accel_dps2"],
                "peak_sw_accel_change_pct": 100.0 * (res["peak_sw_accel_dps2"]
                                                     / b["peak_sw_accel_dps2"] - 1.0),
                "critical_speed_mph": res["critical_speed_mph"],
                "critical_speed_change_mph": res["critical_speed_mph"]
                - b["critical_speed_mph"],
                "resonance_frequency_change_hz": res["resonance_frequency_hz"]
                - b["resonance_frequency_hz"],
            })
    return rows


# ------------------------------------------------------------------ global (Sobol')
def sobol(vehicle, ranges_pct, n, *, speeds_mph=DEFAULT_SPEEDS_MPH,
          imbalance_g=DEFAULT_IMBALANCE_G, model="corner", seed=0, progress=None):
    """Sobol' indices of the peak and the critical speed over uniform +-pct ranges.

    ``ranges_pct``: ``{name: pct}``, each parameter uniform on value * (1 -/+ pct/100),
    independent. ``n`` base samples (a power of two), ``n (d + 2)`` sweeps with one
    linearisation each: the speed independence of the linearisation is checked once at
    the base vehicle and assumed for the samples. Uses our Saltelli/Jansen estimators
    (:func:`~nibble_drake.analysis.sensitivity.sobol_study`).

    Returns ``{response: sobol_study result}`` for the peak and the critical speed.
    """
    from nibble_drake.analysis.sensitivity import sobol_study, vehicle_parameters
    from nibble_drake.analysis.vehicle_response import linear_models

    names = list(ranges_pct)
    base = vehicle_parameters(vehicle, names)
    v = units.mph_to_mps(np.asarray(speeds_mph, dtype=float))
    lins = linear_models(vehicle, [v[0], v[-1]], model=model)
    if lins[0] is not lins[1]:
        raise InputError("sobol: the linearisation depends on speed for this vehicle; "
                         "not supported")
    bounds = {k: tuple(sorted((base[k] * (1 - p / 100), base[k] * (1 + p / 100))))
              for k, p in ranges_pct.items()}
    cache = {}
    count = [0]

    def evaluate_many(batch):
        out = []
        for params in batch:
            key = tuple(sorted(params.items()))
            if key not in cache:
                m = sweep_metrics(vehicle_with(vehicle, params), speeds_mph=speeds_mph,
                                  imbalance_g=imbalance_g, model=model,
                                  check_speed_dependence=False)
                cache[key] = {k: m[k] for k in RESPONSES}
            out.append(cache[key])
            count[0] += 1
            if progress is not None:
                progress(count[0], len(batch))
        return out

    result = {}
    for response in ("peak_sw_accel_dps2", "critical_speed_mph"):
        result[response] = sobol_study(None, bounds, n, base_params=base, response=response,
                                       seed=seed, evaluate_many=evaluate_many)
        count[0] = 0
    return result
