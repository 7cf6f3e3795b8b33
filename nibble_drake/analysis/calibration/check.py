"""Blind check of the calibration (``nibble-drake calibrate-check``, issue 26).

Each case is a **truth vehicle**: the published F-150 with 1-3 prior parameters changed
(drawn inside their plausible ranges, never revealed to the fit). Its facts are the
thesis's quantitative facts (same kinds, conditions and uncertainties) with the values
the truth vehicle gives on the fast paths (noise-free: the check is of the method, not of
the data). ``calibrate`` then runs as the command does (screen, fit of the six best), and
the case is scored against the truth:

- **identifiable** case: every changed parameter's identifiability score is >=
  ``IDENTIFIABLE`` (0.7) in the oracle, the SVD of the facts' *local* Jacobian at the
  truth over *every* prior parameter (forward differences of ``ORACLE_STEP`` in the fit
  coordinate, in prior-sigma units: the fit's own ``identifiability``, computed with
  the truth known and nothing left out);
- **recovered** (identifiable cases): the fit is valid and every changed parameter is
  among the fit's changed parameters within ``TOLERANCE`` (10 %) of the truth (scale
  parameters: the factor; absolute ones: 10 % of the range);
- **unidentifiable reported** (the other cases): every changed parameter the oracle
  calls unidentifiable is absent from the report's ``identifiable_overall`` (the fit's
  identifiable parameters that the screen's all-parameter identifiability confirms):
  the report never claims to have identified what the facts cannot tell apart.

Cases alternate so that both kinds occur in a short run: even cases are drawn among the
parameters whose identifiability score among all screened parameters on the published
vehicle is at least ``POOL_SCORE`` and redrawn (up to ``REDRAWS`` times) until the oracle
calls every changed parameter identifiable (the oracle, never the fit, decides; the last
draw is kept either way); odd cases are drawn once among all prior parameters.
"""

import dataclasses as dc
import math
import time

import numpy as np

from nibble_drake.analysis.calibration.fit import (
    calibrate,
    fast_path_evaluator,
    screen_parameters,
)
from nibble_drake.analysis.calibration.identify import (
    IDENTIFIABLE,
    Coordinate,
    all_parameter_jacobian,
    identifiability,
    screen_identifiability,
)

TOLERANCE = 0.10
"""Recovered: within 10 % of the truth (the factor; absolute parameters: of the range)."""
ORACLE_STEP = 0.05
"""Forward-difference step of the oracle's Jacobian, in the fit coordinate (5 % in scale:
above the critical speed's 1 mph-grid slope jumps, docs/calibration.md)."""
MIN_CHANGE = 0.1
"""A drawn change is at least this in the fit coordinate (10 % in scale, 10 % of an
absolute range), or half the range's larger side where that is narrower."""
POOL_SCORE = 0.3
"""Even cases' pool: parameters with at least this score among all screened ones on the
published vehicle."""
REDRAWS = 6
"""Even cases: draws until the oracle calls every changed parameter identifiable."""
INSIDE = 0.9
"""Draws stay within this fraction of the range's sides (never on a bound)."""


def quantitative_facts(facts):
    """The facts the fit fits (not qualitative, not held out), in file order."""
    return [f for f in facts if not f.is_qualitative and not f.holdout]


def draw_setting(prior, rng):
    """A setting of ``prior`` inside its plausible range, away from the published value
    by at least :data:`MIN_CHANGE` (module docstring)."""
    c = Coordinate(prior)
    lo, hi = INSIDE * c.lower, INSIDE * c.upper
    least = min(MIN_CHANGE, 0.5 * max(-lo, hi))
    for _ in range(1000):
        x = rng.uniform(lo, hi)
        if abs(x) >= least:
            return c.setting(x)
    raise ValueError(f"{prior.name}: no setting at least {least:g} from the published")


def draw_case(priors, rng, pool):
    """``{name: setting}`` of 1-3 parameters drawn from ``pool`` (names)."""
    n = int(rng.integers(1, 4))
    names = list(rng.choice(sorted(pool), size=min(n, len(pool)), replace=False))
    return {str(name): draw_setting(priors[name], rng) for name in names}


def synthetic_facts(fitted, values):
    """The facts with the truth's values in place of the stated ones."""
    return [dc.replace(f, value=float(v)) for f, v in zip(fitted, values, strict=True)]


def oracle_identifiability(vehicle, priors, facts, settings, evaluator):
    """Identifiability at the truth (``settings`` over ``vehicle``) over every prior
    parameter: the facts' local Jacobian in sigma units per unit coordinate, forward
    differences of :data:`ORACLE_STEP`."""
    jac, coords, x = all_parameter_jacobian(vehicle, priors, facts, settings, evaluator,
                                            step=ORACLE_STEP)
    out = identifiability(jac, coords, x)
    out["map"] = linearised_map(jac, coords, x)
    return out


def linearised_map(jac, coords, x_truth):
    """The fit's target if the facts were linear about the truth: the bounded minimum of
    ``|J (x - x_truth)|^2 + sum (x_j / sigma_j)^2`` over every prior parameter (``J`` the
    facts' Jacobian at the truth, sigma units per unit coordinate; ``sigma_j`` the prior
    sigma on the truth's side). Noise-free facts and a prior put the best fit there, not
    at the truth: the prior pulls each weakly constrained combination back toward the
    published vehicle. ``{name: setting}``; information beside the score (why a case is
    missed), never used to classify it."""
    from scipy.optimize import lsq_linear

    jac = np.asarray(jac, dtype=float)
    sig = np.array([c.sigma(v) for c, v in zip(coords, x_truth, strict=True)])
    a = np.vstack([jac, np.diag(1.0 / sig)])
    b = np.concatenate([jac @ x_truth, np.zeros(len(coords))])
    lo = np.array([c.lower for c in coords])
    hi = np.array([c.upper for c in coords])
    sol = lsq_linear(a, b, bounds=(lo, hi))
    return {c.prior.name: c.setting(v) for c, v in zip(coords, sol.x, strict=True)}


def recovered_within(prior, truth, fitted):
    """Whether a fitted setting is within :data:`TOLERANCE` of the truth."""
    if fitted is None:
        return False
    if prior.kind == "scale":
        return abs(fitted / truth - 1.0) <= TOLERANCE
    return abs(fitted - truth) <= TOLERANCE * (prior.high - prior.low)


def score_case(priors, settings, oracle, result):
    """The case's verdict (module docstring) from the truth, the oracle and the fit."""
    fitted = result.get("settings", {})
    claimed = set(result["identifiability"]["identifiable_overall"])
    params = []
    for name, truth in settings.items():
        ok = oracle["scores"][name] >= IDENTIFIABLE
        at_map = oracle.get("map", {}).get(name)
        params.append({"name": name, "truth": truth, "fitted": fitted.get(name),
                       "oracle_score": oracle["scores"][name], "identifiable": ok,
                       "linearised_map": at_map,
                       "map_within_tolerance": (None if at_map is None else
                                                recovered_within(priors[name], truth,
                                                                 at_map)),
                       "recovered": recovered_within(priors[name], truth, fitted.get(name)),
                       "claimed_identifiable": name in claimed})
    identifiable = all(p["identifiable"] for p in params)
    out = {"identifiable": identifiable, "parameters": params,
           "map_recoverable": all(bool(p["map_within_tolerance"]) for p in params),
           "valid": bool(result["valid"]), "status": result["status"],
           "facts_met": bool(result["facts_met"]),
           "facts_chi2_after": result["cost"]["facts_chi2_after"],
           "named": sorted(fitted), "claimed_identifiable": sorted(claimed),
           "false_named": sorted(n for n, s in fitted.items() if n not in settings
                                 and not recovered_within(priors[n], priors[n].nominal, s))}
    if identifiable:
        out["recovered"] = bool(result["valid"]) and all(p["recovered"] for p in params)
    else:
        out["unidentifiable_reported"] = all(not p["claimed_identifiable"] for p in params
                                             if not p["identifiable"])
    return out


def published_pool(facts, priors, vehicle, evaluator, progress=None):
    """The even cases' pool: the parameters scoring at least :data:`POOL_SCORE` in the
    screen's all-parameter identifiability on the published vehicle."""
    fitted = quantitative_facts(facts)
    screen = screen_parameters(fitted, priors, vehicle, list(priors), evaluator=evaluator,
                               progress=progress)
    scores = screen_identifiability(screen, fitted, priors)["scores"]
    pool = [n for n, v in sorted(scores.items(), key=lambda kv: -kv[1]) if v >= POOL_SCORE]
    return pool or [max(scores, key=scores.get)]


def check_case(settings, *, facts, priors, vehicle, evaluator, oracle=None,
               calibrate_options=None):
    """Calibrate blind on the facts of the truth ``settings`` and score the result."""
    from nibble_drake.analysis.calibration.priors import vehicle_at

    fitted = quantitative_facts(facts)
    values = evaluator(vehicle_at(vehicle, priors, settings), fitted)
    if any(v is None or not math.isfinite(v) for v in values):
        return {"skipped": "the truth vehicle's facts could not all be evaluated"}
    synth = synthetic_facts(fitted, values)
    if oracle is None:
        oracle = oracle_identifiability(vehicle, priors, fitted, settings, evaluator)
    result = calibrate(synth, priors, vehicle, screen=True, evaluator=evaluator,
                       **(calibrate_options or {}))
    out = score_case(priors, settings, oracle, result)
    out["oracle_singular_values"] = oracle["singular_values"][:len(fitted)]
    return out


def run_case(index, seed, pool, *, facts, priors, vehicle, evaluator=None, progress=None):
    """Case ``index`` of the check: drawn from ``pool`` (even cases) or every prior
    parameter (odd), then :func:`check_case`."""
    start = time.perf_counter()
    evaluator = fast_path_evaluator() if evaluator is None else evaluator
    rng = np.random.default_rng([int(seed), int(index)])
    fitted = quantitative_facts(facts)
    even = index % 2 == 0
    draws = 0
    while True:
        draws += 1
        settings = draw_case(priors, rng, pool if even else priors.names())
        oracle = oracle_identifiability(vehicle, priors, fitted, settings, evaluator)
        if (not even or draws >= REDRAWS
                or all(oracle["scores"][n] >= IDENTIFIABLE for n in settings)):
            break
    case = {"case": index, "truth": settings, "draws": draws,
            "pool": "partly identifiable" if even else "all"}
    case.update(check_case(settings, facts=facts, priors=priors, vehicle=vehicle,
                           evaluator=evaluator, oracle=oracle))
    case["seconds"] = time.perf_counter() - start
    if progress is not None and "skipped" not in case:
        verdict = ("recovered" if case.get("recovered") else "not recovered") \
            if case["identifiable"] else ("reported" if case["unidentifiable_reported"]
                                          else "NOT reported")
        progress(f"calibrate-check: case {index}: {', '.join(settings)}: "
                 f"{'identifiable' if case['identifiable'] else 'unidentifiable'}, "
                 f"{verdict} ({case['seconds']:.0f} s)")
    return case


def summarise(cases, seed):
    """The check's rates over its cases."""
    done = [c for c in cases if "skipped" not in c]
    ident = [c for c in done if c["identifiable"]]
    other = [c for c in done if not c["identifiable"]]

    def rate(rows, key):
        return None if not rows else sum(bool(c[key]) for c in rows) / len(rows)

    return {"cases": len(cases), "seed": seed, "skipped": len(cases) - len(done),
            "identifiable_cases": len(ident), "unidentifiable_cases": len(other),
            "recovered_rate": rate(ident, "recovered"),
            "unidentifiable_reported_rate": rate(other, "unidentifiable_reported"),
            "valid_rate": rate(done, "valid"), "facts_met_rate": rate(done, "facts_met"),
            "identifiable_map_recoverable_cases": sum(bool(c.get("map_recoverable"))
                                                      for c in ident),
            "recovered_rate_where_map_recoverable": rate(
                [c for c in ident if c.get("map_recoverable")], "recovered"),
            "tolerance": TOLERANCE, "identifiable_score": IDENTIFIABLE,
            "results": cases}


def _inputs(facts_name):
    from nibble_drake.analysis.calibration.facts import load_facts
    from nibble_drake.analysis.calibration.priors import load_priors
    from nibble_drake.vehicle import load_vehicle

    vehicle = load_vehicle()
    return load_facts(facts_name), load_priors("f150", vehicle=vehicle), vehicle


def _worker(job):
    """A process pool's case: the inputs loaded in the worker (one evaluator cache)."""
    import sys

    index, seed, pool, facts_name = job
    facts, priors, vehicle = _inputs(facts_name)

    def say(text):
        sys.stderr.write(text + "\n")
        sys.stderr.flush()

    return run_case(index, seed, pool, facts=facts, priors=priors, vehicle=vehicle,
                    progress=say)


def calibrate_check(n_cases, seed, *, facts_name="thesis", jobs=2, progress=None,
                    on_case=None):
    """``n_cases`` blind cases (module docstring) on ``jobs`` worker processes; the
    summary of :func:`summarise` with ``seconds`` and ``pool`` (the even cases').
    ``on_case(case)`` is called as each case finishes (the command writes it to --out)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    start = time.perf_counter()
    facts, priors, vehicle = _inputs(facts_name)
    if progress is not None:
        progress("calibrate-check: screening the published vehicle for the identifiable "
                 "pool")
    pool = published_pool(facts, priors, vehicle, fast_path_evaluator())
    if progress is not None:
        progress(f"calibrate-check: even cases' pool (score >= {POOL_SCORE:g} on the "
                 f"published vehicle): {', '.join(pool)}")
    jobs_list = [(k, seed, pool, facts_name) for k in range(n_cases)]
    cases = []
    if jobs <= 1:
        for j in jobs_list:
            cases.append(_worker(j))
            if on_case is not None:
                on_case(cases[-1])
    else:
        from concurrent.futures import as_completed

        # a fresh process per case: pydrake 1.51 keeps every built diagram's Python
        # systems alive (~3.5 MB per linearisation, measured; a vehicle with a relaxation
        # length is linearised at every speed of its sweep), so a worker that ran cases
        # one after another grew to 10-14 GB
        with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"),
                                 max_tasks_per_child=1) as ex:
            for fut in as_completed([ex.submit(_worker, j) for j in jobs_list]):
                cases.append(fut.result())
                if on_case is not None:
                    on_case(cases[-1])
    cases.sort(key=lambda c: c["case"])
    out = summarise(cases, seed)
    out["pool"] = pool
    out["facts"] = facts_name
    out["seconds"] = time.perf_counter() - start
    return out
