"""Test planning: which runs to measure next (``diagnose --suggest N``) or first (``plan``).

A test can do a finite set of runs (:class:`TestPlan`): road (or shop) runs at the speeds of
a test plan with standard wheel weights on the left rim, the right rim or both (at a chosen
phasing), and modal shaker runs at a frequency and force. Each candidate explanation of the
gap (a set of effects with fitted parameters, or the nominal model ``"none"``) predicts
every such run through the forward model (linear-model phasors; no time domain). A run
*separates* two candidates when their predictions differ by much more than the
measurement noise of the channels.

Separation of candidates ``a``, ``b`` on a run (one run, the channels ``C`` a run would log
and use, order 1 and 2):

* ``expected_separation`` (reported; in units of the measurement noise):
  ``sqrt(sum_{c in C, k in (1, 2)} |p_a[c][k] - p_b[c][k]|^2 / sigma_c^2)`` with ``p`` the
  forward model's predicted phasors (SI, through the sensor models) under each candidate
  with its fitted parameters and ``sigma_c`` the standard error of a fitted phasor of
  channel ``c`` (the median over the present runs, else the sensor model's rms noise x
  ``sqrt(2 / samples)`` of a 3 s record at 1 kHz less the 0.5 s settle);
* ``expected_separation_fit`` (used for the choice): the same distance measured the way the
  diagnosis's fit weighs residuals: order 1 as the complex log ratio over
  ``hypot(sigma_c / |p|, FIT_FLOOR)``, order 2 relative to order 1 over
  ``hypot(sigma_c / |p|, FIT_FLOOR_2)``; the 3 % floor stands for the nuisance (parameter
  scatter, sensor gains) that pure noise does not cover.

A channel counts when its nominal order-1 prediction is above 10 x its noise (the
diagnosis's use threshold). Runs with weights on both rims: the right wheel's mark offset
is not chosen by the test (it is logged, not set), so their separations are averaged over
four offsets (0, 90, 180, 270 deg; the friction state at offset 0); their phasing is then
immaterial and the first phasing of the plan is written.

Choice (greedy, each next run given the present runs and the suggestions before it): the
pairwise fit separations accumulate as squared distances ``S_ab`` over runs (the present
runs included), and a run's score is the drop of the summed pairwise confusion bound
``sum_ab Phi(-sqrt(S_ab) / 2)`` (the Bayes error of two Gaussian hypotheses at Mahalanobis
distance ``sqrt(S_ab)``), which goes first to the pairs the runs leave least separated,
plus :data:`D_WEIGHT` x the D-optimal gain on the selected effects' parameters: the rise
of ``0.5 log det F / p`` with ``F`` the Gauss-Newton information of the parameters (unit
scale, the fit's weights) over the runs. The covariance ``F^-1`` gives the parameters'
standard deviations before and after each suggestion (``narrows``).
"""

import dataclasses as dc
import math

import numpy as np
from scipy.special import ndtr

from nibble_drake.analysis.gap.diagnose import FIT_FLOOR, FIT_FLOOR_2
from nibble_drake.analysis.gap.effects import EFFECTS, effect_by_name
from nibble_drake.analysis.gap.forward import MODEL_OUTPUTS, ForwardModel, combine
from nibble_drake.analysis.gap.runs import Imbalance, Run, Shaker
from nibble_drake.analysis.gap.synth import RunSpec
from nibble_drake.errors import InputError
from nibble_drake.params import SensorParams
from nibble_drake.systems.sensors import CHANNEL_SENSORS, sensor_model

__all__ = ["CLOSE_RATIO", "D_WEIGHT", "TestPlan", "candidates_of", "first_plan",
           "phasor_noise", "separation", "suggest_runs"]

CLOSE_RATIO = 1.5
"""A ranked single effect is a candidate when its held-out gap is within this factor of
the best-ranked one's (at most :data:`MAX_SINGLE` of them)."""
MAX_SINGLE = 4
D_WEIGHT = 0.05
"""Weight of the D-optimal gain (nats per parameter) against the drop of the confusion
bound (a probability summed over pairs) in a run's score."""
OFFSETS = np.radians([0.0, 90.0, 180.0, 270.0])
"""Mark offsets (rad) over which a both-rim run's separation is averaged."""
USE_FACTOR = 10.0
"""A channel is used when its nominal order-1 amplitude exceeds this x its noise."""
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
        """Every run of the plan as a :class:`~nibble_drake.analysis.gap.synth.RunSpec`."""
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
    if spec.test == "modal":
        f, force = spec.shaker
        return Run(name="planned", test="modal", sample_rate_hz=RATE_HZ, time=np.arange(2.0),
                   channels={}, shaker=Shaker(force, f), rig=spec.rig)
    return Run(name="planned", test=spec.test, sample_rate_hz=RATE_HZ, time=np.arange(2.0),
               channels={}, speed_mph=spec.speed_mph,
               imbalance=[Imbalance(w, m, a) for w, m, a in spec.weights])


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
    return out


def separation(pa, pb, noise, channels):
    """(expected_separation, expected_separation_fit) squared, of two predictions
    ``{channel: {1: complex, 2: complex}}`` over ``channels`` (see the module text)."""
    pure = fit = 0.0
    for c in channels:
        s = noise[c]
        a1, b1 = pa[c][1], pb[c][1]
        pure += (abs(a1 - b1) ** 2 + abs(pa[c][2] - pb[c][2]) ** 2) / s**2
        ma, mb = abs(a1), abs(b1)
        if ma > 0 and mb > 0:
            rel = s / math.sqrt(ma * mb)
            fit += abs(np.log(a1 / b1)) ** 2 / (rel**2 + FIT_FLOOR**2)
            fit += abs(pa[c][2] - pb[c][2]) ** 2 / (ma * mb) / (rel**2 + FIT_FLOOR_2**2)
        elif ma > 0 or mb > 0:
            fit += 1.0 / FIT_FLOOR**2  # one of them predicts nothing here
    return pure, fit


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


def candidates_of(result):
    """The candidates a diagnosis leaves open: the selection (fitted on all runs), the
    nominal (``"none"``, standing for "unexplained"), and the ranked single effects whose
    held-out gaps are within :data:`CLOSE_RATIO` of the best (cross-validated parameters),
    the runner-up always among them."""
    internal = result["_internal"]
    selected, fitted = internal["selected"], internal["fitted"]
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
            eff = EFFECTS[r["effect"]]
            out.append(Candidate(r["effect"], [(eff, dict(r["parameters"]))], "ranked",
                                 r["heldout_gap_after"]))
            names.add(r["effect"])
            k += 1
    return out


class _Planner:
    """Predictions of every plan run under every candidate, with the pairwise separations
    and the parameters' information per run."""

    def __init__(self, forward, candidates, plan, noise, channels, *, narrow=None,
                 progress=None):
        self.forward = forward
        self.candidates = candidates
        self.specs = plan.specs()
        self.noise = noise
        self.channels = channels
        self.pairs = [(i, j) for i in range(len(candidates)) for j in range(i + 1,
                                                                          len(candidates))]
        self.narrow = narrow  # [(effect, values)] whose parameters are narrowed, or None
        say = progress or (lambda _m: None)
        n = len(self.specs)
        self.pure = np.zeros((n, len(self.pairs)))
        self.fit = np.zeros((n, len(self.pairs)))
        self.used = []
        p = sum(len(e.parameters) for e, _ in narrow or ())
        self.info = np.zeros((n, p, p))
        for k, spec in enumerate(self.specs):
            if k % 50 == 0:
                say(f"suggest: predicting plan run {k + 1}/{n} under {len(candidates)} "
                    "candidates")
            self._one(k, spec)

    def predictions(self, spec, combo):
        """Predictions of a plan run under ``combo``: a list (one per mark offset for a
        both-rim run, else one)."""
        run = run_of(spec)
        both = len({w for w, _, _ in spec.weights}) == 2
        if not both:
            return [self.forward.predict(run, effects=combo, channels=self.channels)]
        parts = self.forward.predict(run, effects=combo, channels=self.channels, parts=True)
        return [combine(parts, np.exp(1j * d)) for d in OFFSETS]

    def _one(self, k, spec):
        preds = [self.predictions(spec, c.combo) for c in self.candidates]
        nominal = preds[0] if self.candidates[0].name == "none" else \
            self.predictions(spec, [])
        used = [c for c in self.channels
                if np.mean([abs(p[c][1]) for p in nominal]) > USE_FACTOR * self.noise[c]]
        self.used.append(used)
        for q, (i, j) in enumerate(self.pairs):
            vals = [separation(a, b, self.noise, used)
                    for a, b in zip(preds[i], preds[j], strict=True)]
            self.pure[k, q] = np.mean([v[0] for v in vals])
            self.fit[k, q] = np.mean([v[1] for v in vals])
        if self.narrow and used:
            J = self.jacobian(spec, used)
            self.info[k] = J.T @ J

    def jacobian(self, spec, used):
        """Weighted residual Jacobian (rows: channels x re/im x offsets; columns: unit-scaled
        parameters of ``narrow``) of a plan run, by central differences."""
        return _jacobian(self.forward, lambda combo: self.predictions(spec, combo),
                         self.narrow, used, self.noise)


def _unit_combo(narrow, x):
    out, k = [], 0
    for eff, values in narrow:
        vals = dict(values)
        for p in eff.parameters:
            lo, hi = eff.bounds[p]
            vals[p] = lo + float(x[k]) * (hi - lo)
            k += 1
        out.append((eff, vals))
    return out


def _unit_x(narrow):
    x = []
    for eff, values in narrow:
        for p in eff.parameters:
            lo, hi = eff.bounds[p]
            x.append((values[p] - lo) / (hi - lo))
    return np.clip(np.array(x, dtype=float), 0.0, 1.0)


STEP = 0.01
"""Finite-difference step of the parameters' Jacobian (unit scale)."""


def _jacobian(forward, predict, narrow, used, noise):
    """Rows: for each prediction (offset) and used channel, Re/Im of d log p1 / dx x the
    fit weight (order 2 likewise, relative to |p1|); columns: unit-scaled parameters."""
    x0 = _unit_x(narrow)
    base = predict(_unit_combo(narrow, x0))
    cols = []
    for i in range(len(x0)):
        lo, hi = max(x0[i] - STEP, 0.0), min(x0[i] + STEP, 1.0)
        xa, xb = x0.copy(), x0.copy()
        xa[i], xb[i] = lo, hi
        pa, pb = predict(_unit_combo(narrow, xa)), predict(_unit_combo(narrow, xb))
        col = []
        for p0, a, b in zip(base, pa, pb, strict=True):
            for c in used:
                m = abs(p0[c][1])
                if m == 0 or abs(a[c][1]) == 0 or abs(b[c][1]) == 0:
                    col += [0.0] * 4
                    continue
                rel = noise[c] / m
                d1 = np.log(b[c][1] / a[c][1]) / (hi - lo) / math.hypot(rel, FIT_FLOOR)
                d2 = (b[c][2] - a[c][2]) / m / (hi - lo) / math.hypot(rel, FIT_FLOOR_2)
                col += [d1.real, d1.imag, d2.real, d2.imag]
        cols.append(col)
    J = np.array(cols, dtype=float).T
    return J / math.sqrt(len(base))  # offsets averaged


def _present(result, candidates, noise, narrow):
    """Pairwise fit separations (squared) of the candidates on the present runs, and the
    parameters' information there."""
    internal = result["_internal"]
    problem = internal["problem"]
    features = internal["features"]
    idx = list(range(len(features)))
    preds = [problem.predictions(idx, c.combo) for c in candidates]
    pairs = [(i, j) for i in range(len(candidates)) for j in range(i + 1, len(candidates))]
    s0 = np.zeros(len(pairs))
    p = len(_unit_x(narrow)) if narrow else 0
    info = np.zeros((p, p))
    for r, f in enumerate(features):
        own = {c: f.noise[c][1] for c in f.noise}
        used = sorted(c for c in problem.mask[r]
                      if abs(f.phasors[c][1]) > USE_FACTOR * own[c])
        for q, (i, j) in enumerate(pairs):
            s0[q] += separation(preds[i][r], preds[j][r], own, used)[1]
        if narrow and used:
            J = _jacobian(problem.forward, lambda combo, r=r: problem.predictions([r], combo),
                          narrow, used, own)
            info += J.T @ J
    return s0, info


def _confusion(s):
    return float(np.sum(ndtr(-np.sqrt(np.maximum(s, 0.0)) / 2.0)))


def _logdet(info):
    p = info.shape[0]
    if p == 0:
        return 0.0
    sign, val = np.linalg.slogdet(info + 1e-6 * np.eye(p))
    return float(val) if sign > 0 else -1e300


def _stds(narrow, info):
    """Standard deviations (physical units) of the parameters from the information."""
    p = info.shape[0]
    cov = np.linalg.pinv(info + 1e-9 * np.eye(p))
    out, k = {}, 0
    for eff, _ in narrow:
        d = out.setdefault(eff.name, {})
        for par in eff.parameters:
            lo, hi = eff.bounds[par]
            d[par] = float(math.sqrt(max(cov[k, k], 0.0)) * (hi - lo))
            k += 1
    return out


def _greedy(planner, s0, info0, n, progress=None):
    """Choose ``n`` plan runs greedily; return the suggestion dicts and the accumulated
    pairwise fit separations (squared)."""
    say = progress or (lambda _m: None)
    s = np.array(s0, dtype=float)
    info = np.array(info0, dtype=float)
    p = info.shape[0]
    chosen, out = set(), []
    names = [c.name for c in planner.candidates]
    for step in range(n):
        conf = _confusion(s)
        ld = _logdet(info)
        best, best_score = None, -math.inf
        for k in range(len(planner.specs)):
            if k in chosen or not planner.used[k]:
                continue
            score = conf - _confusion(s + planner.fit[k])
            if p:
                score += D_WEIGHT * 0.5 * (_logdet(info + planner.info[k]) - ld) / p
            if score > best_score + 1e-12:
                best, best_score = k, score
        if best is None:
            break
        chosen.add(best)
        k = best
        spec = planner.specs[k]
        drops = [ndtr(-math.sqrt(s[q]) / 2) - ndtr(-math.sqrt(s[q] + planner.fit[k, q]) / 2)
                 for q in range(len(planner.pairs))]
        order = sorted(range(len(planner.pairs)), key=lambda q: -drops[q])
        separates = []
        for q in order:
            open_pair = ndtr(-math.sqrt(s[q]) / 2) > 0.01
            if drops[q] > 1e-4 and (not separates or (open_pair and
                                                      math.sqrt(planner.fit[k, q]) >= 2.0)):
                separates.append(q)
        if not separates and planner.pairs:  # all resolved: the closest pair left
            separates = [int(np.argmin(s))]
        entry = {
            "spec": spec.spec(),
            "separates": [[names[planner.pairs[q][0]], names[planner.pairs[q][1]]]
                          for q in separates],
            "expected_separation": (round(math.sqrt(planner.pure[k, separates[0]]), 4)
                                    if separates else None),
            "expected_separation_fit": (round(math.sqrt(planner.fit[k, separates[0]]), 4)
                                        if separates else None),
            "separations": [{"candidates": [names[i], names[j]],
                             "expected_separation": round(math.sqrt(planner.pure[k, q]), 4),
                             "expected_separation_fit": round(math.sqrt(planner.fit[k, q]), 4)}
                            for q, (i, j) in enumerate(planner.pairs)],
            "channels": list(planner.used[k]),
            "noise": {c: planner.noise[c] for c in planner.used[k]},
            "confusion_before": round(conf, 6),
            "confusion_after": round(_confusion(s + planner.fit[k]), 6),
        }
        if p:
            before = _stds(planner.narrow, info)
            after = _stds(planner.narrow, info + planner.info[k])
            entry["narrows"] = {e: {par: {"std_before": round(before[e][par], 6),
                                          "std_after": round(after[e][par], 6)}
                                    for par in before[e]} for e in before}
        else:
            entry["narrows"] = {}
        out.append(entry)
        say(f"suggest: run {step + 1}/{n}: {entry['spec']}")
        s = s + planner.fit[k]
        info = info + planner.info[k]
    return out, s


def suggest_runs(result, n, *, plan=None, progress=None):
    """``diagnose --suggest N``: the ``n`` runs of ``plan`` (default :class:`TestPlan`) that
    best separate the candidates the diagnosis ``result`` leaves open and narrow the
    selected effects' parameters (module text). ``result`` must still hold ``_internal``
    (the diagnosis's fits, features and forward model, reused).

    Returns:
        ``(suggested_runs, basis)``: the list of suggestions (keys ``spec``, ``separates``,
        ``expected_separation``, ``expected_separation_fit``, ``separations``, ``narrows``,
        ``channels``, ``noise``, ``confusion_before``/``after``) and what they were chosen
        on (``candidates``, ``test_plan``, ``narrowed``).
    """
    if int(n) != n or n < 1:
        raise InputError(f"--suggest: expected an integer >= 1, got {n!r}")
    plan = plan or TestPlan()
    internal = result["_internal"]
    problem = internal["problem"]
    features = internal["features"]
    forward = problem.forward
    channels = sorted(set().union(*problem.mask))
    noise = phasor_noise(features, forward.sensors, channels)
    cands = candidates_of(result)
    narrow = None
    sel = [c for c in cands if c.origin == "selected"]
    if sel:
        narrow = sel[0].combo
    elif len(cands) > 1:
        narrow = cands[1].combo  # the best-ranked effect
    s0, info0 = _present(result, cands, noise, narrow)
    planner = _Planner(forward, cands, plan, noise, channels, narrow=narrow, progress=progress)
    runs, _ = _greedy(planner, s0, info0, int(n), progress=progress)
    basis = {"candidates": [c.to_dict() for c in cands], "test_plan": plan.to_dict(),
             "narrowed": [e.name for e, _ in narrow or ()],
             "present_separation_fit": {f"{cands[i].name}|{cands[j].name}":
                                        round(math.sqrt(s0[q]), 4)
                                        for q, (i, j) in enumerate(planner.pairs)}}
    return runs, basis


def first_plan(vehicle, n, *, plan=None, effects=None, forward=None, progress=None):
    """``nibble-drake plan``: before any run, the ``n`` runs of ``plan`` that best separate
    the library's effects (each at its typical visible size, ``synth_magnitude``) and the
    nominal from each other on this vehicle: the same greedy choice from zero separation
    (it raises the least separated pairs first), noise from the sensor model."""
    plan = plan or TestPlan()
    forward = forward or ForwardModel(vehicle)
    names = list(effects or EFFECTS)
    cands = [Candidate("none", [], "nominal")]
    cands += [Candidate(nm, [(effect_by_name(nm), dict(effect_by_name(nm).synth_magnitude))],
                        "library") for nm in names]
    channels = sorted(MODEL_OUTPUTS)
    noise = phasor_noise(None, forward.sensors, channels)
    planner = _Planner(forward, cands, plan, noise, channels, progress=progress)
    s0 = np.zeros(len(planner.pairs))
    runs, s = _greedy(planner, s0, np.zeros((0, 0)), int(n), progress=progress)
    least = int(np.argmin(s)) if len(s) else None
    return {"suggested_runs": runs, "candidates": [c.to_dict() for c in cands],
            "test_plan": plan.to_dict(),
            "least_separated": None if least is None else {
                "candidates": [cands[planner.pairs[least][0]].name,
                               cands[planner.pairs[least][1]].name],
                "expected_separation_fit": round(math.sqrt(s[least]), 4)},
            "confusion_after": round(_confusion(s), 6)}

