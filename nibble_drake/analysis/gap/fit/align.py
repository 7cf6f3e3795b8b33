"""A run's unknown phases fitted to its measurement (the nuisance phases of the fit).

Each wheel's weights are referenced to its own wheel angle; what a run leaves unknown (the
other wheel's mark offset, a common phase when no angle is logged) is fitted at every
prediction, with the weights of the fit, so effects are never blamed for an unknown phase
(docs/gap.md "Phase references").
"""

import math

import numpy as np
from scipy.optimize import minimize_scalar

from nibble_drake.analysis.gap.fit.weights import usable, weights
from nibble_drake.analysis.gap.model.forward import combine, other_factor

__all__ = ["align"]

_GRID = np.linspace(0.0, 2 * np.pi, 120, endpoint=False)


def align(feat, parts, *, with_offset=False, fixed_offset=None):
    """Combine a run's predicted parts with its unknown phases fitted to the measurement.

    ``parts`` = ``{"ref", "other"}`` phasors (forward.predict(parts=True)). The other
    wheel's offset (when unknown and both wheels are weighted) is found on a 3-degree
    grid refined by a bounded scalar search; a free common phase (no phase reference)
    is the weighted circular mean of the phase differences (order k turns by k times
    it). Weights as in the fit: ``1 / hypot(relative noise, FIT_FLOOR)``.
    """
    ref = feat.reference
    chans = [c for c in feat.phasors if c in parts["ref"]
             and usable(feat.phasors[c][1], feat.noise[c][1])]
    free_off = ref.free_offset(feat.run)
    if not chans:
        out = combine(parts, 1.0 if free_off or ref.offset_rad is None
                      else other_factor(ref))
        return (out, 0.0, 0.0) if with_offset else out
    m = np.array([feat.phasors[c][1] for c in chans])
    w2 = np.array([weights(feat.noise[c][1] / abs(feat.phasors[c][1]), 0.0)[0] ** 2
                   for c in chans])  # the fit's order-1 weight, squared
    r = np.array([parts["ref"][c][1] for c in chans])
    o = np.array([parts["other"][c][1] for c in chans])

    def phase_and_cost(delta):
        s1 = r + np.exp(1j * delta) * o if free_off else r + (
            other_factor(ref) if ref.offset_rad is not None else 1.0) * o
        ok = np.abs(s1) > 0
        if not np.any(ok):
            return 0.0, math.inf
        q = m[ok] / s1[ok]
        phi = float(np.angle(np.sum(w2[ok] * q / np.abs(q)))) if ref.free_phase else 0.0
        e = np.log(q * np.exp(-1j * phi))
        return phi, float(np.sum(w2[ok] * np.abs(e) ** 2))

    delta = 0.0
    if free_off and fixed_offset is not None:
        delta = float(fixed_offset)
    elif free_off:
        costs = [phase_and_cost(d)[1] for d in _GRID]
        d0 = _GRID[int(np.argmin(costs))]
        step = _GRID[1] - _GRID[0]
        sol = minimize_scalar(lambda d: phase_and_cost(d)[1], bounds=(d0 - step, d0 + step),
                              method="bounded", options={"xatol": 1e-5})
        delta = float(sol.x)
    phi, cost = phase_and_cost(delta)
    factor = np.exp(1j * delta) if free_off else (
        other_factor(ref) if ref.offset_rad is not None else 1.0)
    out = combine(parts, factor)
    if phi:
        out = {c: {k: v * np.exp(1j * k * phi) for k, v in d.items()} for c, d in out.items()}
    return (out, delta, cost) if with_offset else out
