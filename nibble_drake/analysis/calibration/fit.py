"""The calibration fit: bounded scale factors of vehicle parameters fitted to measured facts
with a prior, on the fast paths of :mod:`~.evaluate` (never the time domain).

**Coordinates.** A ``scale`` prior's parameter is fitted as ``x = ln(s)`` (``s`` the factor
on the published value), bounded by ``[ln low, ln high]``; an ``absolute`` prior's as
``x = (v - published) / (high - low)`` (``v`` the SI value), bounded by the range. The
published vehicle is ``x = 0``.

**Residuals.** One per fitted fact, ``(model - value) / uncertainty`` (fact units), and one
per parameter, the prior term ``x / sigma``: the plausible range's end on each side of
the published value is :data:`PRIOR_SIGMAS` (2) prior sigmas away, so
``sigma = ln(high) / 2`` above and ``-ln(low) / 2`` below the published value (a half-normal
per side, one sided ranges take the other side's), and the same on the normalised
absolute coordinate. The range ends are hard bounds as well.

**Fit.** :func:`scipy.optimize.least_squares` (``trf``, bounded), two-point finite
differences with an absolute step of :data:`DIFF_STEP` in ``x`` (2 % in scale, 2 % of an
absolute range): the critical speed is the parabola vertex of a 1 mph grid
(evaluate.py), continuous in the parameters with slope jumps of 15-20 % where the grid
maximum switches, so a step well below the grid's 1 mph response is not meaningful.

**Intervals** (90 %): ``x +- 1.645 sqrt(C_kk)`` with the Gauss-Newton covariance
``C = (J^T J)^-1`` of all residuals (facts and prior) at the optimum, clipped to the range.

**Identifiability** (as pyEMU's ``identifiability``): the SVD of the facts' Jacobian in
units of the prior sigmas, ``J_s = J_facts diag(sigma)``; singular values >= 1 are the
combinations the facts constrain better than the prior; a parameter's score is the sum
of its squared components in those right singular vectors (0: the facts say nothing of
it, 1: wholly determined by them); identifiable when the score is >= :data:`IDENTIFIABLE`.

**Conflicts**: pairs of facts left >= 1 sigma off whose best-fit directions oppose
(cosine <= -0.5), and a leave-one-out check: for each fact the linearised bounded refit
without it (one Gauss-Newton step, :func:`scipy.optimize.lsq_linear`), which facts improve
and where the others put the left-out fact.

A parameter at a range end with the gradient pushing outward "needs to leave its
plausible range": the result is then not a valid calibration (``valid`` False).
"""

import math
import time

import numpy as np

from nibble_drake.analysis.calibration.identify import (  # noqa: F401 - re-exported
    IDENTIFIABLE,
    PRIOR_SIGMAS,
    Coordinate,
    all_parameter_jacobian,
    identifiability,
    overall_identifiable,
    screen_identifiability,
)
from nibble_drake.errors import InputError

DIFF_STEP = 0.02
"""Finite-difference step in the fit coordinates (2 % in scale)."""
Z90 = 1.6448536269514722
"""Two-sided 90 % normal quantile."""
FAILED_RESIDUAL = 100.0
"""Residual (sigma) given to a fact whose evaluation failed at a trial vehicle."""
CHANGED = 1e-3
"""|x| above which a parameter counts as changed (0.1 % in scale)."""
START_INSIDE = 0.05
"""Fraction of its range inside which a parameter published on a bound starts."""
STAGES = (2,)
"""Warm start of a screened fit: the screen's first ``k`` parameters are fitted alone
(the others at their start) for each ``k`` here, then all from there. From the published
vehicle a 6-parameter fit can stall where the two that carry the misfit have not moved
yet (calibrate-check: a soft friction element truth, chi^2 5021 -> 197 with six, 0.01 with
its two)."""
MAX_NFEV = 40
"""Default budget of least_squares iterations' function evaluations (the Jacobians'
evaluations come on top)."""

# The issue 26 acceptance tolerances, in the fact's unit (others: 2 sigma).
ACCEPTANCE = {("critical_speed", "speed", "mph"): 1.5,
              ("critical_speed", "frequency", "Hz"): 0.4,
              ("rig_resonance", None, "Hz"): 0.3}


# ------------------------------------------------------------------ evaluators
def fast_path_evaluator(*, model="axle", friction=None):
    """The default evaluator: ``evaluator(vehicle, facts) -> [model value or None]`` in
    each fact's unit, on the fast paths (evaluate.py) with one shared EvaluationCache."""
    from nibble_drake.analysis.calibration.evaluate import EvaluationCache, evaluate_facts

    cache = EvaluationCache()

    def evaluator(vehicle, facts):
        rows = evaluate_facts(vehicle, facts, cache=cache, model=model, friction=friction)
        return [r["model"] for r in rows]

    evaluator.cache = cache
    return evaluator


class _Problem:
    """The residual function of a fit, memoised on ``x``."""

    def __init__(self, facts, coords, vehicle, priors, evaluator, progress):
        self.facts, self.coords, self.vehicle, self.priors = facts, coords, vehicle, priors
        self.evaluator, self.progress = evaluator, progress
        self.memo, self.evaluations, self.failures = {}, 0, 0
        self.start = time.perf_counter()

    def vehicle_at(self, x):
        from nibble_drake.analysis.calibration.priors import vehicle_at

        return vehicle_at(self.vehicle, self.priors,
                          {c.prior.name: c.setting(v) for c, v in zip(self.coords, x,
                                                                      strict=True)})

    def model_values(self, x, facts=None):
        facts = self.facts if facts is None else facts
        return self.evaluator(self.vehicle_at(x), facts)

    def fact_residuals(self, x):
        key = tuple(round(float(v), 12) for v in x)
        if key not in self.memo:
            values = self.model_values(x)
            self.evaluations += 1
            r = []
            for f, m in zip(self.facts, values, strict=True):
                if m is None or not math.isfinite(m):
                    self.failures += 1
                    r.append(FAILED_RESIDUAL)
                else:
                    r.append((m - f.value) / f.uncertainty)
            self.memo[key] = np.array(r, dtype=float)
            if self.progress is not None and self.evaluations % 5 == 0:
                self.progress(f"calibrate: {self.evaluations} vehicles evaluated, "
                              f"{time.perf_counter() - self.start:.0f} s, facts' chi^2 "
                              f"{float(self.memo[key] @ self.memo[key]):.3g}")
        return self.memo[key]

    def prior_residuals(self, x):
        return np.array([v / c.sigma(v) for c, v in zip(self.coords, x, strict=True)])

    def __call__(self, x):
        return np.concatenate([self.fact_residuals(x), self.prior_residuals(x)])


# ------------------------------------------------------------------ the fit
def _split(facts, hold_out):
    """(fitted facts, held-out facts) of a FactSet with extra hold-out names."""
    names = [f.name for f in facts]
    for n in hold_out:
        if n not in names:
            raise InputError(f"--hold-out {n}: no such fact (facts: {', '.join(names)})")
    fitted = [f for f in facts if not f.is_qualitative and not f.holdout
              and f.name not in hold_out]
    held = [f for f in facts if f not in fitted]
    if not fitted:
        raise InputError("no fact left to fit (every fact is qualitative or held out)")
    return fitted, held


def _chosen(priors, params):
    if params is None:
        return list(priors)
    out = []
    for n in params:
        p = priors[n]  # InputError naming the prior set and the closest name
        if p not in out:
            out.append(p)
    if not out:
        raise InputError("--params: expected at least one parameter")
    return out


def calibrate(facts, priors, vehicle, *, params=None, hold_out=(), progress=None,
              evaluator=None, screen=False, screen_top=6, max_nfev=MAX_NFEV, start=None):
    """Fit the chosen parameters of ``vehicle`` to ``facts`` with ``priors``.

    Args:
        facts: a FactSet (or list of Fact); quantitative facts not held out are fitted.
        priors: a PriorSet; ``params`` (names) chooses among them (default: all).
        hold_out: more fact names to predict instead of fit.
        progress: ``progress(text)`` for progress lines (stderr), or None.
        evaluator: ``evaluator(vehicle, facts) -> [value in the fact's unit or None]``
            (default :func:`fast_path_evaluator`; tests inject a cheap stand-in).
        screen: first rank every parameter (of ``params``, default all) by a one-at-a-time
            evaluation at both ends of its range and fit the ``screen_top`` that reduce
            the facts' chi^2 most (:func:`screen_parameters`).
        max_nfev: least_squares' budget of function evaluations.
        start: ``{name: setting}`` to start the fitted parameters from (a warm refit;
            default the published values).

    Returns:
        dict: ``valid``, ``status``, ``parameters`` (every fitted one: scale, SI value,
        90 % interval, at_bound, identifiability), ``changed_parameters`` (the moved
        ones), ``facts`` (before/after), ``held_out``, ``identifiability``, ``conflicts``,
        ``bound_flags``, ``screen``, ``facts_met`` and the cost (module docstring).
    """
    from scipy.optimize import least_squares

    warm, start = start, time.perf_counter()
    evaluator = fast_path_evaluator() if evaluator is None else evaluator
    fitted, held = _split(facts, tuple(hold_out))
    chosen = _chosen(priors, params)
    screen_out = None
    if screen:
        screen_out = screen_parameters(fitted, priors, vehicle, chosen, evaluator=evaluator,
                                       top=screen_top, progress=progress)
        chosen = [priors[n] for n in screen_out["selected"]]
        if not chosen:
            raise InputError("--screen: no parameter moves the fitted facts within its "
                             "plausible range")
    coords = [Coordinate(p) for p in chosen]
    prob = _Problem(fitted, coords, vehicle, priors, evaluator, progress)
    x0 = np.zeros(len(coords))
    lb = np.array([c.lower for c in coords])
    ub = np.array([c.upper for c in coords])
    # least_squares needs a strictly feasible start: a published value on a bound (the
    # tire's relaxation length and aligning stiffness, 0) starts START_INSIDE of its range
    # inside (relaxation 0+ is not relaxation 0: the lag state's switch, docs).
    on_bound = (x0 <= lb) | (x0 >= ub)
    x0 = np.where(x0 <= lb, lb + START_INSIDE * (ub - lb), x0)
    x0 = np.where(x0 >= ub, ub - START_INSIDE * (ub - lb), x0)
    if warm:
        margin = 1e-6 * (ub - lb)
        x0 = np.clip([c.coordinate(warm[c.prior.name]) if c.prior.name in warm else x0[i]
                      for i, c in enumerate(coords)], lb + margin, ub - margin)
    if progress is not None:
        progress(f"calibrate: fitting {len(coords)} parameters to {len(fitted)} facts"
                 + (f" ({int(on_bound.sum())} started {START_INSIDE:.0%} inside a bound)"
                    if on_bound.any() else ""))
    r0 = prob(np.zeros(len(coords)))  # the published vehicle itself
    start_from = "published"
    if screen_out is not None and screen_out.get("linear_start"):
        # the screen's linear solution as the start when it is better than the published
        margin = START_INSIDE * (ub - lb)
        xl = np.array([screen_out["linear_start"].get(c.prior.name, x0[i])
                       for i, c in enumerate(coords)])
        xl = np.clip(xl, lb + margin, ub - margin)
        xl = np.where(on_bound & (np.abs(xl - x0) < margin), x0, xl)
        ra, rb = prob(x0), prob(xl)
        if float(rb @ rb) < float(ra @ ra):
            x0, start_from = xl, "screen's linear solution"
    stages = []
    for k in (STAGES if screen else ()):
        if k >= len(coords):
            break

        base = x0.copy()

        def sub(z, k=k, base=base):
            full = base.copy()
            full[:k] = z
            return prob(full)

        rk = least_squares(sub, x0[:k], bounds=(lb[:k], ub[:k]), method="trf",
                           jac="2-point", diff_step=DIFF_STEP, x_scale=1.0, xtol=1e-4,
                           ftol=1e-4, gtol=1e-6, max_nfev=max_nfev)
        margin = 1e-6 * (ub[:k] - lb[:k])
        x0[:k] = np.clip(rk.x, lb[:k] + margin, ub[:k] - margin)
        fk = prob(x0)[:len(fitted)]
        stages.append({"parameters": [c.prior.name for c in coords[:k]],
                       "facts_chi2": float(fk @ fk), "nfev": int(rk.nfev)})
        if progress is not None:
            progress(f"calibrate: stage of {k}: facts' chi^2 {float(fk @ fk):.3g}")
    res = least_squares(prob, x0, bounds=(lb, ub), method="trf", jac="2-point",
                        diff_step=DIFF_STEP, x_scale=1.0, xtol=1e-4, ftol=1e-4,
                        gtol=1e-6, max_nfev=max_nfev)
    x = res.x
    r = prob(x)
    jac = np.asarray(res.jac, dtype=float)
    nf = len(fitted)
    out = {"parameters_fitted": [c.prior.name for c in coords], "screen": screen_out,
           "stages": stages, "start": start_from,
           "optimizer": {"status": int(res.status), "message": str(res.message),
                         "nfev": int(res.nfev), "njev": int(res.njev or 0),
                         "success": bool(res.success)},
           "cost": {"facts_chi2_before": float(r0[:nf] @ r0[:nf]),
                    "facts_chi2_after": float(r[:nf] @ r[:nf]),
                    "prior_chi2_after": float(r[nf:] @ r[nf:])}}
    params_out, flags = _parameters(coords, x, jac, r, lb, ub)
    out["parameters"] = params_out
    out["changed_parameters"] = [p for p in params_out if p["changed"]]
    out["bound_flags"] = flags
    ident = identifiability(jac[:nf], coords, x)
    for p in params_out:
        p["identifiability"] = ident["scores"][p["name"]]
    if screen_out is not None:
        ident["screen"] = screen_identifiability(screen_out, fitted, priors)
        settings = {c.prior.name: c.setting(v) for c, v in zip(coords, x, strict=True)}
        jac_all, coords_all, x_all = all_parameter_jacobian(
            vehicle, priors, fitted, settings, evaluator, step=DIFF_STEP)
        prob.evaluations += len(coords_all) + 1
        ident["at_solution"] = identifiability(jac_all, coords_all, x_all)
    ident["identifiable_overall"] = overall_identifiable(ident)
    out["identifiability"] = ident
    out["conflicts"] = conflicts(fitted, r, jac, x, lb, ub)
    # every fact before and after (the fitted from the fit, the held-out evaluated)
    out["facts"] = [_fact_row(f, prob_value(f, r0[i]), prob_value(f, r[i]))
                    for i, f in enumerate(fitted)]
    if held:
        before = evaluator(vehicle, held)
        after = prob.model_values(x, held)
        out["held_out"] = [_fact_row(f, b, a) for f, b, a in zip(held, before, after,
                                                                 strict=True)]
    else:
        out["held_out"] = []
    out["facts_met"] = all(row["after"]["met"] for row in out["facts"])
    out["valid"] = not flags and bool(res.success or res.status == 0)
    if flags:
        out["status"] = "needs_to_leave_plausible_range"
        out["note"] = ("not a valid calibration: " + "; ".join(
            f"{f['name']} is at the {f['bound']} end of its plausible range and the facts "
            "push it further" for f in flags))
    elif not res.success:
        out["status"] = "not_converged"
        out["note"] = f"the optimiser stopped before converging ({res.message})"
    else:
        out["status"] = "calibrated"
        out["note"] = ("every fitted fact met" if out["facts_met"] else
                       "fitted inside the plausible ranges, but facts are missed: "
                       + ", ".join(row["name"] for row in out["facts"]
                                   if not row["after"]["met"]))
    out["evaluations"] = prob.evaluations
    out["failed_evaluations"] = prob.failures
    out["seconds"] = time.perf_counter() - start
    out["settings"] = {p["name"]: p["setting"] for p in out["changed_parameters"]}
    out["priors"] = {c.prior.name: c.prior.to_dict() for c in coords}
    out["prior_sigmas_at_range_end"] = PRIOR_SIGMAS
    return out


def prob_value(fact, residual):
    """The model value in the fact's unit from a residual (None for a failed one)."""
    if residual == FAILED_RESIDUAL:
        return None
    return fact.value + residual * fact.uncertainty


def _tolerance(fact):
    key = (fact.kind, fact.quantity if fact.kind == "critical_speed" else None, fact.unit)
    if key in ACCEPTANCE:
        return ACCEPTANCE[key]
    return PRIOR_SIGMAS * fact.uncertainty if fact.uncertainty is not None else None


def _fact_row(fact, before, after):
    def one(m):
        if fact.is_qualitative:
            agrees = fact.agrees(m)
            return {"model": m, "agrees": agrees, "met": bool(agrees)}
        if m is None:
            return {"model": None, "residual": None, "met": False}
        return {"model": float(m), "residual": float(fact.residual(m)),
                "met": bool(abs(m - fact.value) <= _tolerance(fact))}

    return {"name": fact.name, "kind": fact.kind, "unit": fact.unit, "status": fact.status,
            "value": fact.value, "uncertainty": fact.uncertainty, "expect": fact.expect,
            "threshold": fact.threshold,
            "tolerance": None if fact.is_qualitative else _tolerance(fact),
            "before": one(before), "after": one(after)}


def _parameters(coords, x, jac, r, lb, ub):
    """Per parameter: setting, scale, SI value, 90 % interval, bound flag."""
    cov = np.linalg.pinv(jac.T @ jac)
    grad = jac.T @ r
    out, flags = [], []
    for k, c in enumerate(coords):
        p = c.prior
        sd = float(math.sqrt(max(cov[k, k], 0.0)))
        lo = max(x[k] - Z90 * sd, lb[k])
        hi = min(x[k] + Z90 * sd, ub[k])
        tol = 1e-3 * (ub[k] - lb[k])
        bound = None
        if x[k] - lb[k] <= tol and grad[k] > 1e-6:
            bound = "low"
        elif ub[k] - x[k] <= tol and grad[k] < -1e-6:
            bound = "high"
        row = {"name": p.name, "kind": p.kind, "class": p.uncertainty_class,
               "published_si": p.published, "setting": c.setting(x[k]),
               "scale": c.scale(x[k]), "value_si": p.value_at(c.setting(x[k])),
               "coordinate": float(x[k]), "sd_coordinate": sd,
               "interval_90_setting": [c.setting(lo), c.setting(hi)],
               "interval_90_si": [p.value_at(c.setting(lo)), p.value_at(c.setting(hi))],
               "prior_range": [p.low, p.high], "prior_sigma": [c.sigma_down, c.sigma_up],
               "at_bound": bound, "changed": bool(abs(x[k]) > CHANGED),
               "reason": p.reason, "source": p.source}
        out.append(row)
        if bound is not None:
            flags.append({"name": p.name, "bound": bound, "range": [p.low, p.high],
                          "gradient": float(grad[k]),
                          "message": f"{p.name} needs to leave its plausible range "
                                     f"[{p.low:g}, {p.high:g}] ({bound} end)"})
    return out, flags


# ------------------------------------------------------------------ diagnostics
def conflicts(fitted, r_all, jac, x, lb, ub):
    """Facts in conflict at the optimum: opposing pairs and the linearised leave-one-out
    (module docstring). ``r_all`` / ``jac``: every residual and its Jacobian row (the
    fitted facts first, then the prior terms), at the optimum ``x`` within ``[lb, ub]``."""
    from scipy.optimize import lsq_linear

    nf = len(fitted)
    r_facts = np.asarray(r_all[:nf], dtype=float)
    jf = jac[:nf]
    pairs = []
    for i in range(nf):
        for j in range(i + 1, nf):
            if abs(r_facts[i]) < 1 or abs(r_facts[j]) < 1:
                continue
            di, dj = -r_facts[i] * jf[i], -r_facts[j] * jf[j]
            ni, nj = np.linalg.norm(di), np.linalg.norm(dj)
            if ni == 0 or nj == 0:
                continue
            cos = float(di @ dj / (ni * nj))
            if cos <= -0.5:
                pairs.append({"facts": [fitted[i].name, fitted[j].name], "cosine": cos,
                              "residuals": [float(r_facts[i]), float(r_facts[j])]})
    loo = []
    for i in range(nf):
        keep = [k for k in range(len(r_all)) if k != i]
        sol = lsq_linear(jac[keep], -r_all[keep], bounds=(lb - x, ub - x))
        dx = sol.x
        new = r_facts + jf @ dx
        others = [j for j in range(nf) if j != i]
        before = float(np.sum(r_facts[others] ** 2))
        after = float(np.sum(new[others] ** 2))
        improved = [fitted[j].name for j in others if abs(r_facts[j]) - abs(new[j]) >= 0.5]
        loo.append({"left_out": fitted[i].name, "others_chi2_before": before,
                    "others_chi2_after": after, "improved": improved,
                    "left_out_residual_fitted": float(r_facts[i]),
                    "left_out_residual_predicted": float(new[i]),
                    "conflict": bool(before - after >= 1.0 and abs(new[i]) > PRIOR_SIGMAS)})
    names = sorted({n for p in pairs for n in p["facts"]}
                   | {row["left_out"] for row in loo if row["conflict"]})
    return {"pairs": pairs, "leave_one_out": loo, "conflicting_facts": names,
            "method": "pairs: both >= 1 sigma off and best-fit directions with cosine <= "
                      "-0.5; leave-one-out: one bounded Gauss-Newton step from the optimum "
                      "without the fact; a conflict when the others' chi^2 drops by >= 1 "
                      "and the others put the fact > 2 sigma off"}


def screen_parameters(fitted, priors, vehicle, chosen, *, evaluator, top=6, progress=None,
                      minimum=1.0, fill=4):
    """One-at-a-time screen: every chosen parameter at both ends of its range, the facts'
    change in sigma and the facts' chi^2 reduction it brings alone.

    Selected: the ``top`` parameters with the largest chi^2 reduction (>= ``minimum``), in
    that order (what each can do for the misfit alone), then, when fewer than ``fill``
    improve, the most influential others (largest rms change of the facts, sigma). The
    reduction is the better of the range end's and the best point on the segment from
    the published value to it with the facts linear in between (no more evaluations).
    """
    from nibble_drake.analysis.calibration.priors import vehicle_at

    base = np.array(evaluator(vehicle, fitted), dtype=float)
    sig = np.array([f.uncertainty for f in fitted])
    r0 = (base - np.array([f.value for f in fitted])) / sig
    chi0 = float(r0 @ r0)
    rows = []
    for n, p in enumerate(chosen):
        row = {"name": p.name, "class": p.uncertainty_class, "ends": {}}
        infl, gain = 0.0, -math.inf
        for end_name, end in (("low", p.low), ("high", p.high)):
            if end == p.nominal:
                continue
            vals = evaluator(vehicle_at(vehicle, priors, {p.name: end}), fitted)
            d = [None if v is None else float((v - b) / s)
                 for v, b, s in zip(vals, base, sig, strict=True)]
            chi = sum(FAILED_RESIDUAL ** 2 if dk is None else (r + dk) ** 2
                      for r, dk in zip(r0, d, strict=True))
            # the best point on the segment to the end, the facts linear in between: a
            # loud parameter whose truth is mid-range overshoots at the end (its chi^2
            # there is worse than the published) yet reduces the misfit inside
            t, chi_seg = 1.0, chi
            if None not in d:
                dv = np.array(d)
                if dv @ dv > 0:
                    t = float(np.clip(-(r0 @ dv) / (dv @ dv), 0.0, 1.0))
                    chi_seg = float(np.sum((r0 + t * dv) ** 2))
            row["ends"][end_name] = {"setting": end, "chi2": chi,
                                     "segment_best_fraction": t,
                                     "segment_best_chi2": chi_seg,
                                     "change_sigma": {f.name: dk for f, dk in
                                                      zip(fitted, d, strict=True)}}
            infl = max(infl, math.sqrt(sum(dk * dk for dk in d if dk is not None)))
            gain = max(gain, chi0 - min(chi, chi_seg))
        row["influence_sigma"] = infl
        row["chi2_reduction"] = gain
        rows.append(row)
        if progress is not None:
            progress(f"calibrate: screen {n + 1}/{len(chosen)} {p.name}: moves the facts "
                     f"{infl:.3g} sigma, chi^2 {-gain:+.3g} at best")
    from nibble_drake.analysis.calibration.select import forward_selection

    ranked = sorted(rows, key=lambda r: -r["chi2_reduction"])
    selected, steps, x_lin = forward_selection(ranked, r0, priors, top=top, minimum=minimum)
    start = dict(zip(selected, (float(v) for v in x_lin), strict=True))
    # then, up to ``top``, the best alone (the linear model is crude where the facts are
    # not: the thesis's UCA bushing and rolling radius add < 1 to it, 13 to the fit)
    for r in ranked:
        if len(selected) < top and r["name"] not in selected \
                and r["chi2_reduction"] >= minimum:
            selected.append(r["name"])
    for r in sorted(rows, key=lambda r: -r["influence_sigma"]):
        if len(selected) >= fill:
            break
        if r["name"] not in selected and r["influence_sigma"] >= 0.5:
            selected.append(r["name"])
    return {"rows": ranked, "selected": selected, "top": top, "chi2_before": chi0,
            "selection_steps": steps, "linear_start": start,
            "rule": f"greedy forward selection of up to {top} on the one-sided secants "
                    f"(each step's linearised chi^2 reduction >= {minimum:g}), then the "
                    f"largest reductions alone >= {minimum:g} up to {top}, filled to "
                    f"{fill} with the most influential",
            "minimum_chi2_reduction": minimum}
