"""Test planning: which runs to measure next (``diagnose --suggest N``) or first (``plan``).

A test can do a finite set of runs (:class:`TestPlan`): road (or shop) runs at the speeds of
a test plan with standard wheel weights on the left rim, the right rim or both, and modal
shaker runs at a frequency and force. Each candidate explanation of the gap (a set of
effects with fitted parameters, or the nominal model ``"none"``) predicts every such run
through the forward model (linear-model phasors, cached linearisations; no time domain).
docs/gap.md "Which run next" has the method, the keys and the measurements.

Separation of candidates ``a``, ``b`` on a run, over the channels ``C`` it would use (its
nominal order-1 amplitude above 10 x the noise, the diagnosis's threshold):

* ``expected_separation`` (reported; in units of the measurement noise):
  ``sqrt(sum_{c in C, k in (1, 2)} |p_a[c][k] - p_b[c][k]|^2 / sigma_c^2)``, ``p`` the
  predicted phasors (SI, through the sensor models) under each candidate with its fitted
  parameters, ``sigma_c`` the standard error of a fitted phasor of channel ``c`` (the median
  over the present runs, else the sensor model's rms x ``sqrt(2 / samples)`` of a 3 s record
  at 1 kHz less the 0.5 s settle);
* ``expected_separation_fit`` (what the choice uses): the difference weighted as the
  diagnosis's fit weighs residuals (order 1 as the complex log ratio over
  ``hypot(sigma / |p|, floor)``, order 2 relative to order 1), ``floor`` the larger of
  ``FIT_FLOOR`` and the best candidate's held-out gap; each component's variance raised by
  what the nominal model's nuisance (synth-measured's 3 % scatter, :func:`nuisance_hooks`)
  moves it; mean over channels; and what is left after a refit: with a's predictions as
  the truth, what b cannot take up with its own parameters (linearised least squares, prior
  ``PRIOR_STD`` of the bounds), and the other way round, averaged (separation.py).

Both-rim runs: the right wheel's mark offset is logged, not set, so their separations are
averaged over four offsets (0, 90, 180, 270 deg; the friction state at offset 0) and the
phasing is immaterial (the first of the plan is written).

Choice (greedy, each run given the present runs and the suggestions before it): the
least-squares terms accumulate over runs; a run's score is the drop of the summed pairwise
confusion bound ``sum_ab Phi(-d_ab / 2)`` (the Bayes error of two Gaussian hypotheses at
distance ``d_ab``: it goes first to the pairs left least separated) plus :data:`D_WEIGHT` x
the D-optimal gain on the narrowed effects' parameters (the rise of ``0.5 log det F / p``,
``F`` their Gauss-Newton information, unit scale, prior included). ``F^-1`` gives the
parameters' standard deviations before and after each suggestion (``narrows``).
"""

import dataclasses as dc
import math
from types import SimpleNamespace

import numpy as np
from scipy.special import ndtr

from nibble_drake.analysis.gap.fit.weights import FIT_FLOOR, usable
from nibble_drake.analysis.gap.io.specs import RunSpec, spec_run
from nibble_drake.analysis.gap.model.effects import EFFECTS, effect_by_name
from nibble_drake.analysis.gap.model.forward import MODEL_OUTPUTS, ForwardModel, combine
from nibble_drake.analysis.gap.model.param_effects import effect_named
from nibble_drake.analysis.gap.model.scaling import unit_of_combo
from nibble_drake.analysis.gap.plan import separation as sep
from nibble_drake.analysis.gap.plan.separation import (
    NUISANCE_SCALE,
    PRIOR_STD,
    nuisance_hooks,
    separation,
)
from nibble_drake.errors import InputError
from nibble_drake.params import SensorParams
from nibble_drake.systems.sensors import CHANNEL_SENSORS, sensor_model

__all__ = ["CLOSE_RATIO", "D_WEIGHT", "NUISANCE_SCALE", "TestPlan", "candidates_of", "choose_runs",
           "first_plan", "nuisance_hooks", "phasor_noise", "separation", "suggest_runs"]

CLOSE_RATIO = 1.5
"""A ranked single effect is a candidate when its held-out gap is within this factor of
the best-ranked one's (at most :data:`MAX_SINGLE` of them)."""
MAX_SINGLE = 4
D_WEIGHT = 0.05
"""Weight of the D-optimal gain (nats per parameter) against the drop of the confusion
bound (a probability summed over pairs) in a run's score."""
OFFSETS = np.radians([0.0, 90.0, 180.0, 270.0])
"""Mark offsets (rad) over which a both-rim run's separation is averaged."""
RECORD_S, SETTLE_S, RATE_HZ = 3.0, 0.5, 1000.0
"""Record length (s), settle (s) and sample rate (Hz) of a planned run (sensor-model noise)."""


@dc.dataclass(frozen=True)
class TestPlan:
    """The runs a test can do (the candidate grid of the choice).

    Attributes:
        speeds_mph: road/shop speeds (mph).
        masses_g: standard wheel weights (g).
        phasings_deg: right-rim weight angle (deg) when both rims carry a weight (the left
            one at 0); with the unknown mark offset averaged out only the first is used.
        configurations: which rims carry a weight: ``"L"``, ``"R"``, ``"LR"``.
        tests: rolling tests (``"road"``, ``"shop"``).
        modal_hz: shaker frequencies (Hz) of modal runs (empty: none).
        modal_force_N: shaker force amplitudes (N).
        rig: modal rig (None = the default ``steering``).
    """

    speeds_mph: tuple = tuple(float(s) for s in np.arange(55.0, 85.01, 2.5))
    masses_g: tuple = (10.0, 20.0, 28.0, 40.0, 60.0)
    phasings_deg: tuple = (180.0, 0.0, 90.0)
    configurations: tuple = ("L", "R", "LR")
    tests: tuple = ("road",)
    modal_hz: tuple = tuple(float(f) for f in np.arange(10.0, 20.01, 0.5))
    modal_force_N: tuple = (50.0, 100.0)
    rig: str | None = None

    def specs(self):
        """Every run of the plan as a :class:`~nibble_drake.analysis.gap.checks.synth.RunSpec`."""
        out = []
        for test in self.tests:
            for s in self.speeds_mph:
                for m in self.masses_g:
                    for conf in self.configurations:
                        if conf == "L":
                            w = (("left", m, 0.0),)
                        elif conf == "R":
                            w = (("right", m, 0.0),)
                        else:
                            w = (("left", m, 0.0), ("right", m, self.phasings_deg[0]))
                        out.append(RunSpec(test, float(s), w))
        for f in self.modal_hz:
            for force in self.modal_force_N:
                out.append(RunSpec("modal", None, (), (float(f), float(force)), self.rig))
        return out

    def contains(self, spec):
        """True when ``spec`` (a RunSpec) is a run of this plan."""
        return spec in self.specs()

    def to_dict(self):
        return {"speeds_mph": list(self.speeds_mph), "masses_g": list(self.masses_g),
                "phasings_deg": list(self.phasings_deg),
                "configurations": list(self.configurations), "tests": list(self.tests),
                "modal_hz": list(self.modal_hz), "modal_force_N": list(self.modal_force_N),
                "rig": self.rig}


def run_of(spec):
    """A metadata-only :class:`Run` of a RunSpec (what the forward model needs)."""
    return spec_run(spec, "planned", RATE_HZ)


def phasor_noise(features=None, sensors=None, channels=None):
    """Standard error (SI) of a fitted order phasor per channel: the median over the runs'
    ``features`` noise, else the sensor model's rms noise x sqrt(2 / samples)."""
    sensors = sensors if sensors is not None else SensorParams()
    n = (RECORD_S - SETTLE_S) * RATE_HZ
    out = {}
    for c in channels or MODEL_OUTPUTS:
        vals = [f.noise[c][1] for f in features or () if c in f.noise]
        if vals:
            out[c] = float(np.median(vals))
        else:
            out[c] = sensor_model(CHANNEL_SENSORS[c], sensors)[3] * math.sqrt(2.0 / n)
    # a noise-free channel would make every difference infinite: one part in 1e12 of SI
    return {c: max(v, 1e-12) for c, v in out.items()}


@dc.dataclass
class Candidate:
    """One explanation: ``name`` (effects joined by ``+``, or ``"none"``), ``combo``
    ``[(effect, values)]`` and where it came from."""

    name: str
    combo: list
    origin: str
    heldout_gap: float | None = None

    def to_dict(self):
        return {"name": self.name, "origin": self.origin,
                "parameters": {e.name: {p: round(float(v[p]), 6) for p in e.parameters}
                               for e, v in self.combo},
                "heldout_gap_after": self.heldout_gap}


def candidates_of(diagnosis):
    """The candidates a :class:`~nibble_drake.analysis.gap.fit.diagnose.Diagnosis` leaves
    open: the selection (fitted on all runs), the nominal (``"none"``, standing for
    "unexplained"), and the ranked single effects whose held-out gaps are within
    :data:`CLOSE_RATIO` of the best (cross-validated parameters), the runner-up always
    among them."""
    result = diagnosis.result
    selected, fitted = diagnosis.selected, diagnosis.fitted
    out = [Candidate("none", [], "nominal", result["gap_before"]["overall"])]
    names = set()
    if selected and all(e.name in fitted for e in selected):
        name = "+".join(e.name for e in selected)
        out.append(Candidate(name, [(e, dict(fitted[e.name])) for e in selected], "selected",
                             result["gap_after"]["overall"]))
        names.add(name)
    ranking = result.get("ranking") or []
    if ranking:
        best = ranking[0]["heldout_gap_after"]
        k = 0
        for i, r in enumerate(ranking):
            if k >= MAX_SINGLE:
                break
            close = r["heldout_gap_after"] <= CLOSE_RATIO * best
            if r["effect"] in names or not (close or i <= 1):
                continue
            eff = effect_named(r["effect"])  # a param:NAME candidate too
            out.append(Candidate(r["effect"], [(eff, dict(r["parameters"]))], "ranked",
                                 r["heldout_gap_after"]))
            names.add(r["effect"])
            k += 1
    return out


class _Planner:
    """Predictions of every plan run under every candidate, with the pairwise separations
    and the parameters' information per run."""

    def __init__(self, forward, candidates, plan, noise, channels, *, narrow=None,
                 nuisance=True, floor=FIT_FLOOR, prior_std=None, progress=None):
        self.forward = forward
        self.candidates = candidates
        self.specs = plan.specs()
        self.noise = noise
        self.channels = channels
        self.pairs = [(i, j) for i in range(len(candidates)) for j in range(i + 1,
                                                                          len(candidates))]
        # index of the candidate whose parameters are narrowed (D-optimal), or None
        self.narrow = narrow
        say = progress or (lambda _m: None)
        self.hooks = nuisance_hooks() if nuisance else []
        self.floor = floor
        self.sizes = [len(unit_of_combo(c.combo)) for c in candidates]
        prior_std = PRIOR_STD if prior_std is None else prior_std
        self.pair_sizes = [(self.sizes[i], self.sizes[j]) for i, j in self.pairs]
        self.priors = [sep.prior(self.sizes[i], self.sizes[j], sep.n_nuis(self.hooks), prior_std)
                       for i, j in self.pairs]
        self.terms = []
        n = len(self.specs)
        self.pure = np.zeros((n, len(self.pairs)))
        self.fit = np.zeros((n, len(self.pairs)))
        self.used = []
        p = 0 if narrow is None else len(unit_of_combo(candidates[narrow].combo))
        self.info = np.zeros((n, p, p))
        for k, spec in enumerate(self.specs):
            if k % 50 == 0:
                say(f"suggest: predicting plan run {k + 1}/{n} under {len(candidates)} "
                    "candidates")
            self._one(k, spec)

    def predictions(self, spec, combo, core_hook=None):
        """Predictions of a plan run under ``combo``: a list (one per mark offset for a
        both-rim run, else one)."""
        run = run_of(spec)
        both = len({w for w, _, _ in spec.weights}) == 2
        if not both:
            return [self.forward.predict(run, effects=combo, channels=self.channels,
                                         core_hook=core_hook)]
        parts = self.forward.predict(run, effects=combo, channels=self.channels, parts=True,
                                     core_hook=core_hook)
        return [combine(parts, np.exp(1j * d)) for d in OFFSETS]

    def _one(self, k, spec):
        preds = [self.predictions(spec, c.combo) for c in self.candidates]
        nominal = preds[0] if self.candidates[0].name == "none" else \
            self.predictions(spec, [])
        used = [c for c in self.channels
                if usable(np.mean([abs(p[c][1]) for p in nominal]), self.noise[c])]
        self.used.append(used)
        if not used:
            self.terms.append(None)
            return
        for q, (i, j) in enumerate(self.pairs):
            self.pure[k, q] = np.mean([separation(a, b, self.noise, used, self.floor)[0]
                                       for a, b in zip(preds[i], preds[j], strict=True)])
        shifted = [self.predictions(spec, [], core_hook=h) for h in self.hooks]
        jacs = [sep.jacobians(lambda combo: self.predictions(spec, combo), c.combo, used,
                           self.noise, self.floor, base=pr) if c.combo else None
                for c, pr in zip(self.candidates, preds, strict=True)]
        terms = sep.pair_terms(preds, nominal, shifted, jacs, self.noise, used, self.floor,
                            self.pairs, self.sizes, sep.n_nuis(self.hooks))
        self.terms.append(terms)
        for q, t in enumerate(terms):
            self.fit[k, q] = sep.distance(t, self.priors[q], *self.pair_sizes[q])
        if self.narrow is not None:
            self.info[k] = sep.info(jacs[self.narrow], used)


def _present(diagnosis, candidates, noise, narrow, floor=FIT_FLOOR):
    """On the present runs: the pairwise least-squares terms (``separation.pair_terms``,
    summed over runs) and the narrowed candidate's (index ``narrow``) parameter
    information."""
    problem = diagnosis.problem
    features = diagnosis.features
    idx = list(range(len(features)))
    preds = [problem.predictions(idx, c.combo) for c in candidates]
    pairs = [(i, j) for i in range(len(candidates)) for j in range(i + 1, len(candidates))]
    sizes = [len(unit_of_combo(c.combo)) for c in candidates]
    hooks = nuisance_hooks()
    total = None
    info = np.zeros((sizes[narrow],) * 2) if narrow is not None else np.zeros((0, 0))
    for r, f in enumerate(features):
        own = {c: f.noise[c][1] for c in f.noise}
        used = sorted(c for c in problem.mask[r]
                      if usable(f.phasors[c][1], own[c]))
        if not used:
            continue
        nominal = problem.predictions([r], [])
        shifted = []
        if not f.needs_alignment:
            shifted = [[problem.forward.predict(f.run, channels=used, reference=f.reference,
                                                core_hook=h)] for h in hooks]
        jacs = [sep.jacobians(lambda combo, r=r: problem.predictions([r], combo), c.combo,
                           used, own, floor) if c.combo else None for c in candidates]
        terms = sep.pair_terms([[p[r]] for p in preds], nominal, shifted, jacs, own, used, floor,
                            pairs, sizes, sep.n_nuis(hooks))
        total = terms if total is None else [tuple(x + y for x, y in zip(t0, t1, strict=True))
                                             for t0, t1 in zip(total, terms, strict=True)]
        if narrow is not None:
            info = info + sep.info(jacs[narrow], used)
    if total is None:
        m = [sizes[i] + sizes[j] + sep.n_nuis(hooks) for i, j in pairs]
        total = [(0.0, np.zeros(k), np.zeros((k, k))) for k in m]
    return total, info


def _greedy(planner, terms0, info0, n, progress=None):
    """Choose ``n`` plan runs greedily; return the suggestion dicts and the pairwise
    squared distances over the present and the chosen runs."""
    say = progress or (lambda _m: None)
    terms = list(terms0)
    npairs = len(planner.pairs)

    def dist(ts):
        return np.array([sep.distance(t, planner.priors[q], *planner.pair_sizes[q])
                         for q, t in enumerate(ts)])

    s = dist(terms)
    info = np.array(info0, dtype=float)
    p = info.shape[0]
    chosen, out = set(), []
    names = [c.name for c in planner.candidates]
    for step in range(n):
        conf = sep.confusion(s)
        ld = sep.logdet(info)
        best, best_score, best_s = None, -math.inf, None
        for k in range(len(planner.specs)):
            if k in chosen or not planner.used[k]:
                continue
            s_new = dist([sep.add(terms[q], planner.terms[k][q]) for q in range(npairs)])
            score = conf - sep.confusion(s_new)
            if p:
                score += D_WEIGHT * 0.5 * (sep.logdet(info + planner.info[k]) - ld) / p
            if score > best_score + 1e-12:
                best, best_score, best_s = k, score, s_new
        if best is None:
            break
        chosen.add(best)
        k = best
        spec = planner.specs[k]
        drops = [ndtr(-math.sqrt(s[q]) / 2) - ndtr(-math.sqrt(best_s[q]) / 2)
                 for q in range(npairs)]
        order = sorted(range(npairs), key=lambda q: -drops[q])
        separates = []
        for q in order:
            open_pair = ndtr(-math.sqrt(s[q]) / 2) > 0.01
            if drops[q] > 1e-4 and (not separates or (open_pair and
                                                      math.sqrt(planner.fit[k, q]) >= 1.0)):
                separates.append(q)
        if not separates and npairs:  # all resolved: the closest pair left
            separates = [int(np.argmin(best_s))]
        first = separates[0] if separates else None
        entry = {
            "spec": spec.spec(),
            "separates": [[names[planner.pairs[q][0]], names[planner.pairs[q][1]]]
                          for q in separates],
            "expected_separation": (None if first is None else
                                    round(math.sqrt(planner.pure[k, first]), 4)),
            "expected_separation_fit": (None if first is None else
                                        round(math.sqrt(planner.fit[k, first]), 4)),
            "separations": [{"candidates": [names[i], names[j]],
                             "expected_separation": round(math.sqrt(planner.pure[k, q]), 4),
                             "expected_separation_fit": round(math.sqrt(planner.fit[k, q]), 4),
                             "separation_with_previous_fit": round(math.sqrt(best_s[q]), 4)}
                            for q, (i, j) in enumerate(planner.pairs)],
            "channels": list(planner.used[k]),
            "noise": {c: planner.noise[c] for c in planner.used[k]},
            "confusion_before": round(conf, 6),
            "confusion_after": round(sep.confusion(best_s), 6),
        }
        if p:
            combo = planner.candidates[planner.narrow].combo
            before = sep.stds(combo, info)
            after = sep.stds(combo, info + planner.info[k])
            entry["narrows"] = {e: {par: {"std_before": round(before[e][par], 6),
                                          "std_after": round(after[e][par], 6)}
                                    for par in before[e]} for e in before}
        else:
            entry["narrows"] = {}
        out.append(entry)
        say(f"suggest: run {step + 1}/{n}: {entry['spec']}")
        terms = [sep.add(terms[q], planner.terms[k][q]) for q in range(npairs)]
        s = best_s
        info = info + planner.info[k]
    return out, s


def suggest_runs(diagnosis, n, *, plan=None, progress=None):
    """``diagnose --suggest N``: the ``n`` runs of ``plan`` (default :class:`TestPlan`) that
    best separate the candidates a
    :class:`~nibble_drake.analysis.gap.fit.diagnose.Diagnosis` leaves open and narrow the
    selected effects' parameters (module text); the diagnosis's fits, features and forward
    model are reused.

    Returns:
        ``(suggested_runs, basis)``: the list of suggestions (keys ``spec``, ``separates``,
        ``expected_separation``, ``expected_separation_fit``, ``separations``, ``narrows``,
        ``channels``, ``noise``, ``confusion_before``/``after``) and what they were chosen
        on (``candidates``, ``test_plan``, ``narrowed``).
    """
    if int(n) != n or n < 1:
        raise InputError(f"--suggest: expected an integer >= 1, got {n!r}")
    plan = plan or TestPlan()
    problem = diagnosis.problem
    features = diagnosis.features
    forward = problem.forward
    channels = sorted(set().union(*problem.mask))
    noise = phasor_noise(features, forward.sensors, channels)
    cands = candidates_of(diagnosis)
    narrow = None
    sel = [c for c in cands if c.origin == "selected"]
    if sel:
        narrow = cands.index(sel[0])
    elif len(cands) > 1:
        narrow = 1  # the best-ranked effect
    # the data's own misfit level: the best candidate's held-out gap (rms log ratio), when
    # above the fit's floor, is what a difference must beat to move the diagnosis
    fitted = [c.heldout_gap for c in cands if c.name != "none" and c.heldout_gap]
    floor = max([FIT_FLOOR, *fitted[:1]]) if not sel else max(FIT_FLOOR, min(fitted))
    terms0, info0 = _present(diagnosis, cands, noise, narrow, floor)
    planner = _Planner(forward, cands, plan, noise, channels, narrow=narrow, floor=floor,
                       progress=progress)
    runs, s_end = _greedy(planner, terms0, info0, int(n), progress=progress)
    s0 = [sep.distance(t, planner.priors[q], *planner.pair_sizes[q])
          for q, t in enumerate(terms0)]
    extra = [c for c in MODEL_OUTPUTS if c not in channels]
    gains = _channel_gains(forward, cands, runs, channels, extra, terms0, s_end, features,
                           floor, planner) if runs and extra else []
    basis = {"candidates": [c.to_dict() for c in cands], "test_plan": plan.to_dict(),
             "floor": round(floor, 5),
             "narrowed": [] if narrow is None else [e.name for e, _ in cands[narrow].combo],
             "present_separation_fit": {f"{cands[i].name}|{cands[j].name}":
                                        round(math.sqrt(s0[q]), 4)
                                        for q, (i, j) in enumerate(planner.pairs)},
             "suggested_channels": gains}
    return runs, basis


CHANNEL_GAIN_MIN = 0.01
"""Smallest drop of the summed confusion bound for an unlogged channel to be suggested."""


def _channel_gains(forward, cands, runs, channels, extra, terms0, base, features, floor,
                   planner):
    """Unlogged channels that would settle more if the suggested ``runs`` also logged them:
    per channel ``c`` of ``extra``, the summed confusion bound after the present runs and
    the suggested ones with ``c`` added to their channels (noise: the sensor model's),
    against the same without it (``base``: the pairwise squared distances the greedy
    choice ended with). Best first, those
    that lower it by at least :data:`CHANNEL_GAIN_MIN`: ``channel``, ``confusion_without``,
    ``confusion_with``, ``separates`` (the pair whose confusion drops most)."""
    from nibble_drake.analysis.gap.io.specs import parse_runs

    specs = [parse_runs(r["spec"])[0] for r in runs]
    sub = SimpleNamespace(specs=lambda: specs)  # a "plan" of the suggested runs only
    noise = phasor_noise(features, forward.sensors, list(channels) + list(extra))
    names = [c.name for c in cands]

    def after(chans):
        p = _Planner(forward, cands, sub, noise, chans, floor=floor)
        terms = list(terms0)
        for t in p.terms:
            if t is not None:
                terms = [sep.add(a, b) for a, b in zip(terms, t, strict=True)]
        return np.array([sep.distance(t, planner.priors[q], *planner.pair_sizes[q])
                         for q, t in enumerate(terms)])

    c0 = sep.confusion(base)
    out = []
    for c in extra:
        s1 = after(list(channels) + [c])
        c1 = sep.confusion(s1)
        if c0 - c1 >= CHANNEL_GAIN_MIN:
            drops = ndtr(-np.sqrt(base) / 2) - ndtr(-np.sqrt(s1) / 2)
            i, j = planner.pairs[int(np.argmax(drops))]
            out.append({"channel": c, "confusion_without": round(c0, 6),
                        "confusion_with": round(c1, 6), "separates": [names[i], names[j]]})
    return sorted(out, key=lambda g: g["confusion_with"])


def choose_runs(forward, candidates, n, *, plan=None, noise=None, channels=None,
                refit=False, progress=None):
    """The greedy choice of ``n`` runs of ``plan`` among explicit ``candidates``
    (``{name: [(effect, values)]}``, ``"none"`` = ``[]``) from zero separation, with
    ``noise`` (``{channel: SI}``, default the sensor model's :func:`phasor_noise`) on
    ``channels`` (default all the model predicts). The candidates' parameters are held at
    the given values (each is a hypothesis at that size) unless ``refit``. Returns
    ``(suggested_runs, planner)``."""
    plan = plan or TestPlan()
    cands = [c if isinstance(c, Candidate) else Candidate(c, list(candidates[c]), "given")
             for c in candidates]
    channels = sorted(channels or MODEL_OUTPUTS)
    noise = noise or phasor_noise(None, forward.sensors, channels)
    planner = _Planner(forward, cands, plan, noise, channels,
                       prior_std=PRIOR_STD if refit else 1e-4, progress=progress)
    zero = [(0.0, np.zeros(len(pr)), np.zeros((len(pr), len(pr)))) for pr in planner.priors]
    runs, s = _greedy(planner, zero, np.zeros((0, 0)), int(n), progress=progress)
    planner.accumulated = s
    return runs, planner


def first_plan(vehicle, n, *, plan=None, effects=None, forward=None, progress=None):
    """``nibble-drake plan``: before any run, the ``n`` runs of ``plan`` that best separate
    the library's effects (each at its typical visible size, ``synth_magnitude``) and the
    nominal from each other on this vehicle: the greedy choice from zero separation (it
    raises the least separated pairs first), noise from the sensor model."""
    plan = plan or TestPlan()
    forward = forward or ForwardModel(vehicle)
    names = list(effects or EFFECTS)
    cands = {"none": []}
    for nm in names:
        eff = effect_by_name(nm)
        cands[nm] = [(eff, dict(eff.synth_magnitude))]
    runs, planner = choose_runs(forward, cands, n, plan=plan, progress=progress)
    s = planner.accumulated
    least = int(np.argmin(s)) if len(s) else None
    names = [c.name for c in planner.candidates]
    return {"suggested_runs": runs, "candidates": [c.to_dict() for c in planner.candidates],
            "test_plan": plan.to_dict(),
            "least_separated": None if least is None else {
                "candidates": [names[planner.pairs[least][0]], names[planner.pairs[least][1]]],
                "expected_separation_fit": round(math.sqrt(s[least]), 4)},
            "confusion_after": round(sep.confusion(s), 6)}
