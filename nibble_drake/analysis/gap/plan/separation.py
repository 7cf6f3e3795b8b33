"""The separation of two candidate explanations on planned runs (test planning, plan.py).

A candidate's predictions of a run are forward-model phasors; two candidates are compared
on the channels a run would use. :func:`separation` is the plain distance in units of the
measurement noise; the choice works with least-squares terms (:func:`pair_terms`) of the
fit-weighted difference against the parameters that could take it up (each candidate's
own, the nominal model's nuisance), summed over runs, and with the distance left after that
refit (:func:`distance`). Units and the method: plan.py's module text and docs/gap.md.
"""

import math

import numpy as np
from scipy.special import ndtr

from nibble_drake.analysis.gap.fit import weights as wts
from nibble_drake.analysis.gap.fit.weights import FIT_FLOOR, FIT_FLOOR_2
from nibble_drake.analysis.gap.model.scaling import combo_from_unit, unit_of_combo, unit_step

__all__ = ["NUISANCE_MODE", "NUISANCE_SCALE", "PRIOR_STD", "add", "confusion", "distance", "info",
           "jacobians", "logdet", "n_nuis", "nuisance_hooks", "pair_terms", "prior",
           "separation", "stds"]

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
own, unit prior). Since issue 17 the diagnosis fits the build tolerance as nuisance, which
``"fit"`` mirrors; measured on the acceptance's first 14 ambiguous cases (seed 18) it chose
no better runs (suggested right 5, random 5) than ``"whiten"`` (6, 5), so ``"whiten"``
stays (docs/gap.md, "Which run next")."""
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
        w1, w2 = wts.weights(rel, rel, (floor, FIT_FLOOR_2))
        out += wts.components(np.log(a1 / b1), (pa[c][2] - pb[c][2]) / math.sqrt(ma * mb),
                              w1, w2)
    return np.array(out, dtype=float)


class _FixedDraw:
    """A stand-in generator for synth's scatter hook: returns the given draws in order."""

    def __init__(self, values):
        self.values = list(values)

    def normal(self, _loc, _scale):
        return self.values.pop(0)


def nuisance_hooks(scale=NUISANCE_SCALE):
    """One ``core -> core`` hook per nuisance parameter of the synthesis's scatter
    (synth.scatter_hook: rack and SW inertia, torsion-bar stiffness, hydraulic damping,
    tire force transmission), each at +``scale`` (relative) with the others at 0."""
    from nibble_drake.analysis.gap.model.tolerance import scatter_hook

    hooks = []
    for i in range(NUISANCE_COUNT):
        hook, _ = scatter_hook(_FixedDraw([scale if j == i else 0.0
                                            for j in range(NUISANCE_COUNT)]), scale)
        hooks.append(hook)
    return hooks


def pair_terms(preds, nominal, shifted, jacs, noise, used, floor, pairs, sizes, n_nuis):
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


def distance(terms, prior, pa, pb):
    """Squared separation of a pair ``(a, b)`` from its least-squares terms: the mean of the
    two ways round, "a true, b refitted (its own parameters and the nuisance)" and "b true,
    a refitted". Nested candidates (the nominal inside an effect) are then half separated:
    the effect can mimic the nominal, not the other way; the diagnosis's parsimony settles
    the rest. Columns: a's ``pa`` parameters, b's ``pb``, then the nuisance."""
    nuis = list(range(pa + pb, len(prior)))
    ab = _one_way(terms, prior, list(range(pa, pa + pb)) + nuis)
    ba = _one_way(terms, prior, list(range(pa)) + nuis)
    return 0.5 * (ab + ba)


def info(jac, used):
    """Gauss-Newton information (unit-scaled parameters) of one run in the units of
    :func:`pair_terms` (mean over channels and offsets)."""
    if jac is None or not used:
        return 0.0
    return sum(J.T @ J for J in jac) / (len(jac) * len(used))


STEP = 0.01
"""Finite-difference step of the parameters' Jacobian (unit scale)."""
PRIOR_STD = 0.5
"""Prior standard deviation of a unit-scaled parameter (its bounds) in the covariances."""


def jacobians(predict, combo, used, noise, floor=FIT_FLOOR, base=None):
    """Per prediction (mark offset): rows for each used channel Re/Im of d log p1 / dx x the
    fit weight (order 2 likewise, relative to |p1|); columns the unit-scaled parameters of
    ``combo``, by forward differences (backward at the upper bound)."""
    x0 = unit_of_combo(combo)
    base = predict(combo_from_unit(combo, x0)) if base is None else base
    cols = []
    for i in range(len(x0)):
        h = STEP if x0[i] + STEP <= 1.0 else -STEP
        x1 = x0.copy()
        x1[i] += h
        p1 = predict(combo_from_unit(combo, x1))
        cols.append([(_weighted_difference(b, a, noise, used, floor) / h)
                     for a, b in zip(base, p1, strict=True)])
    if not cols:
        return [np.zeros((4 * len(used), 0)) for _ in base]
    return [np.array([cols[i][o] for i in range(len(x0))]).T for o in range(len(base))]


def n_nuis(hooks):
    """Number of nuisance columns fitted in the separation (0 when whitened)."""
    return len(hooks) if NUISANCE_MODE == "fit" else 0


def prior(pa, pb, n_nuis, prior_std=PRIOR_STD):
    """Prior precision of the absorbing parameters: a candidate's unit-scaled parameters
    ``prior_std`` (default :data:`PRIOR_STD`), the nuisance parameters one (their unit is
    one standard deviation)."""
    return np.array([1.0 / prior_std**2] * (pa + pb) + [1.0] * n_nuis)


def _covariance(info):
    p = info.shape[0]
    return np.linalg.inv(info + np.eye(p) / PRIOR_STD**2)


def confusion(s):
    return float(np.sum(ndtr(-np.sqrt(np.maximum(s, 0.0)) / 2.0)))


def logdet(info):
    p = info.shape[0]
    if p == 0:
        return 0.0
    sign, val = np.linalg.slogdet(info + np.eye(p) / PRIOR_STD**2)
    return float(val) if sign > 0 else -1e300


def stds(narrow, info):
    """Standard deviations (physical units) of the parameters from the information."""
    p = info.shape[0]
    cov = _covariance(info) if p else np.zeros((0, 0))
    out, k = {}, 0
    for eff, values in narrow:
        d = out.setdefault(eff.name, {})
        for par in eff.parameters:
            d[par] = float(abs(unit_step(eff, par, values[par], math.sqrt(max(cov[k, k], 0.0)))))
            k += 1
    return out


def add(t0, t1):
    return tuple(x + y for x, y in zip(t0, t1, strict=True))
