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
  :data:`PRIOR_STD` of the bounds), and the other way round, averaged (:func:`_distance`).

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
USE_FACTOR = 10.0
"""A channel is used when its nominal order-1 amplitude exceeds this x its noise."""
NUISANCE_SCALE = 0.03
"""Relative standard deviation of the nominal model's own parameters allowed for in the
choice (the scatter synth-measured draws: rack and SW inertia, torsion-bar stiffness,
hydraulic damping, tire force transmission)."""
NUISANCE_COUNT = 5
NUISANCE_KEYS = ("rack_m", "sw_m", "k_tbar", "c_d", "tire")
NUISANCE_MODE = "whiten"
"""How the nuisance enters the separation: ``"whiten"`` (each channel's variance raised by
what the nuisance moves it, at one standard deviation: the diagnosis leaves the nuisance in
its residual) or ``"fit"`` (the nuisance as global parameters fitted with the candidates'
own, unit prior)."""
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
    # a noise-free channel would make every difference infinite: one part in 1e12 of SI
    return {c: max(v, 1e-12) for c, v in out.items()}


def separation(pa, pb, noise, channels, floor=FIT_FLOOR):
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
            fit += abs(np.log(a1 / b1)) ** 2 / (rel**2 + floor**2)
            fit += abs(pa[c][2] - pb[c][2]) ** 2 / (ma * mb) / (rel**2 + FIT_FLOOR_2**2)
        elif ma > 0 or mb > 0:
            fit += 1.0 / floor**2  # one of them predicts nothing here
    return pure, fit


def _weighted_difference(pa, pb, noise, channels, floor=FIT_FLOOR):
    """The fit-weighted difference of two predictions as a real vector (its squared norm
    is :func:`separation`'s fit term when both predict something on every channel)."""
    out = []
    for c in channels:
        a1, b1 = pa[c][1], pb[c][1]
        ma, mb = abs(a1), abs(b1)
        if ma == 0 or mb == 0:
            out += [0.0] * 4
            continue
        rel = noise[c] / math.sqrt(ma * mb)
        e1 = np.log(a1 / b1) / math.hypot(rel, floor)
        e2 = (pa[c][2] - pb[c][2]) / math.sqrt(ma * mb) / math.hypot(rel, FIT_FLOOR_2)
        out += [e1.real, e1.imag, e2.real, e2.imag]
    return np.array(out, dtype=float)


class _FixedDraw:
    """A stand-in generator for synth's scatter hook: returns the given draws in order."""

    def __init__(self, values):
        self.values = list(values)

    def normal(self, _loc, _scale):
        return self.values.pop(0)


def nuisance_hooks(scale=NUISANCE_SCALE):
    """One ``core -> core`` hook per nuisance parameter of the synthesis's scatter
    (synth._scatter_hook: rack and SW inertia, torsion-bar stiffness, hydraulic damping,
    tire force transmission), each at +``scale`` (relative) with the others at 0."""
    from nibble_drake.analysis.gap.synth import _scatter_hook

    hooks = []
    for i in range(NUISANCE_COUNT):
        hook, _ = _scatter_hook(_FixedDraw([scale if j == i else 0.0
                                            for j in range(NUISANCE_COUNT)]), scale)
        hooks.append(hook)
    return hooks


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
        self.sizes = [len(_unit_x(c.combo)) for c in candidates]
        prior_std = PRIOR_STD if prior_std is None else prior_std
        self.pair_sizes = [(self.sizes[i], self.sizes[j]) for i, j in self.pairs]
        self.priors = [_prior(self.sizes[i], self.sizes[j], _n_nuis(self.hooks), prior_std)
                       for i, j in self.pairs]
        self.terms = []
        n = len(self.specs)
        self.pure = np.zeros((n, len(self.pairs)))
        self.fit = np.zeros((n, len(self.pairs)))
        self.used = []
        p = 0 if narrow is None else len(_unit_x(candidates[narrow].combo))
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
                if np.mean([abs(p[c][1]) for p in nominal]) > USE_FACTOR * self.noise[c]]
        self.used.append(used)
        if not used:
            self.terms.append(None)
            return
        for q, (i, j) in enumerate(self.pairs):
            self.pure[k, q] = np.mean([separation(a, b, self.noise, used, self.floor)[0]
                                       for a, b in zip(preds[i], preds[j], strict=True)])
        shifted = [self.predictions(spec, [], core_hook=h) for h in self.hooks]
        jacs = [_jacobians(lambda combo: self.predictions(spec, combo), c.combo, used,
                           self.noise, self.floor, base=pr) if c.combo else None
                for c, pr in zip(self.candidates, preds, strict=True)]
        terms = _pair_terms(preds, nominal, shifted, jacs, self.noise, used, self.floor,
                            self.pairs, self.sizes, _n_nuis(self.hooks))
        self.terms.append(terms)
        for q, t in enumerate(terms):
            self.fit[k, q] = _distance(t, self.priors[q], *self.pair_sizes[q])
        if self.narrow is not None:
            self.info[k] = _info(jacs[self.narrow], used)


def _pair_terms(preds, nominal, shifted, jacs, noise, used, floor, pairs, sizes, n_nuis):
    """Per candidate pair ``(a, b)``: the least-squares terms ``(d.d, G^T d, G^T G)`` of one
    run, ``d`` the fit-weighted difference of the two predictions and ``G`` its Jacobian
    with respect to the parameters that may absorb it: a's and b's own parameters (a refit)
    and the nominal model's nuisance parameters (one standard deviation each). Mean over the
    used channels (the diagnosis's gap is an rms over channels) and over mark offsets."""
    n_off, rows = len(nominal), 4 * len(used)
    scale = 1.0 / (n_off * len(used))
    nuis, white = [], []
    for o in range(n_off):
        if shifted:
            nz = np.array([_weighted_difference(sh[o], nominal[o], noise, used, floor)
                           for sh in shifted]).T
        else:
            nz = np.zeros((rows, len(NUISANCE_KEYS)))
        if NUISANCE_MODE == "fit":
            nuis.append(nz)
            white.append(np.ones(rows))
        else:  # the nuisance as extra variance of each component (the diagnosis leaves it
            # in the residual; it does not fit it)
            nuis.append(np.zeros((rows, 0)))
            white.append(1.0 / np.sqrt(1.0 + np.sum(nz**2, axis=1)))
    out = []
    for i, j in pairs:
        m = sizes[i] + sizes[j] + n_nuis
        c, bv, A = 0.0, np.zeros(m), np.zeros((m, m))
        for o in range(n_off):
            ja = jacs[i][o] if jacs[i] is not None else np.zeros((rows, 0))
            jb = jacs[j][o] if jacs[j] is not None else np.zeros((rows, 0))
            G = np.hstack([ja, -jb, nuis[o]]) * white[o][:, None]
            d = _weighted_difference(preds[i][o], preds[j][o], noise, used, floor) * white[o]
            c += float(d @ d)
            bv += G.T @ d
            A += G.T @ G
        out.append((c * scale, bv * scale, A * scale))
    return out


def _one_way(terms, prior, cols):
    """``d.d - b_S^T (A_SS + P_S)^-1 b_S`` over the columns ``S``: the squared distance left
    when the parameters ``S`` are fitted to take the difference up (ridge, precision P)."""
    c, bv, A = terms
    if not len(cols):
        return max(c, 0.0)
    idx = np.asarray(cols)
    bs = bv[idx]
    return max(float(c - bs @ np.linalg.solve(A[np.ix_(idx, idx)] + np.diag(prior[idx]),
                                               bs)), 0.0)


def _distance(terms, prior, pa, pb):
    """Squared separation of a pair ``(a, b)`` from its least-squares terms: the mean of the
    two ways round, "a true, b refitted (its own parameters and the nuisance)" and "b true,
    a refitted". Nested candidates (the nominal inside an effect) are then half separated:
    the effect can mimic the nominal, not the other way; the diagnosis's parsimony settles
    the rest. Columns: a's ``pa`` parameters, b's ``pb``, then the nuisance."""
    nuis = list(range(pa + pb, len(prior)))
    ab = _one_way(terms, prior, list(range(pa, pa + pb)) + nuis)
    ba = _one_way(terms, prior, list(range(pa)) + nuis)
    return 0.5 * (ab + ba)


def _info(jac, used):
    """Gauss-Newton information (unit-scaled parameters) of one run in the units of
    :func:`_pair_terms` (mean over channels and offsets)."""
    if jac is None or not used:
        return 0.0
    return sum(J.T @ J for J in jac) / (len(jac) * len(used))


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
PRIOR_STD = 0.5
"""Prior standard deviation of a unit-scaled parameter (its bounds) in the covariances."""


def _jacobians(predict, combo, used, noise, floor=FIT_FLOOR, base=None):
    """Per prediction (mark offset): rows for each used channel Re/Im of d log p1 / dx x the
    fit weight (order 2 likewise, relative to |p1|); columns the unit-scaled parameters of
    ``combo``, by forward differences (backward at the upper bound)."""
    x0 = _unit_x(combo)
    base = predict(_unit_combo(combo, x0)) if base is None else base
    cols = []
    for i in range(len(x0)):
        h = STEP if x0[i] + STEP <= 1.0 else -STEP
        x1 = x0.copy()
        x1[i] += h
        p1 = predict(_unit_combo(combo, x1))
        cols.append([(_weighted_difference(b, a, noise, used, floor) / h)
                     for a, b in zip(base, p1, strict=True)])
    if not cols:
        return [np.zeros((4 * len(used), 0)) for _ in base]
    return [np.array([cols[i][o] for i in range(len(x0))]).T for o in range(len(base))]


def _n_nuis(hooks):
    """Number of nuisance columns fitted in the separation (0 when whitened)."""
    return len(hooks) if NUISANCE_MODE == "fit" else 0


def _prior(pa, pb, n_nuis, prior_std=PRIOR_STD):
    """Prior precision of the absorbing parameters: a candidate's unit-scaled parameters
    ``prior_std`` (default :data:`PRIOR_STD`), the nuisance parameters one (their unit is
    one standard deviation)."""
    return np.array([1.0 / prior_std**2] * (pa + pb) + [1.0] * n_nuis)


def _covariance(info):
    p = info.shape[0]
    return np.linalg.inv(info + np.eye(p) / PRIOR_STD**2)


def _present(result, candidates, noise, narrow, floor=FIT_FLOOR):
    """On the present runs: the pairwise least-squares terms (:func:`_pair_terms`, summed
    over runs) and the narrowed candidate's (index ``narrow``) parameter information."""
    internal = result["_internal"]
    problem = internal["problem"]
    features = internal["features"]
    idx = list(range(len(features)))
    preds = [problem.predictions(idx, c.combo) for c in candidates]
    pairs = [(i, j) for i in range(len(candidates)) for j in range(i + 1, len(candidates))]
    sizes = [len(_unit_x(c.combo)) for c in candidates]
    hooks = nuisance_hooks()
    total = None
    info = np.zeros((sizes[narrow],) * 2) if narrow is not None else np.zeros((0, 0))
    for r, f in enumerate(features):
        own = {c: f.noise[c][1] for c in f.noise}
        used = sorted(c for c in problem.mask[r]
                      if abs(f.phasors[c][1]) > USE_FACTOR * own[c])
        if not used:
            continue
        nominal = problem.predictions([r], [])
        shifted = []
        if not f.needs_alignment:
            shifted = [[problem.forward.predict(f.run, channels=used, reference=f.reference,
                                                core_hook=h)] for h in hooks]
        jacs = [_jacobians(lambda combo, r=r: problem.predictions([r], combo), c.combo,
                           used, own, floor) if c.combo else None for c in candidates]
        terms = _pair_terms([[p[r]] for p in preds], nominal, shifted, jacs, own, used, floor,
                            pairs, sizes, _n_nuis(hooks))
        total = terms if total is None else [tuple(x + y for x, y in zip(t0, t1, strict=True))
                                             for t0, t1 in zip(total, terms, strict=True)]
        if narrow is not None:
            info = info + _info(jacs[narrow], used)
    if total is None:
        m = [sizes[i] + sizes[j] + _n_nuis(hooks) for i, j in pairs]
        total = [(0.0, np.zeros(k), np.zeros((k, k))) for k in m]
    return total, info


def _confusion(s):
    return float(np.sum(ndtr(-np.sqrt(np.maximum(s, 0.0)) / 2.0)))


def _logdet(info):
    p = info.shape[0]
    if p == 0:
        return 0.0
    sign, val = np.linalg.slogdet(info + np.eye(p) / PRIOR_STD**2)
    return float(val) if sign > 0 else -1e300


def _stds(narrow, info):
    """Standard deviations (physical units) of the parameters from the information."""
    p = info.shape[0]
    cov = _covariance(info) if p else np.zeros((0, 0))
    out, k = {}, 0
    for eff, _ in narrow:
        d = out.setdefault(eff.name, {})
        for par in eff.parameters:
            lo, hi = eff.bounds[par]
            d[par] = float(math.sqrt(max(cov[k, k], 0.0)) * (hi - lo))
            k += 1
    return out


def _add(t0, t1):
    return tuple(x + y for x, y in zip(t0, t1, strict=True))


def _greedy(planner, terms0, info0, n, progress=None):
    """Choose ``n`` plan runs greedily; return the suggestion dicts and the pairwise
    squared distances over the present and the chosen runs."""
    say = progress or (lambda _m: None)
    terms = list(terms0)
    npairs = len(planner.pairs)

    def dist(ts):
        return np.array([_distance(t, planner.priors[q], *planner.pair_sizes[q])
                         for q, t in enumerate(ts)])

    s = dist(terms)
    info = np.array(info0, dtype=float)
    p = info.shape[0]
    chosen, out = set(), []
    names = [c.name for c in planner.candidates]
    for step in range(n):
        conf = _confusion(s)
        ld = _logdet(info)
        best, best_score, best_s = None, -math.inf, None
        for k in range(len(planner.specs)):
            if k in chosen or not planner.used[k]:
                continue
            s_new = dist([_add(terms[q], planner.terms[k][q]) for q in range(npairs)])
            score = conf - _confusion(s_new)
            if p:
                score += D_WEIGHT * 0.5 * (_logdet(info + planner.info[k]) - ld) / p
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
            "confusion_after": round(_confusion(best_s), 6),
        }
        if p:
            combo = planner.candidates[planner.narrow].combo
            before = _stds(combo, info)
            after = _stds(combo, info + planner.info[k])
            entry["narrows"] = {e: {par: {"std_before": round(before[e][par], 6),
                                          "std_after": round(after[e][par], 6)}
                                    for par in before[e]} for e in before}
        else:
            entry["narrows"] = {}
        out.append(entry)
        say(f"suggest: run {step + 1}/{n}: {entry['spec']}")
        terms = [_add(terms[q], planner.terms[k][q]) for q in range(npairs)]
        s = best_s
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
        narrow = cands.index(sel[0])
    elif len(cands) > 1:
        narrow = 1  # the best-ranked effect
    # the data's own misfit level: the best candidate's held-out gap (rms log ratio), when
    # above the fit's floor, is what a difference must beat to move the diagnosis
    fitted = [c.heldout_gap for c in cands if c.name != "none" and c.heldout_gap]
    floor = max([FIT_FLOOR, *fitted[:1]]) if not sel else max(FIT_FLOOR, min(fitted))
    terms0, info0 = _present(result, cands, noise, narrow, floor)
    planner = _Planner(forward, cands, plan, noise, channels, narrow=narrow, floor=floor,
                       progress=progress)
    runs, _ = _greedy(planner, terms0, info0, int(n), progress=progress)
    s0 = [_distance(t, planner.priors[q], *planner.pair_sizes[q])
          for q, t in enumerate(terms0)]
    basis = {"candidates": [c.to_dict() for c in cands], "test_plan": plan.to_dict(),
             "floor": round(floor, 5),
             "narrowed": [] if narrow is None else [e.name for e, _ in cands[narrow].combo],
             "present_separation_fit": {f"{cands[i].name}|{cands[j].name}":
                                        round(math.sqrt(s0[q]), 4)
                                        for q, (i, j) in enumerate(planner.pairs)}}
    return runs, basis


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
            "confusion_after": round(_confusion(s), 6)}
