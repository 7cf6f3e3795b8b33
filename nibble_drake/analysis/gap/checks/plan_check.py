"""Acceptance of the test planning (issue 18): suggested runs against random runs.

A case is a withheld truth (one library effect at a magnitude, a nuisance seed) and a few
first runs (:data:`FIRST_RUNS` road runs, 28 g on the left rim, at consecutive speeds of
the test plan, 2.5 mph apart, in a band away from the steering resonance: 55-60, 57.5-62.5,
77.5-82.5 or 80-85 mph, drawn per case: a test that covered one speed band).
Cases whose first diagnosis is already right and sure are not ambiguous and are skipped
(counted): a case is kept when the first diagnosis names the wrong effects, or when its
two best-ranked candidates' held-out gaps are within
:data:`~nibble_drake.analysis.gap.plan.suggest.CLOSE_RATIO` of each other. For each kept case,
:data:`ADDED` runs are added twice, each time synthesised from the same truth with the same
seed (the same nuisance draw; the first runs come out identical): the ``--suggest`` runs of
the first diagnosis, and runs drawn at random from the same :class:`~.plan.TestPlan`. Both
sets are diagnosed and scored against the truth (the named effects equal the truth's).
Every run logs :data:`INSTRUMENTS` only (and the wheel angles, the shaker force).

Rerun: ``benchmarks/gap_suggest.py`` (or :func:`suggestion_check`).
"""

import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from nibble_drake.analysis.gap.model.effects import EFFECTS

__all__ = ["ADDED", "FIRST_RUNS", "case_list", "run_case", "suggestion_check"]

FIRST_RUNS = 3
ADDED = 3
INSTRUMENTS = ("sw_angular_acceleration", "tie_rod_force_left")
"""The channels every run of a case logs (besides the wheel angles and the shaker force):
the minimal instrumentation of a nibble test, the steering-wheel accelerometer and one
tie-rod gauge. With all channels a 3-run diagnosis is rarely unsure (measured: 7 of 34
cases in 55-62.5 / 77.5-85 mph bands were, and the suggested and random additions then
agreed on 6 of the 7); with two channels effects that move the same channels alike are
confusable, which is what more runs must settle."""
MAGNITUDE = (0.6, 1.2)
"""Range of the truth's magnitude (x the typical visible size). Smaller effects (0.3-0.8)
sit at the level of the nuisance scatter on every run of the plan (a 3 % parameter scatter
moves the channels by 0.035-0.048 rms log ratio, as much as such an effect): there the
diagnosis's verdict follows the nuisance draw whatever runs are added (measured: docs/gap.md)."""

_STATE = {}


def case_list(n, seed):
    """``n`` candidate cases: effect (cycling through the library), magnitude, seed, first
    speeds, and the seed of the random baseline's draw."""
    from nibble_drake.analysis.gap.plan.suggest import TestPlan

    rng = np.random.default_rng(seed)
    names = list(EFFECTS)
    speeds = list(TestPlan().speeds_mph)
    out = []
    # the bands away from the steering resonance (~65-72 mph): the low and the high end
    starts = [0, 1, len(speeds) - FIRST_RUNS - 1, len(speeds) - FIRST_RUNS]
    for i in range(n):
        start = starts[int(rng.integers(0, len(starts)))]
        out.append({"effect": names[i % len(names)],
                    "magnitude": float(rng.uniform(*MAGNITUDE)),
                    "seed": int(rng.integers(0, 2**31 - 1)),
                    "speeds_mph": [float(s) for s in speeds[start:start + FIRST_RUNS]],
                    "random_seed": int(rng.integers(0, 2**31 - 1))})
    return out


def _forward(vehicle):
    from nibble_drake.analysis.gap.model.forward import ForwardModel

    key = repr(vehicle)
    if _STATE.get("key") != key:
        _STATE["key"] = key
        _STATE["forward"] = ForwardModel(vehicle)
    return _STATE["forward"]


def _right(named, truth):
    return sorted(named) == sorted(truth.split("+"))


def _ambiguous(result, truth):
    ranking = result["ranking"]
    if not _right(result["effects"], truth):
        return True
    if len(ranking) < 2:
        return False
    from nibble_drake.analysis.gap.plan.suggest import CLOSE_RATIO

    return ranking[1]["heldout_gap_after"] <= CLOSE_RATIO * ranking[0]["heldout_gap_after"]


def run_case(case, vehicle):
    """One case: the first diagnosis, and (when ambiguous) the suggested and the random
    additions diagnosed; returns the record (named effects, right or not, wall times s)."""
    from nibble_drake.analysis.gap.checks.synth import synth_runs
    from nibble_drake.analysis.gap.fit.diagnose import diagnose, diagnosis_of
    from nibble_drake.analysis.gap.io.specs import RunSpec
    from nibble_drake.analysis.gap.plan.suggest import TestPlan, suggest_runs

    forward = _forward(vehicle)
    first = [RunSpec("road", s, (("left", 28.0, 0.0),)) for s in case["speeds_mph"]]

    def runs_of(specs):
        runs, _ = synth_runs(effect=case["effect"], magnitude=case["magnitude"],
                             seed=case["seed"], runs=specs, vehicle=vehicle, forward=forward)
        for run in runs:  # the case's instrumentation only
            keep = [c for c in run.channels if c in INSTRUMENTS or c.startswith("wheel_angle")
                    or c == "shaker_force"]
            run.channels = {c: run.channels[c] for c in keep}
            run.units = {c: u for c, u in (run.units or {}).items() if c in keep}
        return runs

    t0 = time.perf_counter()
    first_diagnosis = diagnosis_of(runs_of(first), vehicle=vehicle, forward=forward,
                                   seed=case["seed"])
    res0 = first_diagnosis.result
    t_first = time.perf_counter() - t0
    rec = {**case, "first_named": res0["effects"],
           "first_right": _right(res0["effects"], case["effect"]),
           "ambiguous": _ambiguous(res0, case["effect"]), "first_wall_s": round(t_first, 2)}
    if not rec["ambiguous"]:
        return rec
    plan = TestPlan()
    t0 = time.perf_counter()
    suggested, _ = suggest_runs(first_diagnosis, ADDED, plan=plan)
    rec["suggest_wall_s"] = round(time.perf_counter() - t0, 2)
    from nibble_drake.analysis.gap.io.specs import parse_runs

    added_s = [parse_runs(s["spec"])[0] for s in suggested]
    specs = plan.specs()
    rng = np.random.default_rng(case["random_seed"])
    added_r = [specs[k] for k in rng.choice(len(specs), ADDED, replace=False)]
    for label, added in (("suggested", added_s), ("random", added_r)):
        t0 = time.perf_counter()
        res = diagnose(runs_of(first + added), vehicle=vehicle, forward=forward,
                       seed=case["seed"])
        rec[f"{label}_specs"] = [s.spec() for s in added]
        rec[f"{label}_named"] = res["effects"]
        rec[f"{label}_right"] = _right(res["effects"], case["effect"])
        rec[f"{label}_wall_s"] = round(time.perf_counter() - t0, 2)
    return rec


def _worker(args):
    return run_case(*args)


def suggestion_check(*, cases, seed, vehicle, workers=1, max_tried=None, progress=None):
    """Try cases until ``cases`` ambiguous ones are done (at most ``max_tried``, default
    4 x cases); return the accuracies with the suggested and with the random additions,
    the first diagnosis's accuracy on the kept cases, wall times and the records."""
    say = progress or (lambda _m: None)
    max_tried = max_tried or 4 * cases
    todo = case_list(max_tried, seed)
    kept, tried = [], []
    t0 = time.perf_counter()

    def note(rec):
        tried.append(rec)
        if rec["ambiguous"]:
            kept.append(rec)
        say(f"suggest-check: {len(tried)} tried, {len(kept)} kept: {rec['effect']} first "
            f"{'+'.join(rec['first_named'])}"
            + (f", suggested {'+'.join(rec['suggested_named'])}, random "
               f"{'+'.join(rec['random_named'])}; wall first {rec['first_wall_s']} s, "
               f"suggest {rec['suggest_wall_s']} s, with suggested "
               f"{rec['suggested_wall_s']} s, with random {rec['random_wall_s']} s"
               if rec["ambiguous"] else f" (not kept; {rec['first_wall_s']} s)"))

    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            batch = 2 * workers
            k = 0
            while len(kept) < cases and k < len(todo):
                chunk = todo[k:k + batch]
                k += batch
                for rec in pool.map(_worker, [(c, vehicle) for c in chunk]):
                    note(rec)
    else:
        for c in todo:
            if len(kept) >= cases:
                break
            note(run_case(c, vehicle))
    kept = kept[:cases]

    def acc(key):
        return float(np.mean([r[key] for r in kept])) if kept else None

    def med(key):
        vals = [r[key] for r in kept if key in r]
        return float(np.median(vals)) if vals else None

    per_case = [r["first_wall_s"] + r["suggest_wall_s"] + r["suggested_wall_s"]
                + r["random_wall_s"] for r in kept]
    return {"cases": len(kept), "tried": len(tried),
            "accuracy_suggested": acc("suggested_right"),
            "accuracy_random": acc("random_right"),
            "accuracy_first": acc("first_right"),
            "median_wall_s": {"first_diagnosis": med("first_wall_s"),
                              "suggest": med("suggest_wall_s"),
                              "diagnosis_with_suggested": med("suggested_wall_s"),
                              "diagnosis_with_random": med("random_wall_s"),
                              "per_case_total": float(np.median(per_case)) if per_case
                              else None},
            "total_wall_s": round(time.perf_counter() - t0, 1),
            "workers": workers, "records": kept, "skipped": [r for r in tried
                                                              if not r["ambiguous"]]}
