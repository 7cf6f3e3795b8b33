"""The build tolerance as nuisance of the diagnosis's fits (issue 17).

The diagnosis fits the deviations ``z`` (in sigma units) of the vehicle's build tolerance
(:data:`~nibble_drake.analysis.gap.model.tolerance.TOLERANCES`) as nuisance alongside
every effect, linearised: the residuals' sensitivities ``G`` to ``z`` are taken once on the
nominal by central differences at +-1 sigma (:func:`sensitivities`), and for any residual
vector ``r`` the nuisance is ``argmin |r + G z|^2 + PRIOR_WEIGHT^2 |z|^2`` subject to
``|z_k| <= TOLERANCE_BOX`` (:func:`fit_nuisance`; a Gaussian prior at the tolerance and a
hard box at 3 sigma, so the nuisance cannot absorb an effect of visible size). The residual
left, ``r + G z``, is what significance and effect selection test. Residual rows are laid
out as :func:`~nibble_drake.analysis.gap.fit.weights.residual_vector`.
"""

import numpy as np
from scipy.optimize import lsq_linear

from nibble_drake.analysis.gap.fit import weights as wts
from nibble_drake.analysis.gap.model.tolerance import TOLERANCE_BOX, TOLERANCES, tolerance_hook

__all__ = ["PRIOR_WEIGHT", "Nuisance", "deviations", "fit_nuisance", "sensitivities",
           "summary"]

PRIOR_WEIGHT = 1.0
"""Weight of the Gaussian prior ``z / sigma`` against one weighted residual component."""


def sensitivities(values_at):
    """Derivatives per sigma of the nuisance, by central differences at +-1 sigma:
    ``values_at(hook)`` returns a list (per run) of ``{key: complex array}`` (the quantity
    under a core hook); the result is that structure with each array of shape
    ``(..., len(TOLERANCES))`` (last axis: the parameters in TOLERANCES order)."""
    cols = []
    for name, tol in TOLERANCES.items():
        up = values_at(tolerance_hook({name: tol.sigma}))
        down = values_at(tolerance_hook({name: -tol.sigma}))
        cols.append([{k: 0.5 * (np.asarray(u[k]) - np.asarray(d[k])) for k in u if k in d}
                     for u, d in zip(up, down, strict=True)])
    out = []
    for i, first in enumerate(cols[0]):
        keys = [k for k in first if all(k in c[i] for c in cols)]
        out.append({k: np.stack([c[i][k] for c in cols], axis=-1) for k in keys})
    return out


def fit_nuisance(r, G):
    """The nuisance ``z`` (sigma units, ``|z| <= TOLERANCE_BOX``) minimising
    ``|r + G z|^2 + PRIOR_WEIGHT^2 |z|^2``: the ridge solution, or, when it leaves the box,
    the box-constrained minimum (a small active-set iteration on the normal equations,
    converged to the KKT conditions; few parameters)."""
    r = np.asarray(r, dtype=float)
    m = G.shape[1]
    if r.size == 0 or m == 0:
        return np.zeros(m)
    H = G.T @ G + PRIOR_WEIGHT**2 * np.eye(m)
    g = G.T @ r
    z = np.linalg.solve(H, -g)
    if np.all(np.abs(z) <= TOLERANCE_BOX):
        return z
    box = TOLERANCE_BOX
    fixed = np.abs(z) > box
    z = np.clip(z, -box, box)
    for _ in range(4 * m + 4):
        free = ~fixed
        if np.any(free):
            rhs = -g[free] - H[np.ix_(free, fixed)] @ z[fixed]
            z[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
        out = free & (np.abs(z) > box)
        if np.any(out):  # free ones that left the box: clamp and solve again
            z[out] = np.clip(z[out], -box, box)
            fixed |= out
            continue
        grad = H @ z + g  # KKT: a clamped one stays only if the gradient pushes outwards
        release = fixed & (np.sign(z) * grad > 0)
        if not np.any(release):
            return z
        fixed &= ~release
    A = np.vstack([G, PRIOR_WEIGHT * np.eye(m)])
    b = np.concatenate([-r, np.zeros(m)])
    return lsq_linear(A, b, bounds=(-box, box)).x


def deviations(z):
    """``{name: relative deviation}`` of a nuisance vector ``z`` (sigma units)."""
    return {k: float(zk) * t.sigma for zk, (k, t) in zip(z, TOLERANCES.items(), strict=True)}


def summary(z, gap_beyond, heldout_gap):
    """The diagnosis's ``tolerance`` JSON: the set, the box, the fitted relative deviations
    ``z`` (sigma) of the nominal, the gap beyond tolerance and its held-out gap."""
    return {"sigma": {k: t.sigma for k, t in TOLERANCES.items()}, "box_sigma": TOLERANCE_BOX,
            "deviations": {k: round(v, 5) for k, v in deviations(z).items()},
            "gap_beyond_tolerance": round(gap_beyond, 5), "heldout_gap": round(heldout_gap, 5)}


class Nuisance:
    """The tolerance nuisance of a diagnosis: ``sens`` (per run, ``{channel: array (2, m)}``:
    d(order-1 gap, order-2 gap)/d z from :func:`sensitivities`) and the fit's weight floors
    ``floors`` (order 1, order 2), residual rows laid out as weights.residual_vector;
    ``sens`` None: no nuisance (the residual unchanged, z empty)."""

    def __init__(self, sens, floors):
        self.sens = sens
        self.floors = floors
        self._cache = {}

    def matrix(self, ratios, idx):
        """G (weighted residual rows of ``ratios`` over runs ``idx`` x parameters)."""
        key = tuple((i, tuple(sorted(r)), tuple(r[c][1] for c in sorted(r)))
                    for i, r in zip(idx, ratios, strict=True))
        G = self._cache.get(key)
        if G is not None:
            return G
        m, rows = len(TOLERANCES), []
        for i, r in zip(idx, ratios, strict=True):
            for c in sorted(r):
                d = self.sens[i].get(c)
                d = np.zeros((2, m), dtype=complex) if d is None else d
                w1, w2 = wts.weights(r[c][1], r[c][3], self.floors)
                rows += wts.components(d[0], d[1], w1, w2)
        G = np.array(rows).reshape(len(rows), m)
        if len(self._cache) > 256:
            self._cache.clear()
        self._cache[key] = G
        return G

    def fit(self, r, ratios, idx):
        """(residual ``r`` with the nuisance fitted, the nuisance z in sigma)."""
        if self.sens is None:
            return r, np.zeros(0)
        G = self.matrix(ratios, idx)
        z = fit_nuisance(r, G)
        return r + G @ z, z

    def adjusted(self, ratios, idx, z):
        """``ratios`` over runs ``idx`` with the nuisance ``z`` applied to their gaps."""
        if self.sens is None or len(z) == 0:
            return ratios
        out = []
        for i, r in zip(idx, ratios, strict=True):
            row = {}
            for c, (e1, n1, e2, n2) in r.items():
                d = self.sens[i].get(c)
                if d is not None:
                    e1, e2 = e1 + complex(d[0] @ z), e2 + complex(d[1] @ z)
                row[c] = (e1, n1, e2, n2)
            out.append(row)
        return out
