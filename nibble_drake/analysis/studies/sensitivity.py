"""Sensitivity machinery: one-at-a-time variations, gradients, ranking, tornado, Sobol indices.

Generic over the model: a response function maps a dict of named parameters (vehicle-file
names such as ``"steering.sw_inertia"``, SI values) to a dict of named responses
(``{"peak_sw_accel_deg_s2": ..., "critical_speed_mph": ...}``). Evaluations are independent,
so every function here takes an optional ``evaluate_many(list_of_param_dicts) ->
list_of_response_dicts``; :func:`study_runner` builds one on the study executors of
:mod:`nibble_drake.analysis.studies.sweep` (process pool, Dask, resumable store).

Global variance-based indices (:func:`saltelli_sample`, :func:`sobol_indices`) are our own
~60 lines of numpy: Saltelli's A/B/AB_i design on a scrambled Sobol' sequence
(``scipy.stats.qmc``), Saltelli (2010) first-order and Jansen (1999) total-effect
estimators, bootstrap confidence intervals. That is all SALib would give us here, without
a dependency; the Ishigami test checks it against the analytic indices.
"""

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from nibble_drake.errors import InputError, SimulationError


def _serial_map(fn):
    return lambda many: [fn(p) for p in many]


def _as_dict(value):
    """A response as a dict (a bare number becomes ``{"response": value}``)."""
    if isinstance(value, Mapping):
        return {str(k): float(v) for k, v in value.items()}
    return {"response": float(value)}


# --------------------------------------------------------------------------------------
# One at a time


@dataclasses.dataclass(frozen=True)
class Variation:
    """Responses at a parameter's base value and at base * (1 -/+ pct/100).

    Attributes:
        name: the parameter's name (vehicle-file dotted name).
        pct: the variation, percent of the base value.
        base_value, low_value, high_value: the parameter values (SI).
        base, low, high: response dicts at those values (the others at base).
    """

    name: str
    pct: float
    base_value: float
    low_value: float
    high_value: float
    base: Mapping
    low: Mapping
    high: Mapping

    def change(self, response):
        """(low - base, high - base) of ``response``, in its units."""
        b = self.base[response]
        return self.low[response] - b, self.high[response] - b

    def change_pct(self, response):
        """(low, high) change of ``response`` in percent of its base value."""
        b = self.base[response]
        lo, hi = self.change(response)
        scale = 100.0 / b if b != 0 else math.nan
        return lo * scale, hi * scale

    def elasticity(self, response):
        """Central-difference elasticity (d r / r) / (d p / p), dimensionless."""
        b = self.base[response]
        if b == 0:
            return math.nan
        return (self.high[response] - self.low[response]) / b / (2 * self.pct / 100.0)


def finite_variations(fn, base_params: Mapping, names: Sequence, variation_pct=10.0, *,
                      evaluate_many=None):
    """Vary each of ``names`` by +-``variation_pct`` % of its base value, one at a time.

    Args:
        fn: ``fn(params_dict) -> dict of responses`` (or a number); unused when
            ``evaluate_many`` is given.
        base_params: every parameter's base value (only ``names`` are varied).
        names: the parameters to vary; each must be in ``base_params`` and nonzero.
        variation_pct: the variation in percent (0 < pct < 100).
        evaluate_many: optional batch evaluator (e.g. :func:`study_runner`).

    Returns:
        A list of :class:`Variation`, in the order of ``names``.
    """
    if not (0 < variation_pct < 100):
        raise InputError(f"--variation-pct: expected 0 < pct < 100, got {variation_pct!r}")
    base_params = dict(base_params)
    for n in names:
        if n not in base_params:
            raise InputError(f"parameter {n!r}: not among the base parameters")
        if not math.isfinite(float(base_params[n])) or float(base_params[n]) == 0.0:
            raise InputError(f"parameter {n!r}: base value {base_params[n]!r} cannot be varied "
                             "by a percentage")
    evaluate_many = evaluate_many or _serial_map(fn)
    f = variation_pct / 100.0
    batch = [base_params]
    for n in names:
        v = float(base_params[n])
        batch += [{**base_params, n: v * (1 - f)}, {**base_params, n: v * (1 + f)}]
    results = [_as_dict(r) for r in evaluate_many(batch)]
    base = results[0]
    out = []
    for i, n in enumerate(names):
        v = float(base_params[n])
        out.append(Variation(n, float(variation_pct), v, v * (1 - f), v * (1 + f), base,
                             results[1 + 2 * i], results[2 + 2 * i]))
    return out


def central_difference_gradient(fn, base_params: Mapping, names: Sequence, *, rel_step=1e-4,
                                abs_step=None, evaluate_many=None):
    """d response / d parameter by central differences, for every response and parameter.

    The step for parameter p is ``rel_step * |p|`` (or ``abs_step`` when given or p == 0).

    Returns:
        ``{response: {name: derivative}}`` in response units per parameter unit.
    """
    base_params = dict(base_params)
    evaluate_many = evaluate_many or _serial_map(fn)
    steps, batch = {}, []
    for n in names:
        v = float(base_params[n])
        h = abs_step if (abs_step is not None or v == 0) else rel_step * abs(v)
        if h is None or not h > 0:
            raise InputError(f"parameter {n!r}: zero base value needs abs_step > 0")
        steps[n] = h
        batch += [{**base_params, n: v + h}, {**base_params, n: v - h}]
    results = [_as_dict(r) for r in evaluate_many(batch)]
    grad = {}
    for i, n in enumerate(names):
        plus, minus = results[2 * i], results[2 * i + 1]
        for key in plus:
            grad.setdefault(key, {})[n] = (plus[key] - minus[key]) / (2 * steps[n])
    return grad


def rank(variations: Sequence, response: str):
    """Ranking table of ``variations`` by their effect on ``response``, largest first.

    Each row: ``name``, ``base_value``, ``low_change``, ``high_change`` (response units),
    ``low_change_pct``, ``high_change_pct``, ``swing`` (max |change|, response units),
    ``elasticity``.
    """
    rows = []
    for v in variations:
        if response not in v.base:
            raise InputError(f"response {response!r}: not among {sorted(v.base)}")
        lo, hi = v.change(response)
        lo_pct, hi_pct = v.change_pct(response)
        rows.append({"name": v.name, "base_value": v.base_value, "low_change": lo,
                     "high_change": hi, "low_change_pct": lo_pct, "high_change_pct": hi_pct,
                     "swing": max(abs(lo), abs(hi)), "elasticity": v.elasticity(response)})
    rows.sort(key=lambda r: -r["swing"])
    return rows


def tornado_plot(rows: Sequence, path, *, response_label, pct=None, base_response=None):
    """Horizontal tornado chart of :func:`rank` rows (largest on top); returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(rows)
    fig, ax = plt.subplots(figsize=(7.0, 0.45 * len(rows) + 1.4))
    y = np.arange(len(rows))[::-1]
    lows = [r["low_change"] for r in rows]
    highs = [r["high_change"] for r in rows]
    minus = f"-{pct:g} %" if pct is not None else "low"
    plus = f"+{pct:g} %" if pct is not None else "high"
    ax.barh(y, lows, color="tab:blue", label=f"parameter {minus}")
    ax.barh(y, highs, color="tab:orange", label=f"parameter {plus}")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_yticks(y, [r["name"] for r in rows])
    label = f"change of {response_label}"
    if base_response is not None:
        label += f" (base {base_response:.4g})"
    ax.set_xlabel(label)
    ax.legend(loc="lower right", fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------------------
# Global, variance based (Sobol' indices)


def saltelli_sample(bounds: Mapping, n: int, *, seed=0):
    """Saltelli's design for Sobol' indices over independent uniform ranges.

    Args:
        bounds: ``{name: (low, high)}``.
        n: base sample size (a power of two keeps the Sobol' sequence balanced).
        seed: scrambling seed (results are reproducible).

    Returns:
        ``(names, X)``: ``X`` has ``n * (d + 2)`` rows: A (n rows), B (n rows), then AB_i
        for i = 1..d (A with column i from B), columns in the order of ``names``.
    """
    from scipy.stats import qmc

    names = list(bounds)
    d = len(names)
    if d == 0 or n < 2:
        raise InputError("sobol: need at least one parameter range and n >= 2")
    lo = np.array([float(bounds[k][0]) for k in names])
    hi = np.array([float(bounds[k][1]) for k in names])
    if not np.all(hi > lo):
        bad = names[int(np.argmin(hi - lo))]
        raise InputError(f"range of {bad!r}: expected low < high")
    u = qmc.Sobol(2 * d, scramble=True, seed=seed).random(n)
    a = lo + (hi - lo) * u[:, :d]
    b = lo + (hi - lo) * u[:, d:]
    blocks = [a, b]
    for i in range(d):
        abi = a.copy()
        abi[:, i] = b[:, i]
        blocks.append(abi)
    return names, np.vstack(blocks)


def sobol_indices(y, n: int, d: int, *, n_bootstrap=200, seed=0):
    """First-order (Saltelli 2010) and total (Jansen 1999) Sobol' indices from ``y``.

    ``y`` holds the model outputs on :func:`saltelli_sample`'s rows (length n (d + 2)).

    Returns:
        ``{"S1": array(d), "ST": array(d), "S1_ci": array(d), "ST_ci": array(d),
        "variance": float}``; the ``_ci`` entries are bootstrap 95 % half-widths.
    """
    y = np.asarray(y, dtype=float)
    if y.shape != (n * (d + 2),):
        raise InputError(f"sobol: expected {n * (d + 2)} outputs, got {y.shape}")
    if not np.all(np.isfinite(y)):
        raise SimulationError("sobol: non-finite model outputs")
    fa, fb = y[:n], y[n:2 * n]
    fab = y[2 * n:].reshape(d, n)

    def estimate(idx):
        a, b, ab = fa[idx], fb[idx], fab[:, idx]
        var = np.var(np.concatenate([a, b]))
        s1 = np.mean(b * (ab - a), axis=1) / var
        st = 0.5 * np.mean((a - ab) ** 2, axis=1) / var
        return s1, st, var

    s1, st, var = estimate(np.arange(n))
    rng = np.random.default_rng(seed)
    boot = [estimate(rng.integers(0, n, n)) for _ in range(n_bootstrap)]
    s1_ci = 1.96 * np.std([bt[0] for bt in boot], axis=0) if boot else np.full(d, np.nan)
    st_ci = 1.96 * np.std([bt[1] for bt in boot], axis=0) if boot else np.full(d, np.nan)
    return {"S1": s1, "ST": st, "S1_ci": s1_ci, "ST_ci": st_ci, "variance": float(var)}


def sobol_study(fn: Callable, bounds: Mapping, n: int, *, base_params=None, response=None,
                seed=0, evaluate_many=None, n_bootstrap=200):
    """Sobol' indices of ``response`` of ``fn(params)`` over uniform ``bounds``.

    ``base_params`` supplies the parameters that are not varied. Returns a dict with
    ``names`` and, per name, ``S1``, ``ST`` and their 95 % half-widths.
    """
    names, x = saltelli_sample(bounds, n, seed=seed)
    base = dict(base_params or {})
    batch = [{**base, **dict(zip(names, row.tolist(), strict=True))} for row in x]
    evaluate_many = evaluate_many or _serial_map(fn)
    results = [_as_dict(r) for r in evaluate_many(batch)]
    key = response or next(iter(results[0]))
    idx = sobol_indices([r[key] for r in results], n, len(names), seed=seed,
                        n_bootstrap=n_bootstrap)
    return {"response": key, "n": n, "n_evaluations": len(batch), "variance": idx["variance"],
            "indices": {nm: {"S1": float(idx["S1"][i]), "ST": float(idx["ST"][i]),
                             "S1_ci": float(idx["S1_ci"][i]), "ST_ci": float(idx["ST_ci"][i])}
                        for i, nm in enumerate(names)}}


# --------------------------------------------------------------------------------------
# Running the evaluations as a study


def study_runner(case_function, *, name="sensitivity", executor=None, store=None,
                 fixed=None, resume=False, progress=None, timeout_s=None):
    """An ``evaluate_many`` that runs each parameter dict as a case of a study.

    The case function is called ``fn(params=<dict>, **fixed)`` (parameter names are dotted
    vehicle-file names, so they travel as one dict). A failed case raises
    :class:`SimulationError` naming it.
    """
    from nibble_drake.analysis.studies.sweep import Case, Study, run_study

    def evaluate_many(batch):
        cases = []
        for p in batch:
            case = Case.of({"params_json": _canonical(p)})
            if case not in cases:
                cases.append(case)
        study = Study(name, "nibble_drake.analysis.studies.sensitivity:_call_with_params",
                      cases, fixed={"case_function": case_function, "fixed": dict(fixed or {})})
        outcome = run_study(study, executor, store, resume=resume, progress=progress,
                            timeout_s=timeout_s)
        if outcome.failed:
            bad = outcome.failed[0]
            raise SimulationError(f"{len(outcome.failed)} evaluation(s) failed, first "
                                  f"{bad['params']}: {bad['error']}")
        by_id = {r["id"]: r["result"] for r in outcome.records}
        return [by_id[Case.of({"params_json": _canonical(p)}).id] for p in batch]

    return evaluate_many


def _canonical(params):
    from nibble_drake.analysis.studies.sweep import canonical_json

    return canonical_json({k: float(v) for k, v in params.items()})


def _call_with_params(*, params_json, case_function, fixed):
    import json

    from nibble_drake.analysis.studies.sweep import import_function

    return import_function(case_function)(params=json.loads(params_json), **fixed)


# --------------------------------------------------------------------------------------
# Speed-sweep responses (the vehicle-file parameters: the vehicle adapter,
# :mod:`~nibble_drake.analysis.studies.vehicle_sensitivity`)


def speed_sweep_metrics(speeds_mph, values, *, frequencies_hz=None):
    """Peak, critical speed and resonance frequency of a speed-sweep response.

    The maximum of ``values`` on the grid is refined by the parabola through it and its
    two neighbours (an interior maximum), so the metrics vary smoothly with parameters
    and finite differences of them are meaningful. ``frequencies_hz`` (the excitation
    frequency at each speed, e.g. the wheel frequency) gives the resonance frequency by
    linear interpolation at the critical speed.

    Returns ``{"peak", "critical_speed_mph", "resonance_frequency_hz", "on_edge"}``;
    ``on_edge`` is True when the maximum is at an end of the grid (not refined).
    """
    s = np.asarray(speeds_mph, dtype=float)
    v = np.asarray(values, dtype=float)
    if s.shape != v.shape or s.size < 1:
        raise InputError("speed sweep: speeds and values must have the same nonzero length")
    if not np.all(np.isfinite(v)):
        raise SimulationError("speed sweep: non-finite response values")
    if s.size > 1 and not np.all(np.diff(s) > 0):
        raise InputError("speed sweep: speeds must increase")
    i = int(np.argmax(v))
    on_edge = i == 0 or i == s.size - 1
    peak, crit = float(v[i]), float(s[i])
    if not on_edge:
        x0, x1, x2 = s[i - 1:i + 2]
        y0, y1, y2 = v[i - 1:i + 2]
        # Vertex of the parabola through the three points (nonuniform spacing allowed).
        d0, d2 = (y1 - y0) / (x1 - x0), (y2 - y1) / (x2 - x1)
        curv = (d2 - d0) / (x2 - x0)  # half the second derivative
        if curv < 0:
            crit = float((x0 + x1) / 2 - d0 / (2 * curv))
            crit = min(max(crit, float(x0)), float(x2))
            peak = float(y0 + d0 * (crit - x0) + curv * (crit - x0) * (crit - x1))
    freq = None
    if frequencies_hz is not None:
        f = np.asarray(frequencies_hz, dtype=float)
        freq = float(np.interp(crit, s, f))
    return {"peak": peak, "critical_speed_mph": crit, "resonance_frequency_hz": freq,
            "on_edge": bool(on_edge)}
