"""Measurement faults beside a physical effect: a channel judged against the physics that
the other channels show.

:func:`~.faults.find_faults` judges a channel relative to the median of its run's other
channels, which holds when a physical effect moves a run's channels together. An effect
that moves some channels and not others (the driver's hands move the steering-wheel,
pinion, rack and right tie rod near the resonance, not the left tie rod or the arms) leaves
no common reference: a reversed tie rod beside it was missed (issue 28's blind check, 4 of
4 cases). The second look predicts each suspect channel from the others, as EEG
bad-channel detection does (PyPREP's ``NoisyChannels`` "RANSAC" criterion predicts a
channel from the rest): the library effect that best explains the runs **without** the
suspect channel (and the suspects of its dimension, so a swapped partner does not bend
the fit) is fitted on every run (bounded least squares, in sample), and the suspect's
data are judged against that effect's prediction with the signatures and thresholds of
:mod:`~.faults` (the rule is the same: a fault must beat the physics clearly).

The diagnosis takes this second look only when its first diagnosis found no explanation
of a significant gap (``unexplained`` or ``partial_effects``); a fault found is corrected
and the diagnosis run again on the corrected data (docs/gap.md "Measurement faults").
"""

import dataclasses as dc

from nibble_drake.analysis.gap.fit.faults import find_faults
from nibble_drake.analysis.gap.fit.locate import channel_gaps, log_ratios
from nibble_drake.analysis.gap.fit.problem import FitProblem
from nibble_drake.analysis.gap.fit.selection import starts
from nibble_drake.analysis.gap.io.channels import CHANNELS

__all__ = ["SUSPECTS", "faults_beside_effects", "without"]

SUSPECTS = 2
"""The channels with the largest significant nominal gaps given a second look."""


def without(features, channels):
    """Copies of ``features`` with ``channels`` removed (phasors, noise, band)."""
    drop = set(channels)
    return [dc.replace(f, phasors={c: v for c, v in f.phasors.items() if c not in drop},
                       noise={c: v for c, v in f.noise.items() if c not in drop},
                       band={c: v for c, v in f.band.items() if c not in drop})
            for f in features]


def _best_effect(problem, library, idx):
    """The ``[(effect, values)]`` of the library effect that fits ``problem``'s runs best
    (in sample, no nuisance), or None when none can be fitted."""
    best = None
    for eff in library:
        fitted = problem.fit([(eff, {})], idx, starts([eff]))
        if fitted is not None and (best is None or fitted[1] < best[1]):
            best = (eff, fitted[1], fitted[0])
    return None if best is None else problem.combo([(best[0], {})], best[2])


def faults_beside_effects(features, forward, library, known=(), say=None):
    """Faults on the suspect channels, each judged against the best library effect fitted
    without it (see the module text).

    Args:
        features: the usable runs' features (faults already found corrected).
        forward: the forward model.
        library: the candidate effects (:class:`~..model.effects.Effect`).
        known: faults already named (their channels are not suspects).
        say: optional progress callable.

    Returns:
        the :class:`~.faults.Fault` list (empty when none beats the physics).
    """
    say = say or (lambda _m: None)
    idx = list(range(len(features)))
    nominal = FitProblem(features, forward, tolerance=False)
    gaps, sig = channel_gaps(log_ratios(features, nominal.predictions(idx, [])))
    taken = {c for f in known for c in f.channels}
    suspects = [c for c in sorted(gaps, key=lambda c: -gaps[c])
                if sig[c] and c not in taken][:SUSPECTS]
    found = []
    for c in suspects:
        if any(c in f.channels for f in found):
            continue
        masked = {c} | {b for b in suspects if CHANNELS.get(b) == CHANNELS.get(c)}
        say(f"diagnose: {c} judged against the physics of the other channels")
        combo = _best_effect(nominal.with_features(without(features, masked)), library, idx)
        if combo is None:
            continue
        faults, _ = find_faults(
            features, lambda feats, combo=combo: nominal.with_features(feats).predictions(
                idx, combo), only=masked)
        for f in faults:
            f.evidence += f", against {combo[0][0].name} fitted on the other channels"
            f.numbers["judged_against"] = combo[0][0].name
        found += [f for f in faults if not any(set(f.channels) & set(g.channels)
                                               for g in found)]
    return found
