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

import dataclasses as dc
import time

import numpy as np

from nibble_drake.analysis.gap.fit import nuisance as tol
from nibble_drake.analysis.gap.fit.fault_beside import faults_beside_effects
from nibble_drake.analysis.gap.fit.faults import (
    corrected,
    fault_text,
    find_delay,
    find_faults,
    set_aside,
)
from nibble_drake.analysis.gap.fit.features import band_comparison, features_of, skip_reason
from nibble_drake.analysis.gap.fit.intervals import parameter_intervals
from nibble_drake.analysis.gap.fit.locate import (
    GAP_FLOOR,
    channel_gaps,
    locate,
    log_ratios,
    resonance,
)
from nibble_drake.analysis.gap.fit.problem import (
    FitProblem,
    overall_gap,
    per_channel_gap,
    squared_gaps,
)
from nibble_drake.analysis.gap.fit.screen import screen_candidates
from nibble_drake.analysis.gap.fit.selection import (
    BOOTSTRAP,
    best_pair,
    bootstrap,
    crossval,
    folds_of,
    interval90,
    starts,
)
from nibble_drake.analysis.gap.fit.weights import FIT_FLOOR, residual_vector
from nibble_drake.analysis.gap.io.quality import data_quality, format_warning
from nibble_drake.analysis.gap.model.effects import EFFECTS
from nibble_drake.analysis.gap.model.forward import ForwardModel
from nibble_drake.analysis.gap.model.param_effects import effect_named
from nibble_drake.analysis.gap.model.param_forward import ParamForwardModel
from nibble_drake.errors import InputError
from nibble_drake.progress import format_seconds

__all__ = ["MIN_SHRINK", "MIN_STEP", "PENALTY", "Diagnosis", "diagnose", "diagnosis_of"]

PENALTY = 0.02
"""Relative penalty per fitted parameter on the held-out gap (ranking score)."""
MIN_SHRINK = 0.3
"""Smallest held-out shrink fraction for the first effect to be selected."""
MIN_STEP = 0.25
"""Smallest further relative shrink of the held-out gap to add another effect."""
RESIDUAL_LIMIT = GAP_FLOOR
"""Largest held-out gap left after the selection for it to count as the explanation;
above it the selection is reported as ``partial_effects`` and the gap as unexplained."""
PARAM_PENALTY = 0.15
"""Physical effects first: a parameter effect's ranking score is x (1 + PARAM_PENALTY)."""


@dc.dataclass
class Diagnosis:
    """A diagnosis: its JSON ``result`` (the keys of the ``diagnose`` command) and what the
    report and the test planner reuse of it: the usable runs' ``features``, the fitting
    ``problem`` (forward model, predictions, fits), the ``selected`` effects and their
    parameters fitted on all runs, ``fitted`` (``{effect: {parameter: value}}``, SI)."""

    result: dict
    features: list
    problem: FitProblem
    selected: list
    fitted: dict

    def combo(self):
        """The selected effects at their fitted values (``[(effect, values)]``)."""
        return [(e, self.fitted.get(e.name, e.synth_magnitude)) for e in self.selected]


def diagnose(runs, **options):
    """Diagnose the gap between the nominal model and measured runs: the JSON result of
    :func:`diagnosis_of` (same arguments)."""
    return diagnosis_of(runs, **options).result


def diagnosis_of(runs, *, vehicle, effects=None, forward=None, settle_s=0.5, seed=0,
                 progress=None, max_effects=3, screen_params=False, tolerance=True):
    """Diagnose the gap between the nominal model and measured runs.

    Args:
        runs: loaded :class:`~nibble_drake.analysis.gap.io.runs.Run` objects.
        vehicle: the nominal :class:`~nibble_drake.params.Vehicle`.
        effects: effect names to consider (default: the whole library).
        forward: a :class:`ForwardModel` to reuse (its linearisation cache).
        settle_s: seconds discarded at the start of each record.
        seed: bootstrap seed.
        progress: optional callable(str) for progress lines.
        max_effects: most effects forward selection may combine.
        screen_params: rank every vehicle parameter by the gap a change of it explains
            (key ``parameter_screen``; the parameters it could not evaluate:
            ``parameter_screen_skipped``) and add the best as candidates (fit/screen.py).
        tolerance: the build tolerance (model.tolerance.TOLERANCES) as nuisance (False: the
            nominal exactly, as before issue 17).

    Returns:
        :class:`Diagnosis` (its ``result``: location, gap_before, ranking, effects,
        gap_after, shrink_fraction, ... as the ``diagnose`` command prints).
    """
    say = progress or (lambda _msg: None)
    radius = vehicle.tire.rolling_radius
    quality = [w for r in runs for w in data_quality(r, rolling_radius=radius)]  # model-free
    names = list(EFFECTS) if not effects else list(effects)
    library = [effect_named(nm) for nm in names]
    forward = forward or ForwardModel(vehicle)
    if screen_params or any(e.is_parameter for e in library):
        forward = ParamForwardModel.wrap(forward)  # fast re-linearisation (param_forward)
    features, skipped = _usable_features(runs, vehicle, settle_s)
    aside, features = set_aside(features, quality)  # clipped and dropped-out channels
    if len(features) < 2:
        raise InputError(f"runs: expected at least 2 usable runs, got {len(features)} after "
                         f"setting aside the clipped and dropped-out channels")
    for f in aside:
        say(f"diagnose: {fault_text(f.to_dict())}")
    faults, features = _measurement_faults(features, forward, say)
    faults = aside + faults
    setup = dict(forward=forward, library=library, vehicle=vehicle, seed=seed, say=say,
                 tolerance=tolerance, screen_params=screen_params, max_effects=max_effects,
                 skipped=skipped, quality=quality)
    st = _diagnosed(features, list(faults), **setup)
    if _second_look(st.result):  # a fault beside an effect that moves channels apart
        more = faults_beside_effects(features, forward, library, faults, say)
        for f in more:
            say(f"diagnose: {fault_text(f.to_dict())}")
        if more:
            st = _diagnosed(corrected(features, more), list(faults) + more, **setup)
    return Diagnosis(st.result, st.problem.features, st.problem, st.selected, st.fitted)


def _second_look(result):
    """Whether a significant gap was left unexplained (no effect, or a partial one)."""
    return bool(result["significant_gap"]) and (result["effects"] == ["unexplained"]
                                                or bool(result["partial_effects"]))


def _diagnosed(features, faults, *, forward, library, vehicle, seed, say, tolerance,
               screen_params, max_effects, skipped, quality):
    """The diagnosis of the (corrected) ``features`` with the measurement ``faults`` named:
    the final :class:`_State` (its ``result`` the JSON result)."""
    st = _State(problem=FitProblem(features, forward, tolerance=tolerance), say=say,
                rng=np.random.default_rng(seed), rng_left=np.random.default_rng([seed, 28]))
    say(f"diagnose: {len(features)} runs, nominal model")
    _nominal(st)
    st.warnings = [f"skipped run {nm}: {why}" for nm, why in skipped]
    st.warnings += [w for f in features for w in f.warnings]
    st.warnings += [f"data quality: {format_warning(w, with_run=True)}" for w in quality]
    st.data_quality = quality
    st.faults = faults
    st.folds = folds_of(features)
    if st.folds is None:
        st.warnings.append("one condition only: held-out scores are in-sample")
        st.folds = [st.all_idx, st.all_idx]
    if screen_params:
        st.screen_skipped = []
        st.screen = screen_candidates(
            st.problem, lambda c: residual_vector(st.problem.ratios(st.all_idx, c)), vehicle,
            library, progress=say, skipped=st.screen_skipped)
    _rank(st, library)
    _tolerance_baseline(st)
    if st.significant_gap and st.ranking:
        _first_effect(st)
    _forward_selection(st, max_effects)
    _final_fit(st)
    st.result = _result(st)
    return st


@dc.dataclass
class _State:
    """What the steps of :func:`diagnosis_of` hand on to each other (``sq*``: per-run
    squared gaps, ``squared_gaps``; ``cv``: ``{effect: (held-out sq, per-fold x)}``)."""

    problem: FitProblem
    say: object
    rng: object
    rng_left: object = None
    warnings: list = dc.field(default_factory=list)
    folds: list = None
    screen: list = None
    screen_skipped: list = None
    ranking: list = dc.field(default_factory=list)
    cv: dict = dc.field(default_factory=dict)
    selected: list = dc.field(default_factory=list)
    sq_sel: list = None
    x_prev: list = None
    fitted: dict = dc.field(default_factory=dict)
    significant_gap: bool = False
    tolerance_info: dict = None
    data_quality: list = dc.field(default_factory=list)
    faults: list = dc.field(default_factory=list)
    result: dict = None

    @property
    def all_idx(self):
        return list(range(len(self.problem.features)))

    def significant(self, sq_old, sq_new, step):
        """The shrink from ``sq_old`` to ``sq_new`` exceeds half ``step`` in >= 95 % of
        the bootstrap resamples (over runs)."""
        _, _, shr = bootstrap(sq_old, sq_new, self.rng)
        return float(np.mean(shr > step * 0.5)) >= 0.95

    def gap_left(self):
        """Whether the selected effects leave a gap another effect could explain: a
        channel whose held-out gap (net of the measurement noise, with the build-tolerance
        nuisance) is above ``GAP_FLOOR``, the floor a channel's gap must pass to depart
        anywhere in the diagnosis (fit/locate.py). Until issue 28 the overall gap (rms over
        every channel) was held to that floor, so a second effect on a few channels was
        diluted by the channels it does not move: the extra damping beside both gauges x2
        left 0.079 overall on time-domain runs and was never looked for. A test of the
        overall gap against zero instead (bootstrap over runs, held out or in sample) is
        no test here: the linearised tolerance nuisance leaves ~0.03 of the build scatter
        even after the right effect, where a spurious second effect then took 25 % away
        (a grid effect of the default check)."""
        worst = max(per_channel_gap(self.sq_sel).values(), default=0.0)
        return worst > GAP_FLOOR


def _measurement_faults(features, forward, say):
    """The measurement faults of the runs (fit/faults.py) on the nominal model's phasors,
    and the features with them corrected (unchanged when there is none)."""
    nominal = FitProblem(features, forward, tolerance=False)
    idx = list(range(len(features)))
    faults, fixed = find_faults(features,
                                lambda feats: nominal.with_features(feats).predictions(idx, []))
    for f in faults:
        say(f"diagnose: {fault_text(f.to_dict())}")
    return faults, fixed


def _usable_features(runs, vehicle, settle_s):
    """The order features of every usable run, and ``[(name, why)]`` of the skipped ones;
    InputError with fewer than 2 usable runs."""
    features, skipped = [], []
    for run in runs:
        why = skip_reason(run)
        found = []
        if not why:
            try:  # one feature per run, or one per wheel of a drifting run
                found = features_of(run, vehicle, settle_s=settle_s)
            except InputError as e:  # e.g. a record shorter than a wheel revolution
                why = str(e)
        if not found:
            skipped.append((run.name, why or "no usable channel"))
        else:
            features += found
    if len(features) < 2:
        detail = "; ".join(f"{n}: {w}" for n, w in skipped)
        raise InputError(f"runs: expected at least 2 usable runs (road/shop runs with a wheel "
                         f"weight, or modal runs, with a channel the model predicts), got "
                         f"{len(features)}" + (f" (skipped {detail})" if detail else ""))
    return features, skipped


def _nominal(st):
    """The nominal model's predictions, log ratios and gap, and the gap's location
    (channels, links, resonances, PSD bands)."""
    features, idx = st.problem.features, st.all_idx
    st.pred0 = st.problem.predictions(idx, [])
    st.ratios0 = log_ratios(features, st.pred0)
    st.sq0 = squared_gaps(st.ratios0)
    st.sq_sel = st.sq0
    location = locate(st.ratios0, features)
    rolling = [i for i in idx if not features[i].is_modal]
    location["resonance"] = resonance([features[i] for i in rolling],
                                      [st.pred0[i] for i in rolling])
    modal = [i for i in idx if features[i].is_modal]
    if modal:
        location["modal_resonance"] = resonance([features[i] for i in modal],
                                                [st.pred0[i] for i in modal], per_force=True)
    location["psd_bands"] = band_comparison(features, st.pred0, st.problem.forward.sensors,
                                            floor=GAP_FLOOR)
    st.location = location
    st.gap_before = {**per_channel_gap(st.sq0), "overall": overall_gap(st.sq0)}


def _rank(st, library):
    """Every candidate's held-out gap (cross-validated single-effect fits), ranked by the
    score ``gap x (1 + PENALTY n_parameters) x (1 + PARAM_PENALTY [param effect])``."""
    t_rank = time.monotonic()
    before = st.gap_before["overall"]
    for k, eff in enumerate(library):
        spent = time.monotonic() - t_rank  # ETA of the ranking (most of the work)
        eta = f", ranking ETA {format_seconds(spent / k * (len(library) - k))}" if k else ""
        st.say(f"diagnose: fitting {eff.name} ({k + 1}/{len(library)}{eta})")
        sq, xs = crossval(st.problem, [(eff, {})], st.folds)
        if sq is None:
            continue
        after = overall_gap(sq)
        st.cv[eff.name] = (sq, xs)
        st.ranking.append({"effect": eff.name, "n_parameters": len(eff.parameters),
                           "heldout_gap_after": after,
                           "shrink_fraction": 1 - after / before if before > 0 else 0.0,
                           "score": after * (1 + PENALTY * len(eff.parameters))
                           * (1 + PARAM_PENALTY * eff.is_parameter)})
    st.ranking.sort(key=lambda r: r["score"])


def _tolerance_baseline(st):
    """Significance beyond the build tolerance (the nuisance fitted on all runs, in
    sample) and the baseline the first effect must beat: the nominal within tolerance
    (held out) when that is smaller than the nominal's gap."""
    problem, idx = st.problem, st.all_idx
    _, z0 = problem.tol.fit(residual_vector(st.ratios0), st.ratios0, idx)
    ratios_tol = problem.tol.adjusted(st.ratios0, idx, z0)
    _, sig = channel_gaps(ratios_tol)
    st.significant_gap = any(sig.values())
    st.sq_base = st.sq0
    if problem.tol.sens is not None:
        sq_tol, _ = crossval(problem, [], st.folds)
        if sq_tol is not None and overall_gap(sq_tol) < overall_gap(st.sq0):
            st.sq_base = sq_tol
        st.tolerance_info = tol.summary(z0, overall_gap(squared_gaps(ratios_tol)),
                                        overall_gap(st.sq_base))


def _first_effect(st):
    """The best-ranked effect when it shrinks the baseline by :data:`MIN_SHRINK`,
    significantly; else the best pair of the top candidates, when it clears that and beats
    each of its members by :data:`MIN_STEP`."""
    base = overall_gap(st.sq_base)
    top = st.ranking[0]
    sq_top = st.cv[top["effect"]][0]
    if base > 0 and 1 - overall_gap(sq_top) / base >= MIN_SHRINK and \
            st.significant(st.sq_base, sq_top, MIN_SHRINK):
        st.selected = [effect_named(top["effect"])]
        st.sq_sel = sq_top
        st.x_prev = [np.mean(st.cv[top["effect"]][1], axis=0)]
        return
    # Two effects whose gaps overlap (each hides the other's signature, e.g. a gauge gain
    # on top of a damping change) may each fail alone: try the pairs of the best-ranked
    # candidates, and keep a pair only if it clears the first threshold and beats each of
    # its members by the step of forward selection.
    pair = best_pair(st.problem, st.ranking, st.cv, st.folds, st.say)
    if pair is None:
        return
    effs, sq, xs = pair
    after = overall_gap(sq)
    alone = min(overall_gap(st.cv[e.name][0]) for e in effs)
    if base > 0 and 1 - after / base >= MIN_SHRINK and \
            after < (1 - MIN_STEP) * alone and st.significant(st.sq_base, sq, MIN_SHRINK):
        st.selected, st.sq_sel = list(effs), sq
        st.x_prev = _split(np.mean(xs, axis=0), st.selected)


def _split(x, effects):
    """A parameter vector split into one array per effect (its parameters in order)."""
    out, k = [], 0
    for e in effects:
        out.append(x[k:k + len(e.parameters)])
        k += len(e.parameters)
    return out


def _forward_selection(st, max_effects):
    """Add the effect (any of the ranking: one hidden by another ranks low alone; until
    issue 28 the six best-ranked only) that shrinks the held-out gap most, fitted
    jointly, while it shrinks it by :data:`MIN_STEP`, significantly, itself moves a channel
    by more than ``GAP_FLOOR`` (:func:`_moves_a_channel`), and a gap is left
    beyond the noise and the build tolerance (:meth:`_State.gap_left`; until issue 28 a
    fixed floor, ``GAP_FLOOR``, which hid a second effect just under it); at most
    ``max_effects``, one grid effect."""
    while st.selected and len(st.selected) < max_effects and st.gap_left():
        best = None
        grid_used = any(e.grid is not None for e in st.selected)
        for r in st.ranking:
            eff = effect_named(r["effect"])
            if eff in st.selected or (grid_used and eff.grid is not None):
                continue
            st.say(f"diagnose: trying {'+'.join(e.name for e in st.selected)}+{eff.name}")
            combo = [(e, {}) for e in st.selected] + [(eff, {})]
            sq, xs = crossval(st.problem, combo, st.folds, previous=st.x_prev)
            if sq is None:
                continue
            if best is None or overall_gap(sq) < overall_gap(best[1]):
                best = (eff, sq, xs)
        if best is None:
            return
        eff, sq, xs = best
        if not (overall_gap(sq) < (1 - MIN_STEP) * overall_gap(st.sq_sel) and
                st.significant(st.sq_sel, sq, MIN_STEP) and
                _moves_a_channel(st.problem, st.selected + [eff], np.mean(xs, axis=0))):
            return
        st.selected.append(eff)
        st.sq_sel = sq
        st.x_prev = _split(np.mean(xs, axis=0), st.selected)


def _final_fit(st):
    """The selected effects fitted jointly on all runs; each ranked effect's parameters
    (the folds' mean, or the final fit for a lone selected effect)."""
    problem = st.problem
    if st.selected:
        combo = [(e, {}) for e in st.selected]
        res = problem.fit(combo, st.all_idx, starts(st.selected, st.x_prev))
        if res is not None:
            for e, vals in problem.combo(combo, res[0]):
                st.fitted[e.name] = {p: vals[p] for p in e.parameters}
    for r in st.ranking:
        xs = st.cv[r["effect"]][1]
        eff = effect_named(r["effect"])
        r["parameters"] = {p: vals[p] for p in eff.parameters
                           for _, vals in [problem.combo([(eff, {})], np.mean(xs, axis=0))[0]]}
        if r["effect"] in st.fitted and len(st.selected) == 1:
            r["parameters"] = st.fitted[r["effect"]]


def _result(st):
    """The diagnosis's JSON result (see :func:`diagnosis_of`)."""
    selected, features, location = st.selected, st.problem.features, st.location
    partial = [e.name for e in selected] if selected and \
        overall_gap(st.sq_sel) > RESIDUAL_LIMIT else []  # what is left is itself a gap
    st.say("diagnose: parameter intervals")
    intervals = parameter_intervals(st.problem, selected, st.fitted, residual_vector,
                                    floor=FIT_FLOOR)
    b, a, s = bootstrap(st.sq0, st.sq_sel, st.rng)
    gap_before = st.gap_before
    gap_after = {**per_channel_gap(st.sq_sel), "overall": overall_gap(st.sq_sel)}
    shrink = 1 - gap_after["overall"] / gap_before["overall"] if gap_before["overall"] else 0.0
    if selected:
        gaps = _effect_gaps(st.problem, selected, st.fitted, features)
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
                    for r in st.ranking],
        "effects": ([e.name for e in selected] if not partial else []) or ["unexplained"],
        "partial_effects": partial,
        "parameters": st.fitted,
        "gap_after": _rounded(gap_after) if selected else _rounded(gap_before),
        "shrink_fraction": round(shrink, 4) if selected else 0.0,
        "uncertainty": {"gap_before_90": interval90(b), "gap_after_90": interval90(a),
                        "shrink_fraction_90": interval90(s), "bootstrap": BOOTSTRAP,
                        "over": "runs", "parameters_90": intervals},
        "significant_gap": st.significant_gap,
        "tolerance": st.tolerance_info,
        "runs": [f.name for f in features],
        "folds": [[features[i].name for i in fold] for fold in st.folds],
        "warnings": st.warnings,
        "data_quality": st.data_quality,
    }
    if not selected or partial:  # a delay only where no effect explains the gap
        delay = find_delay(features, lambda feats: st.problem.predictions(st.all_idx, []))
        st.faults += [delay] if delay is not None else []
    result["measurement_faults"] = [f.to_dict() for f in st.faults]
    if st.faults:
        result["warnings"] = [fault_text(f) for f in result["measurement_faults"]] \
            + result["warnings"]
    if st.screen is not None:
        result["parameter_screen"] = st.screen
        result["parameter_screen_skipped"] = st.screen_skipped
    return result


def _rounded(d):
    return {k: round(float(v), 5) for k, v in d.items()}


def _change(pred_full, pred_rest):
    """How much an effect changes the predictions: ``({channel: largest change},
    {channel: {run: change}})``, a change being the larger of the order-1 |log ratio| and
    the order-2 difference relative to the order-1 amplitude."""
    chans, per_run = {}, {}
    for i, (pf, pr) in enumerate(zip(pred_full, pred_rest, strict=True)):
        for c in pf:
            a, b = pf[c][1], pr[c][1]
            d = abs(np.log(a / b)) if abs(a) > 0 and abs(b) > 0 else 0.0
            size = max(d, abs(pf[c][2] - pr[c][2]) / max(abs(a), 1e-30))
            chans[c] = max(chans.get(c, 0.0), size)
            per_run.setdefault(c, {})[i] = size
    return chans, per_run


def ranked_channels(sizes, rel=1e-9):
    """Channels by decreasing size; sizes equal to ``rel`` (channels one rigid link moves
    alike, e.g. pinion, rack and the right tie rod) keep the model's channel order, not
    the order a file format's 1e-12 rounding gives them."""
    order = sorted(sizes, key=lambda c: -sizes[c])
    out, group = [], []
    for c in order:
        if group and sizes[c] < (1 - rel) * sizes[group[0]]:
            out += sorted(group, key=list(sizes).index)
            group = []
        group.append(c)
    return out + sorted(group, key=list(sizes).index)


def _moves_a_channel(problem, effects, x):
    """Whether the last of ``effects`` (at the unit-scaled ``x`` of them all) changes some
    channel of some run by more than ``GAP_FLOOR``: the size an effect needs to be reported
    anywhere (:func:`_effect_gaps`), so a selected effect always has a channel."""
    full = problem.combo([(e, {}) for e in effects], x)
    idx = list(range(len(problem.features)))
    chans, _ = _change(problem.predictions(idx, full), problem.predictions(idx, full[:-1]))
    return max(chans.values(), default=0.0) > GAP_FLOOR


def _effect_gaps(problem, selected, fitted, features):
    """Where each selected effect acts: channels and speeds where removing it changes the
    prediction by more than the gap floor."""
    full = [(e, fitted.get(e.name, e.synth_magnitude)) for e in selected]
    idx = list(range(len(features)))
    pred_full = problem.predictions(idx, full)
    out = []
    for k, eff in enumerate(selected):
        rest = full[:k] + full[k + 1:]
        chans, per_run = _change(pred_full, problem.predictions(idx, rest))
        ranked = [c for c in ranked_channels(chans) if chans[c] > GAP_FLOOR]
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
            # ties (an effect equal at every speed, e.g. a gauge gain) to the first run, not
            # to whichever 1e-16 rounding favours (a file format's resampling moved it)
            peak = min(i for i in top if top[i] >= (1 - 1e-9) * peak)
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
