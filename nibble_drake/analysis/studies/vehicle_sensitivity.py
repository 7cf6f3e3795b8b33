"""Parameter sensitivity of the vehicle's speed-sweep response, with implicit gradients.

The response is the order-1 steering-wheel acceleration of a rim weight over a speed
sweep (:mod:`nibble_drake.analysis.linear.vehicle.response`): by default (``method="periodic"``)
the harmonic balance with the vehicle's friction (iwan: describing functions at the
self-consistent amplitudes), or with ``method="linear"`` the friction stuck. Its metrics
(:func:`sweep_metrics`): the peak (deg/s^2), the critical speed (mph) and the resonance
frequency (Hz, the wheel frequency at the critical speed), with the maximum refined by
the parabola through the grid maximum and its neighbours
(:func:`~nibble_drake.analysis.studies.sensitivity.speed_sweep_metrics`).

Gradients (:func:`gradients`), how they are obtained:

- The harmonic-balance response at speed k is ``y(a*, p)``, with the friction
  amplitudes ``a*`` the fixed point ``G(la, p) = log|x_z(e^la, p)| - la = 0`` (one
  component per friction contact). By the implicit-function theorem
  ``dy/dp = y_p - y_la G_la^-1 G_p``.
- ``G_la``, ``y_la``: central differences in ``la`` on the base model (a 2 x 2 matrix
  per speed; the describing functions are smooth in the amplitude).
- ``G_p``, ``y_p`` at **fixed** amplitudes: central differences (step ``rel_step`` in
  ln p) of the linearisation of the perturbed vehicle, its describing functions and
  its excitation (the state-space matrices are AutoDiffXd Jacobians of the Diagram, but
  the parameters enter the systems as plain floats at construction, so AutoDiff cannot
  see them; they are smooth in p, so this part is accurate to ~1e-8). The fixed point
  is never re-solved for the perturbed vehicle.
- ``d|y| = Re(conj(y) dy) / |y|`` and the parabola-vertex peak and critical speed
  propagated with AutoDiffXd (one derivative component per parameter: every parameter
  in one pass over the speeds).

With ``method="linear"`` the amplitude terms drop out (friction stuck). The test checks
both against central differences of the whole pipeline (rebuild, re-linearise, re-solve
the harmonic balance, re-sweep) within 2 %.

Derived parameter ``friction.iwan.stiffness_scale`` (base 1): one factor on every
stiffness of the steering-wheel friction element (the Jenkins elements' sum
``friction.iwan.stiffness`` and the parallel ``residual_stiffness``), slip forces kept.
This is the thesis's "compliant frictional stiffness" k_mesh2 (eq. 5.7, fig. 7.9): the
element's secant stiffness at every force amplitude scales by the factor.
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.autodiffutils import AutoDiffXd

from nibble_drake import units
from nibble_drake.analysis.linear.vehicle import response as vr
from nibble_drake.analysis.studies.sensitivity import speed_sweep_metrics
from nibble_drake.errors import InputError

DEFAULT_SPEEDS_MPH = tuple(float(s) for s in range(60, 86))
DEFAULT_IMBALANCE_G = 28.0
DEFAULT_MODEL = vr.DEFAULT_MODEL
DEFAULT_METHOD = vr.DEFAULT_METHOD
RESPONSES = ("peak_sw_accel_dps2", "critical_speed_mph", "resonance_frequency_hz")

# Derived parameters: name -> the vehicle-file keys scaled together (value = the factor).
DERIVED = {
    "friction.iwan.stiffness_scale": ("friction.iwan.stiffness",
                                      "friction.iwan.residual_stiffness"),
}

THESIS_VARIATIONS = (
    # (parameter, +-percent, thesis figure, thesis finding)
    ("steering.column_bearing_damping", 50.0, "7.7",
     "little effect except at the 75 mph critical speed, where more damping limits the "
     "resonant response"),
    ("steering.sw_inertia", 25.0, "7.8",
     "noticeable: shifts the resonant frequency (and so the critical speed)"),
    ("friction.iwan.stiffness_scale", 20.0, "7.9",
     "significant: moves the resonant frequency (how much sticking)"),
    ("steering.torsion_bar_stiffness", 20.0, "7.10",
     "relatively small despite the large change; not a key parameter"),
)

# Sections and keys left out of "every parameter", with the reason.
EXCLUDED_PREFIXES = {
    "operating.": "the operating point (speed, nonuniformity), not a design parameter",
    "sensors.": "instrumentation, not in the response",
    "friction.thesis.": "the thesis friction model is not the one analysed (iwan)",
    "tire.literature.": "the literature tire is not the integration tire",
    "suspension.geometry.": "hard points are vectors (vary them with with_parameter)",
}
EXCLUDED_KEYS = {
    "friction.iwan.chi": "Segalman slip-density exponent: the discrete form ignores it",
    "friction.iwan.beta": "Segalman macroslip share: the discrete form ignores it",
    "friction.iwan.n_elements": "an element count, not a physical parameter",
    "suspension.ball_joint_stiffness": "numerical loop-closure penalty, not physical",
    "suspension.ball_joint_damping": "numerical loop-closure penalty, not physical",
    "suspension.wheel_travel_range": "used only by the kinematic reports",
    "suspension.tie_rod_free_length": "checked against the hard points at curb",
    "suspension.corner_lateral_offset": "only positions the corners of the axle",
    "steering.other_side_stiffness": "0 = derived from the mirrored corner at build time",
}
SLIP_KEYS = {
    "friction.iwan.breakaway": "slip force: no effect with friction stuck",
    "friction.iwan.smoothing_exponent": "slider smoothing: no effect with friction stuck",
    "friction.iwan.rack_housing_breakaway": "slip force: no effect with friction stuck",
}
"""Left out for ``method="linear"`` only (they act through the describing functions)."""


def parameter_names(vehicle, method=DEFAULT_METHOD):
    """Every numeric, nonzero, physically meaningful vehicle-file key (dotted names)."""
    names = []
    excluded = dict(EXCLUDED_KEYS, **(SLIP_KEYS if method == "linear" else {}))
    segalman = vehicle.friction.iwan.form == "segalman"

    def walk(obj, prefix):
        for f in dc.fields(obj):
            value = getattr(obj, f.name)
            name = prefix + f.name
            if dc.is_dataclass(value):
                walk(value, name + ".")
            elif (isinstance(value, int | float) and not isinstance(value, bool)
                  and value != 0 and math.isfinite(value)):
                if segalman and name in ("friction.iwan.chi", "friction.iwan.beta"):
                    pass
                elif name in excluded or any(name.startswith(p) for p in EXCLUDED_PREFIXES):
                    continue
                names.append(name)

    walk(vehicle, "")
    return names


def parameter_value(vehicle, name):
    """The value of a vehicle-file key, or 1.0 for a :data:`DERIVED` scale factor."""
    from nibble_drake.vehicle import get_parameter

    if name in DERIVED:
        return 1.0
    try:
        value = get_parameter(vehicle, name)
    except Exception:
        raise InputError(f"--params: no vehicle-file key {name!r} (e.g. steering.sw_inertia"
                         f"; derived: {', '.join(DERIVED)})") from None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"--params {name}: not a number (got {value!r})")
    return float(value)


def parameters(vehicle, names):
    """``{name: value}`` (SI, or the factor 1.0 of a derived parameter)."""
    return {n: parameter_value(vehicle, n) for n in names}


def vehicle_with(vehicle, params):
    """A copy of ``vehicle`` with ``{name: value}`` applied: the vehicle-file keys first,
    then each derived factor on its members' values (so a key and its factor combine)."""
    from nibble_drake.vehicle import get_parameter, with_parameter

    for n, value in params.items():
        if n not in DERIVED:
            vehicle = with_parameter(vehicle, n, float(value))
    for n, value in params.items():
        if n in DERIVED:
            scaled = {m: float(get_parameter(vehicle, m)) * float(value) for m in DERIVED[n]}
            for m, v in scaled.items():
                vehicle = with_parameter(vehicle, m, v)
    return vehicle


def _metrics_from_amplitudes(speeds_mph, amplitudes_dps2, rolling_radius):
    m = speed_sweep_metrics(speeds_mph, amplitudes_dps2)
    return {"peak_sw_accel_dps2": m["peak"], "critical_speed_mph": m["critical_speed_mph"],
            "resonance_frequency_hz": units.mph_to_mps(m["critical_speed_mph"])
            / (2 * math.pi * rolling_radius),
            "on_edge": m["on_edge"]}


def sweep_metrics(vehicle, *, speeds_mph=DEFAULT_SPEEDS_MPH, imbalance_g=DEFAULT_IMBALANCE_G,
                  model=DEFAULT_MODEL, method=DEFAULT_METHOD, friction_model=None,
                  check_speed_dependence=True):
    """Peak order-1 SW acceleration (deg/s^2), critical speed (mph), resonance frequency
    (Hz) of the speed sweep with a left rim weight of ``imbalance_g``."""
    r = vr.speed_sweep(vehicle, speeds_mph, imbalance_g=imbalance_g, model=model,
                       method=method, friction_model=friction_model,
                       check_speed_dependence=check_speed_dependence)
    return _metrics_from_amplitudes(r.speeds_mph, r.sw_accel_dps2,
                                    vehicle.tire.rolling_radius)


def metrics_function(vehicle, **kwargs):
    """``fn(params) -> metrics`` (the :data:`RESPONSES` and ``on_edge``: the maximum on the
    grid's end) for
    :func:`~nibble_drake.analysis.studies.sensitivity.finite_variations` (``params``: names
    -> values, applied over ``vehicle`` by :func:`vehicle_with`)."""

    def fn(params):
        m = sweep_metrics(vehicle_with(vehicle, params), **kwargs)
        return {**{k: m[k] for k in RESPONSES}, "on_edge": m["on_edge"]}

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


def _at_fixed_amplitudes(vlm, vehicle, imbalance_g, amplitudes):
    """(G, y_sw): the fixed-point residual log|x_z| - log a and the SW phasor of ``vlm``
    with its contacts held at ``amplitudes`` (contact -> amplitude)."""
    f = vlm.wheel_hz
    model = vlm.with_amplitudes(amplitudes, reference_frequency_hz=f)
    u = vr.imbalance_input(vlm, vehicle, imbalance_g)
    x, y = vr.respond(model, u, f)
    names = list(amplitudes)
    z = np.array([abs(x[vlm.contacts[n].state_index]) for n in names])
    a = np.array([amplitudes[n] for n in names])
    return np.log(np.maximum(z, 1e-300)) - np.log(a), y[model.base.output_index(vr.OUTPUT)]


def _implicit_sensitivity(vlm, vehicle, imbalance_g, amplitudes, h=1e-6):
    """Row vector S with dy = y_p + S G_p at the fixed point (S = -y_la G_la^-1)."""
    names = list(amplitudes)
    la = np.log([amplitudes[n] for n in names])
    J = np.empty((la.size, la.size))
    ya = np.empty(la.size, dtype=complex)
    for j in range(la.size):
        e = np.zeros(la.size)
        e[j] = h
        gp, yp = _at_fixed_amplitudes(vlm, vehicle, imbalance_g,
                                      dict(zip(names, np.exp(la + e), strict=True)))
        gm, ym = _at_fixed_amplitudes(vlm, vehicle, imbalance_g,
                                      dict(zip(names, np.exp(la - e), strict=True)))
        J[:, j] = (gp - gm) / (2 * h)
        ya[j] = (yp - ym) / (2 * h)
    return -np.linalg.solve(J.T, ya)  # S = -ya J^-1 (as a row: solve J^T S^T = -ya)


def gradients(vehicle, names=None, *, speeds_mph=DEFAULT_SPEEDS_MPH,
              imbalance_g=DEFAULT_IMBALANCE_G, model=DEFAULT_MODEL, method=DEFAULT_METHOD,
              friction_model=None, rel_step=1e-4, progress=None):
    """d metric / d ln(parameter) of every metric for every parameter in ``names``.

    See the module docstring for how the derivatives are obtained. ``names`` defaults to
    :func:`parameter_names`.

    Returns:
        ``{"base": metrics, "gradients": {response: {name: d response / d ln p}},
        "names", "shared_linearisation", "method"}`` (response units per unit of ln p:
        the change for a small relative change dp/p is gradient x dp/p).
    """
    vr.check_method(method)
    names = list(parameter_names(vehicle, method) if names is None else names)
    speeds = np.atleast_1d(np.asarray(speeds_mph, dtype=float))
    R = vehicle.tire.rolling_radius
    models, shared = vr.linear_models(vehicle, speeds, model=model,
                                      friction_model=friction_model)
    sols, S = [], []
    for vlm in models:
        r = vr.order1(vlm, vr.imbalance_input(vlm, vehicle, imbalance_g), method=method)
        amps = ({n: a for n, a in r.amplitudes.items() if a > 0} if method == "periodic"
                else {})
        sols.append((r.sw_accel, amps))
        S.append(_implicit_sensitivity(vlm, vehicle, imbalance_g, amps) if amps else None)
    y = np.array([s[0] for s in sols])
    amp = np.abs(y)
    n = len(names)
    dy = np.zeros((len(speeds), n), dtype=complex)
    base_values = parameters(vehicle, names)
    for j, name in enumerate(names):
        p = base_values[name]
        if p == 0.0:
            raise InputError(f"parameter '{name}': base value 0 has no logarithmic derivative")
        sides = []
        for sign in (1.0, -1.0):
            veh = vehicle_with(vehicle, {name: p * math.exp(sign * rel_step)})
            mods, _ = vr.linear_models(veh, speeds, model=model, friction_model=friction_model,
                                       shared=shared)
            sides.append([_at_fixed_amplitudes(m, veh, imbalance_g, sols[k][1]) if sols[k][1]
                          else (None, vr.order1(m, vr.imbalance_input(m, veh, imbalance_g),
                                                method="linear").sw_accel)
                          for k, m in enumerate(mods)])
        for k in range(len(speeds)):
            (gp, yp), (gm, ym) = sides[0][k], sides[1][k]
            d = (yp - ym) / (2 * rel_step)
            if S[k] is not None:
                d = d + S[k] @ ((gp - gm) / (2 * rel_step))
            dy[k, j] = d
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
            "shared_linearisation": shared, "method": method}


# ------------------------------------------------------------------ variations
def run_variations(vehicle, names, variation_pct, *, speeds_mph=DEFAULT_SPEEDS_MPH,
                   imbalance_g=DEFAULT_IMBALANCE_G, model=DEFAULT_MODEL, method=DEFAULT_METHOD,
                   friction_model=None):
    """Finite +-``variation_pct`` variations of ``names`` (one at a time) on the sweep.

    Returns the :class:`~nibble_drake.analysis.studies.sensitivity.Variation` list.
    """
    from nibble_drake.analysis.studies.sensitivity import finite_variations

    fn = metrics_function(vehicle, speeds_mph=speeds_mph, imbalance_g=imbalance_g,
                          model=model, method=method, friction_model=friction_model)
    return finite_variations(fn, parameters(vehicle, names), names, variation_pct)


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
                "critical_speed_at_grid_end": bool(res.get("on_edge", False)),
            })
    return rows


# ------------------------------------------------------------------ global (Sobol')
def sobol(vehicle, ranges_pct, n, *, speeds_mph=DEFAULT_SPEEDS_MPH,
          imbalance_g=DEFAULT_IMBALANCE_G, model=DEFAULT_MODEL, method=DEFAULT_METHOD,
          friction_model=None, seed=0, progress=None):
    """Sobol' indices of the peak and the critical speed over uniform +-pct ranges.

    ``ranges_pct``: ``{name: pct}``, each parameter uniform on value * (1 -/+ pct/100),
    independent. ``n`` base samples (a power of two), ``n (d + 2)`` sweeps with one
    linearisation each: the speed independence of the linearisation is checked once at
    the base vehicle and assumed for the samples. Uses our Saltelli/Jansen estimators
    (:func:`~nibble_drake.analysis.studies.sensitivity.sobol_study`).

    Returns ``{response: sobol_study result}`` for the peak and the critical speed.
    """
    from nibble_drake.analysis.studies.sensitivity import sobol_study

    names = list(ranges_pct)
    base = parameters(vehicle, names)
    _, shared = vr.linear_models(vehicle, [speeds_mph[0], speeds_mph[-1]], model=model,
                                 friction_model=friction_model)
    if not shared:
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
                                  imbalance_g=imbalance_g, model=model, method=method,
                                  friction_model=friction_model, check_speed_dependence=False)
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
