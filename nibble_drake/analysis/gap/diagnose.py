"""Which effect explains the gap, and how far the gap shrinks: fit, hold out, select.

Pipeline (:func:`diagnose`):

1. order features of every usable run (features.py) and the nominal forward
   model's phasors (forward.py); the per-channel gap and its location (locate.py);
2. leave-conditions-out cross-validation: the distinct run conditions (test,
   speed, wheel weights) are ranked by speed and dealt alternately into two
   folds; each effect's 1-3 parameters are fitted by bounded least squares
   (:func:`scipy.optimize.least_squares`, parameters scaled to [0, 1], two
   starts) on one fold and scored on the other, and vice versa, so every run's
   "after" gap comes from a fit that did not see its condition;
3. candidates are ranked by held-out gap after times ``1 + PENALTY x
   parameters``; forward selection adds effects (fitted jointly) while the
   held-out gap keeps shrinking by at least :data:`MIN_STEP` and the shrink is
   significant under a bootstrap over runs; "unexplained" when the nominal gap
   is not significant or nothing shrinks it enough;
4. gap before / after per channel and overall on the held-out predictions, with
   bootstrap (over runs) 90 % intervals.

The fit residual of a run and channel is the complex order-1 log ratio,
weighted by ``1 / sqrt(noise^2 + FIT_FLOOR^2)``, and the order-2 difference
relative to the order-1 amplitude, weighted likewise.
"""

import math
import time

import numpy as np
from scipy.optimize import least_squares, minimize_scalar

from nibble_drake.analysis.gap import tolerance as tol
from nibble_drake.analysis.gap.align import FIT_FLOOR, align
from nibble_drake.analysis.gap.effects import EFFECTS
from nibble_drake.analysis.gap.features import band_comparison, run_features, skip_reason
from nibble_drake.analysis.gap.forward import ForwardModel
from nibble_drake.analysis.gap.intervals import parameter_intervals
from nibble_drake.analysis.gap.locate import (
    GAP_FLOOR,
    channel_gaps,
    locate,
    log_ratios,
    resonance,
    squared_gap,
)
from nibble_drake.analysis.gap.param_effects import effect_named, screen_candidates
from nibble_drake.analysis.gap.param_forward import ParamForwardModel
from nibble_drake.errors import InputError
from nibble_drake.progress import format_seconds

__all__ = ["MIN_SHRINK", "MIN_STEP", "PENALTY", "diagnose"]

PENALTY = 0.02
"""Relative penalty per fitted parameter on the held-out gap (ranking score)."""
MIN_SHRINK = 0.3
"""Smallest held-out shrink fraction for the first effect to be selected."""
MIN_STEP = 0.25
"""Smallest further relative shrink of the held-out gap to add another effect."""
FIT_FLOOR_2 = 0.01
BOOTSTRAP = 200
RESIDUAL_LIMIT = GAP_FLOOR
"""Largest held-out gap left after the selection for it to count as the explanation;
above it the selection is reported as ``partial_effects`` and the gap as unexplained."""
PARAM_PENALTY = 0.15
"""Physical effects first: a parameter effect's ranking score is x (1 + PARAM_PENALTY)."""


def _residual_vector(ratios):
    res = []
    for r in ratios:
        for c in sorted(r):
            e1, n1, e2, n2 = r[c]
            w1 = 1.0 / math.hypot(n1, FIT_FLOOR)
            w2 = 1.0 / math.hypot(n2, FIT_FLOOR_2)
            res += [e1.real * w1, e1.imag * w1, e2.real * w2, e2.imag * w2]
    return np.asarray(res)


def _sq_gaps(ratios):
    """Per run: {channel: squared gap net of the noise} (``locate.squared_gap``; the means
    are clipped at 0 in :func:`_overall`, :func:`_per_channel`)."""
    return [{c: squared_gap(v) for c, v in r.items()} for r in ratios]


def _overall(sq, idx=None):
    idx = range(len(sq)) if idx is None else idx
    vals = [v for i in idx for v in sq[i].values()]
    return math.sqrt(max(float(np.mean(vals)), 0.0)) if vals else 0.0


def _per_channel(sq, idx=None):
    idx = range(len(sq)) if idx is None else idx
    chans = sorted({c for i in idx for c in sq[i]})
    return {c: math.sqrt(max(float(np.mean([sq[i][c] for i in idx if c in sq[i]])), 0.0))
            for c in chans}


class _Problem:
    """The runs, their features and the forward model, with fitting helpers; with
    ``tolerance`` the build tolerance is nuisance in every fit (:class:`tol.Nuisance`), and
    significance and the first effect are judged beyond it (docs/gap.md)."""

    def __init__(self, features, forward, *, tolerance=True):
        self.features = features
        self.forward = forward
        self.mask = [set(f.phasors) for f in features]
        self.friction_offset = {}
        if forward.friction == "operating":
            for i, f in enumerate(features):
                if f.needs_alignment and f.reference.free_offset(f.run):
                    self.friction_offset[i] = self._nominal_offset(i)
        idx = list(range(len(features)))
        self.tol = tol.Nuisance(tol.sensitivities(lambda hook: [
            {c: np.array([v[0], v[2]]) for c, v in r.items()}
            for r in self.ratios(idx, [], core_hook=hook)]) if tolerance else None,
            (FIT_FLOOR, FIT_FLOOR_2))

    def _nominal_offset(self, i):
        """The unknown wheel offset of run i fitted under the nominal model with the friction
        state re-balanced at every trial offset (the friction amplitude depends on it):
        a 10-degree grid refined by a bounded scalar search. Kept for the friction state
        while effects are fitted (the offset itself is re-fitted in ``align``)."""
        f = self.features[i]

        def cost(d):
            parts = self.forward.predict(f.run, channels=sorted(self.mask[i]),
                                         reference=f.reference, parts=True, friction_offset=d)
            return align(f, parts, with_offset=True, fixed_offset=d)[2]

        grid = np.linspace(0.0, 2 * np.pi, 36, endpoint=False)
        costs = [cost(d) for d in grid]
        d0 = grid[int(np.argmin(costs))]
        step = grid[1] - grid[0]
        sol = minimize_scalar(cost, bounds=(d0 - step, d0 + step), method="bounded",
                              options={"xatol": 1e-4})
        return float(sol.x)

    def predictions(self, idx, combo, core_hook=None):
        out = []
        for i in idx:
            f = self.features[i]
            if f.needs_alignment:
                parts = self.forward.predict(f.run, effects=combo, channels=sorted(self.mask[i]),
                                             reference=f.reference, parts=True,
                                             core_hook=core_hook)
                if i in self.friction_offset:  # friction state at the nominal's offset
                    parts = self.forward.predict(
                        f.run, effects=combo, channels=sorted(self.mask[i]),
                        reference=f.reference, parts=True,
                        friction_offset=self.friction_offset[i], core_hook=core_hook)
                out.append(align(f, parts))
            else:
                out.append(self.forward.predict(f.run, effects=combo,
                                                channels=sorted(self.mask[i]),
                                                reference=f.reference, core_hook=core_hook))
        return out

    def ratios(self, idx, combo, core_hook=None):
        feats = [self.features[i] for i in idx]
        return log_ratios(feats, self.predictions(idx, combo, core_hook))

    @staticmethod
    def combo(effects, x):
        out, k = [], 0
        for eff, fixed in effects:
            vals = dict(fixed)
            for p in eff.parameters:
                lo, hi = eff.bounds[p]
                u = float(np.clip(x[k], 0, 1))
                vals[p] = lo * (hi / lo) ** u if p in eff.log_parameters else lo + u * (hi - lo)
                k += 1
            out.append((eff, vals))
        return out

    def fit(self, effects, idx, starts):
        """Fit the parameters of ``effects`` on runs ``idx`` (with the tolerance nuisance
        projected out at every trial); return (x, cost, nuisance z in sigma)."""
        def fun_z(x):
            ratios = self.ratios(idx, self.combo(effects, x))
            r, z = self.tol.fit(_residual_vector(ratios), ratios, idx)
            return np.concatenate([r, tol.PRIOR_WEIGHT * z]), z

        if not any(len(x0) for x0 in starts):  # no effect parameters: the nuisance alone
            r, z = fun_z(np.zeros(0))
            return np.zeros(0), 0.5 * float(r @ r), z
        best = None
        for x0 in starts:
            try:
                sol = least_squares(lambda x: fun_z(x)[0], x0, bounds=(0.0, 1.0),
                                    diff_step=1e-3, max_nfev=40 * (len(x0) + 1), x_scale=1.0)
            except (ValueError, np.linalg.LinAlgError):
                continue
            if best is None or sol.cost < best[1]:
                best = (sol.x, float(sol.cost))
        return None if best is None else (best[0], best[1], fun_z(best[0])[1])


def _unit(eff, values):
    return [math.log(values[p] / eff.bounds[p][0]) / math.log(eff.bounds[p][1]
                                                               / eff.bounds[p][0])
            if p in eff.log_parameters else
            (values[p] - eff.bounds[p][0]) / (eff.bounds[p][1] - eff.bounds[p][0])
            for p in eff.parameters]


def _starts(effects, previous=None):
    """Start vectors (unit scale): the synth magnitude and mid-bounds; the parameters of
    effects fitted before (``previous``) start at their fitted values in both."""
    synth, mid = [], []
    for i, eff in enumerate(effects):
        if previous is not None and i < len(previous):
            synth += list(previous[i])
            mid += list(previous[i])
            continue
        synth += _unit(eff, eff.synth_magnitude)
        mid += [0.5] * len(eff.parameters)
    starts = [np.clip(np.array(s, dtype=float), 0.0, 1.0) for s in (synth, mid)]
    starts[0] = np.clip(starts[0] * 0.98 + 0.01, 0, 1)
    return starts


def _condition(f):
    """A run's test condition: (group, frequency-like key, test, weights)."""
    modal = f.run.test == "modal"
    key = round(f.wheel_hz, 2) if modal else round(f.speed_mph or 0.0, 1)
    return ("modal" if modal else "rolling", key, f.run.test,
            tuple((i.wheel, i.mass_g, i.angle_deg) for i in f.run.imbalance))


def _folds(features):
    """Leave-conditions-out: rolling (road/shop) conditions ranked by speed and modal ones
    by shaker frequency, each group dealt alternately into two folds."""
    conds = sorted({_condition(f) for f in features}, key=lambda c: (c[0], c[1], c[2], c[3]))
    if len(conds) < 2:
        return None
    fold_of, count = {}, {}
    for c in conds:
        k = count.get(c[0], 0)
        count[c[0]] = k + 1
        fold_of[c] = k % 2
    if len(set(fold_of.values())) < 2:  # one condition per group: split the groups
        fold_of = {c: k % 2 for k, c in enumerate(conds)}
    folds = [[], []]
    for i, f in enumerate(features):
        folds[fold_of[_condition(f)]].append(i)
    return folds


def _crossval(problem, effects, folds, previous=None):
    """Held-out per-run squared gaps (all runs) and the per-fold fitted x."""
    n = len(problem.features)
    sq = [None] * n
    xs = []
    for k in (0, 1):
        cal, test = folds[1 - k], folds[k]
        fitted = problem.fit(effects, cal, _starts([e for e, _ in effects], previous))
        if fitted is None:
            return None, None
        x = fitted[0]
        xs.append(x)
        ratios = problem.tol.adjusted(problem.ratios(test, problem.combo(effects, x)), test,
                                      fitted[2])
        for i, r in zip(test, _sq_gaps(ratios), strict=True):
            sq[i] = r
    return sq, xs


PAIR_CANDIDATES = 4
"""How many of the best-ranked single effects are paired when none is selected alone."""


def _best_pair(problem, ranking, cv, folds, say):
    """The pair (of the top :data:`PAIR_CANDIDATES`) with the smallest held-out gap."""
    best = None
    top = [effect_named(r["effect"]) for r in ranking[:PAIR_CANDIDATES]]
    for i, a in enumerate(top):
        for b in top[i + 1:]:
            if a.grid is not None and b.grid is not None:
                continue
            say(f"diagnose: trying the pair {a.name}+{b.name}")
            sq, xs = _crossval(problem, [(a, {}), (b, {})], folds)
            if sq is not None and (best is None or _overall(sq) < _overall(best[1])):
                best = ((a, b), sq, xs)
    return best


def _bootstrap(sq_before, sq_after, rng, n=BOOTSTRAP):
    m = len(sq_before)
    before, after, shrink = [], [], []
    for _ in range(n):
        idx = rng.integers(0, m, m)
        b, a = _overall(sq_before, idx), _overall(sq_after, idx)
        before.append(b)
        after.append(a)
        shrink.append(1 - a / b if b > 0 else 0.0)
    return np.array(before), np.array(after), np.array(shrink)


def _interval(x):
    return [round(float(np.percentile(x, 5)), 4), round(float(np.percentile(x, 95)), 4)]


def diagnose(runs, *, vehicle, effects=None, forward=None, settle_s=0.5, seed=0,
             progress=None, max_effects=3, screen_params=False, tolerance=True):
    """Diagnose the gap between the nominal model and measured runs.

    Args:
        runs: loaded :class:`~nibble_drake.analysis.gap.runs.Run` objects.
        vehicle: the nominal :class:`~nibble_drake.params.Vehicle`.
        effects: effect names to consider (default: the whole library).
        forward: a :class:`ForwardModel` to reuse (its linearisation cache).
        settle_s: seconds discarded at the start of each record.
        seed: bootstrap seed.
        progress: optional callable(str) for progress lines.
        max_effects: most effects forward selection may combine.
        screen_params: rank every vehicle parameter by the gap a change of it explains
            (key ``parameter_screen``) and add the best as candidates (param_effects.py).
        tolerance: the build tolerance (tolerance.TOLERANCES) as nuisance (False: the
            nominal exactly, as before issue 17).

    Returns:
        dict with the keys of the ``diagnose`` command (location, gap_before,
        ranking, effects, gap_after, shrink_fraction) plus details.
    """
    say = progress or (lambda _msg: None)
    names = list(EFFECTS) if not effects else list(effects)
    library = [effect_named(nm) for nm in names]
    forward = forward or ForwardModel(vehicle)
    if screen_params or any(e.is_parameter for e in library):
        forward = ParamForwardModel.wrap(forward)  # fast re-linearisation (param_forward)
    features, skipped = [], []
    for run in runs:
        why = skip_reason(run)
        f = None
        if not why:
            try:
                f = run_features(run, vehicle, settle_s=settle_s)
            except InputError as e:  # e.g. a record shorter than a wheel revolution
                why = str(e)
        if f is None:
            skipped.append((run.name, why or "no usable channel"))
        else:
            features.append(f)
    if len(features) < 2:
        detail = "; ".join(f"{n}: {w}" for n, w in skipped)
        raise InputError(f"runs: expected at least 2 usable runs (road/shop runs with a wheel "
                         f"weight, or modal runs, with a channel the model predicts), got "
                         f"{len(features)}" + (f" (skipped {detail})" if detail else ""))
    problem = _Problem(features, forward, tolerance=tolerance)
    all_idx = list(range(len(features)))
    say(f"diagnose: {len(features)} runs, nominal model")
    pred0 = problem.predictions(all_idx, [])
    ratios0 = log_ratios(features, pred0)
    sq0 = _sq_gaps(ratios0)
    location = locate(ratios0, features)
    rolling = [i for i in all_idx if not features[i].is_modal]
    location["resonance"] = resonance([features[i] for i in rolling],
                                      [pred0[i] for i in rolling])
    modal = [i for i in all_idx if features[i].is_modal]
    if modal:
        location["modal_resonance"] = resonance([features[i] for i in modal],
                                                [pred0[i] for i in modal], per_force=True)
    location["psd_bands"] = band_comparison(features, pred0, forward.sensors, floor=GAP_FLOOR)
    gap_before = {**_per_channel(sq0), "overall": _overall(sq0)}
    folds = _folds(features)
    warnings = [f"skipped run {nm}: {why}" for nm, why in skipped]
    warnings += [w for f in features for w in f.warnings]
    if folds is None:
        warnings.append("one condition only: held-out scores are in-sample")
        folds = [all_idx, all_idx]
    rng = np.random.default_rng(seed)
    screen = screen_candidates(problem, lambda c: _residual_vector(problem.ratios(all_idx, c)),
                               vehicle, library, progress=say) if screen_params else None
    ranking, cv = [], {}
    t_rank = time.monotonic()
    for k, eff in enumerate(library):
        spent = time.monotonic() - t_rank  # ETA of the ranking (most of the work)
        eta = f", ranking ETA {format_seconds(spent / k * (len(library) - k))}" if k else ""
        say(f"diagnose: fitting {eff.name} ({k + 1}/{len(library)}{eta})")
        sq, xs = _crossval(problem, [(eff, {})], folds)
        if sq is None:
            continue
        after = _overall(sq)
        cv[eff.name] = (sq, xs)
        ranking.append({"effect": eff.name, "n_parameters": len(eff.parameters),
                        "heldout_gap_after": after,
                        "shrink_fraction": 1 - after / gap_before["overall"]
                        if gap_before["overall"] > 0 else 0.0,
                        "score": after * (1 + PENALTY * len(eff.parameters))
                        * (1 + PARAM_PENALTY * eff.is_parameter)})
    ranking.sort(key=lambda r: r["score"])
    # significance beyond the build tolerance (nuisance fitted on all runs, in-sample)
    _, z0 = problem.tol.fit(_residual_vector(ratios0), ratios0, all_idx)
    ratios_tol = problem.tol.adjusted(ratios0, all_idx, z0)
    _, sig = channel_gaps(ratios_tol)
    significant_gap = any(sig.values())
    sq_base, tolerance_info = sq0, None  # the baseline: the nominal within tolerance
    if problem.tol.sens is not None:
        sq_tol, _ = _crossval(problem, [], folds)
        sq_base = sq_tol if sq_tol is not None and _overall(sq_tol) < _overall(sq0) else sq0
        tolerance_info = tol.summary(z0, _overall(_sq_gaps(ratios_tol)), _overall(sq_base))
    base = _overall(sq_base)

    def significant(sq_old, sq_new, step):
        _, _, shr = _bootstrap(sq_old, sq_new, rng)
        return float(np.mean(shr > step * 0.5)) >= 0.95

    selected, sq_sel, x_prev = [], sq0, None
    if significant_gap and ranking:
        top = ranking[0]
        sq_top = cv[top["effect"]][0]
        if base > 0 and 1 - _overall(sq_top) / base >= MIN_SHRINK and \
                significant(sq_base, sq_top, MIN_SHRINK):
            selected = [effect_named(top["effect"])]
            sq_sel = sq_top
            x_prev = [np.mean(cv[top["effect"]][1], axis=0)]
        else:
            # Two effects whose gaps overlap (each hides the other's signature, e.g. a
            # gauge gain on top of a damping change) may each fail alone: try the pairs of
            # the best-ranked candidates, and keep a pair only if it clears the first
            # threshold and beats each of its members by the step of forward selection.
            pair = _best_pair(problem, ranking, cv, folds, say)
            if pair is not None:
                effs, sq, xs = pair
                after = _overall(sq)
                alone = min(_overall(cv[e.name][0]) for e in effs)
                if base > 0 and 1 - after / base >= MIN_SHRINK and \
                        after < (1 - MIN_STEP) * alone and significant(sq_base, sq, MIN_SHRINK):
                    selected, sq_sel = list(effs), sq
                    x_mean = np.mean(xs, axis=0)
                    k = len(effs[0].parameters)
                    x_prev = [x_mean[:k], x_mean[k:]]
    while selected and len(selected) < max_effects and \
            _overall(sq_sel) > GAP_FLOOR:
        best = None
        grid_used = any(e.grid is not None for e in selected)
        for r in ranking[:6]:
            eff = effect_named(r["effect"])
            if eff in selected or (grid_used and eff.grid is not None):
                continue
            say(f"diagnose: trying {'+'.join(e.name for e in selected)}+{eff.name}")
            combo = [(e, {}) for e in selected] + [(eff, {})]
            sq, xs = _crossval(problem, combo, folds, previous=x_prev)
            if sq is None:
                continue
            if best is None or _overall(sq) < _overall(best[1]):
                best = (eff, sq, xs)
        if best is None:
            break
        eff, sq, xs = best
        if _overall(sq) < (1 - MIN_STEP) * _overall(sq_sel) and \
                significant(sq_sel, sq, MIN_STEP):
            selected.append(eff)
            sq_sel = sq
            x_mean = np.mean(xs, axis=0)
            x_prev, k = [], 0
            for e in selected:
                x_prev.append(x_mean[k:k + len(e.parameters)])
                k += len(e.parameters)
        else:
            break
    partial = []
    if selected and _overall(sq_sel) > RESIDUAL_LIMIT:
        # what is left is itself a gap: the selection explains part of it only
        partial = [e.name for e in selected]
    # Parameters: fit of the selected set on all runs.
    fitted = {}
    if selected:
        combo = [(e, {}) for e in selected]
        res = problem.fit(combo, all_idx, _starts(selected, x_prev))
        if res is not None:
            for e, vals in problem.combo(combo, res[0]):
                fitted[e.name] = {p: vals[p] for p in e.parameters}
    for r in ranking:
        xs = cv[r["effect"]][1]
        eff = effect_named(r["effect"])
        r["parameters"] = {p: vals[p] for p in eff.parameters
                           for _, vals in [problem.combo([(eff, {})], np.mean(xs, axis=0))[0]]}
        if r["effect"] in fitted and len(selected) == 1:
            r["parameters"] = fitted[r["effect"]]
    say("diagnose: parameter intervals")
    intervals = parameter_intervals(problem, selected, fitted, _residual_vector,
                                    floor=FIT_FLOOR)
    b, a, s = _bootstrap(sq0, sq_sel, rng)
    gap_after = {**_per_channel(sq_sel), "overall": _overall(sq_sel)}
    shrink = 1 - gap_after["overall"] / gap_before["overall"] if gap_before["overall"] else 0.0
    gaps = _effect_gaps(problem, selected, fitted, features) if selected else []
    if selected:
        top = selected[0]
        departs = [k for k, v in location.get("links", {}).items() if v > GAP_FLOOR]
        location["path_subsystem"] = location["subsystem"]
        if top.subsystem != location["subsystem"] and (departs or top.subsystem == "tire"):
            location["subsystem"] = top.subsystem
        location["gaps"] = gaps
    result = {
        "location": location,
        "gap_before": _rounded(gap_before),
        "ranking": [{k: (round(v, 5) if isinstance(v, float) else v) for k, v in r.items()}
                    for r in ranking],
        "effects": ([e.name for e in selected] if not partial else []) or ["unexplained"],
        "partial_effects": partial,
        "parameters": fitted,
        "gap_after": _rounded(gap_after),
        "shrink_fraction": round(shrink, 4) if selected else 0.0,
        "uncertainty": {"gap_before_90": _interval(b), "gap_after_90": _interval(a),
                        "shrink_fraction_90": _interval(s), "bootstrap": BOOTSTRAP,
                        "over": "runs", "parameters_90": intervals},
        "significant_gap": significant_gap,
        "tolerance": tolerance_info,
        "runs": [f.name for f in features],
        "folds": [[features[i].name for i in fold] for fold in folds],
        "warnings": warnings,
    }
    if screen is not None:
        result["parameter_screen"] = screen
    if not selected:
        result["gap_after"] = result["gap_before"]
    result["_internal"] = {"features": features, "problem": problem, "selected": selected,
                           "fitted": fitted}
    return result


def _rounded(d):
    return {k: round(float(v), 5) for k, v in d.items()}


def _effect_gaps(problem, selected, fitted, features):
    """Where each selected effect acts: channels and speeds where removing it changes the
    prediction by more than the gap floor."""
    full = [(e, fitted.get(e.name, e.synth_magnitude)) for e in selected]
    idx = list(range(len(features)))
    pred_full = problem.predictions(idx, full)
    out = []
    for k, eff in enumerate(selected):
        rest = full[:k] + full[k + 1:]
        pred_rest = problem.predictions(idx, rest)
        chans, per_run = {}, {}
        for i, (pf, pr) in enumerate(zip(pred_full, pred_rest, strict=True)):
            for c in pf:
                a, b = pf[c][1], pr[c][1]
                d = abs(np.log(a / b)) if abs(a) > 0 and abs(b) > 0 else 0.0
                d2 = abs(pf[c][2] - pr[c][2]) / max(abs(a), 1e-30)
                size = max(d, d2)
                chans[c] = max(chans.get(c, 0.0), size)
                per_run.setdefault(c, {})[i] = size
        ranked = [c for c in sorted(chans, key=lambda c: -chans[c]) if chans[c] > GAP_FLOOR]
        entry = {"effect": eff.name, "subsystem": eff.subsystem, "channels": ranked}
        if ranked:
            # speeds from the nibble response itself when the effect changes it, else from
            # the channel it changes most
            lead = "sw_angular_acceleration" if "sw_angular_acceleration" in ranked \
                else ranked[0]
            entry["lead_channel"] = lead
            top = per_run[lead]
            peak = max(top.values())
            keep = sorted(i for i, v in top.items() if v >= 0.5 * peak)
            rolling = [i for i in keep if not features[i].is_modal]
            entry["speeds_mph"] = sorted({round(features[i].speed_mph, 2) for i in rolling})
            peak = max(top, key=top.get)
            entry["peak_speed_mph"] = (None if features[peak].is_modal
                                       else round(features[peak].speed_mph, 2))
            entry["band_hz"] = [round(min(features[i].wheel_hz for i in keep), 3),
                                round(max(features[i].wheel_hz for i in keep), 3)]
            n_rolling = sum(1 for i in top if not features[i].is_modal)
            entry["all_speeds"] = bool(rolling) and len(rolling) == n_rolling
            modal = [i for i in keep if features[i].is_modal]
            if modal:
                entry["modal_band_hz"] = [round(min(features[i].wheel_hz for i in modal), 3),
                                          round(max(features[i].wheel_hz for i in modal), 3)]
        out.append(entry)
    return out
