"""Cross-validated selection of effects: folds, held-out gaps, pairs, significance.

The distinct run conditions (test, speed or shaker frequency, wheel weights) are ranked
and dealt alternately into two folds (:func:`folds_of`); each candidate's parameters are
fitted on one fold and scored on the other, and vice versa (:func:`crossval`), so every
run's "after" gap comes from a fit that did not see its condition. :func:`best_pair`
tries pairs of the best-ranked effects when none is selected alone; :func:`bootstrap`
resamples runs for the gap's intervals and the shrink's significance.
"""

import numpy as np

from nibble_drake.analysis.gap.fit.problem import overall_gap, squared_gaps
from nibble_drake.analysis.gap.model.param_effects import effect_named
from nibble_drake.analysis.gap.model.scaling import to_unit

__all__ = ["BOOTSTRAP", "PAIR_CANDIDATES", "best_pair", "bootstrap", "condition_of", "crossval",
           "folds_of", "interval90", "starts"]

BOOTSTRAP = 200
"""Bootstrap resamples (over runs) of the gap's intervals and the shrink's significance."""


def starts(effects, previous=None):
    """Start vectors (unit scale): the synth magnitude and mid-bounds; the parameters of
    effects fitted before (``previous``) start at their fitted values in both."""
    synth, mid = [], []
    for i, eff in enumerate(effects):
        if previous is not None and i < len(previous):
            synth += list(previous[i])
            mid += list(previous[i])
            continue
        synth += to_unit(eff, eff.synth_magnitude)
        mid += [0.5] * len(eff.parameters)
    starts = [np.clip(np.array(s, dtype=float), 0.0, 1.0) for s in (synth, mid)]
    starts[0] = np.clip(starts[0] * 0.98 + 0.01, 0, 1)
    return starts


def condition_of(f):
    """A run's test condition: (group, frequency-like key, test, weights)."""
    modal = f.run.test == "modal"
    key = round(f.wheel_hz, 2) if modal else round(f.speed_mph or 0.0, 1)
    return ("modal" if modal else "rolling", key, f.run.test,
            tuple((i.wheel, i.mass_g, i.angle_deg) for i in f.run.imbalance))


def folds_of(features):
    """Leave-conditions-out: rolling (road/shop) conditions ranked by speed and modal ones
    by shaker frequency, each group dealt alternately into two folds."""
    conds = sorted({condition_of(f) for f in features}, key=lambda c: (c[0], c[1], c[2], c[3]))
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
        folds[fold_of[condition_of(f)]].append(i)
    return folds


def crossval(problem, effects, folds, previous=None):
    """Held-out per-run squared gaps (all runs) and the per-fold fitted x."""
    n = len(problem.features)
    sq = [None] * n
    xs = []
    for k in (0, 1):
        cal, test = folds[1 - k], folds[k]
        fitted = problem.fit(effects, cal, starts([e for e, _ in effects], previous))
        if fitted is None:
            return None, None
        x = fitted[0]
        xs.append(x)
        ratios = problem.heldout_ratios(test, problem.combo(effects, x), fitted[2])
        for i, r in zip(test, squared_gaps(ratios), strict=True):
            sq[i] = r
    return sq, xs


PAIR_CANDIDATES = 4
"""How many of the best-ranked single effects are paired when none is selected alone."""


def best_pair(problem, ranking, cv, folds, say):
    """The pair (of the top :data:`PAIR_CANDIDATES`) with the smallest held-out gap."""
    best = None
    top = [effect_named(r["effect"]) for r in ranking[:PAIR_CANDIDATES]]
    for i, a in enumerate(top):
        for b in top[i + 1:]:
            if a.grid is not None and b.grid is not None:
                continue
            say(f"diagnose: trying the pair {a.name}+{b.name}")
            sq, xs = crossval(problem, [(a, {}), (b, {})], folds)
            if sq is not None and (best is None or overall_gap(sq) < overall_gap(best[1])):
                best = ((a, b), sq, xs)
    return best


def bootstrap(sq_before, sq_after, rng, n=BOOTSTRAP):
    m = len(sq_before)
    before, after, shrink = [], [], []
    for _ in range(n):
        idx = rng.integers(0, m, m)
        b, a = overall_gap(sq_before, idx), overall_gap(sq_after, idx)
        before.append(b)
        after.append(a)
        shrink.append(1 - a / b if b > 0 else 0.0)
    return np.array(before), np.array(after), np.array(shrink)


def interval90(x):
    return [round(float(np.percentile(x, 5)), 4), round(float(np.percentile(x, 95)), 4)]
