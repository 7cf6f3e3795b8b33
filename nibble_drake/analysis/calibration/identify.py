"""The calibration's coordinates and identifiability (:mod:`~.fit`'s module docstring
gives the definitions).

:class:`Coordinate`: a prior's fit coordinate (``x = ln s`` for a scale, the normalised SI
offset for an absolute range) and its two prior sigmas, the range's ends lying
:data:`PRIOR_SIGMAS` sigmas away. :func:`identifiability`: pyEMU's score from the SVD of
the facts' Jacobian in prior-sigma units; :func:`screen_identifiability` (every screened
parameter, from the screen's range secants) and :func:`all_parameter_jacobian` (every
prior parameter, local, at a setting: at the fit's solution in the report, at the truth in
``calibrate-check``'s oracle).
"""

import math

import numpy as np

PRIOR_SIGMAS = 2.0
"""A plausible range's end lies this many prior sigmas from the published value."""
IDENTIFIABLE = 0.7
"""Identifiability score at or above which a parameter counts as identifiable."""


class Coordinate:
    """The fit coordinate of one prior (module docstring)."""

    def __init__(self, prior):
        self.prior = prior
        if prior.kind == "scale":
            self.lower, self.upper = math.log(prior.low), math.log(prior.high)
        else:
            w = prior.high - prior.low
            self.lower = (prior.low - prior.published) / w
            self.upper = (prior.high - prior.published) / w
        up, down = self.upper / PRIOR_SIGMAS, -self.lower / PRIOR_SIGMAS
        self.sigma_up = up if up > 0 else down
        self.sigma_down = down if down > 0 else up

    def setting(self, x):
        """The prior's setting (factor, or SI value for ``absolute``) at ``x``."""
        p = self.prior
        if p.kind == "scale":
            return math.exp(float(x))
        return p.published + float(x) * (p.high - p.low)

    def coordinate(self, setting):
        """``x`` of a setting (inverse of :meth:`setting`)."""
        p = self.prior
        if p.kind == "scale":
            return math.log(float(setting))
        return (float(setting) - p.published) / (p.high - p.low)

    def sigma(self, x):
        """The prior sigma on the side of the published value that ``x`` is on."""
        return self.sigma_up if x >= 0 else self.sigma_down

    def scale(self, x):
        """Factor on the published value (None for a published 0)."""
        p = self.prior
        if p.kind == "scale":
            return math.exp(float(x))
        return None if p.published == 0 else self.setting(x) / p.published


def identifiability(jac_facts, coords, x, *, threshold=1.0):
    """Singular values of the facts' Jacobian scaled by the prior sigmas, per-parameter
    scores (pyEMU's identifiability: squared components in the right singular vectors of
    the singular values >= ``threshold``) and the combinations the facts cannot fix."""
    names = [c.prior.name for c in coords]
    sig = np.array([0.5 * (c.sigma_up + c.sigma_down) for c in coords])
    js = np.asarray(jac_facts, dtype=float) * sig[None, :]
    _, s, vt = np.linalg.svd(js, full_matrices=True)
    s_full = np.zeros(len(names))
    s_full[:len(s)] = s
    k = int(np.sum(s_full >= threshold))
    scores = {n: float(np.sum(vt[:k, i] ** 2)) for i, n in enumerate(names)}
    col = np.linalg.norm(js, axis=0)
    combos = []
    for i in range(k, len(names)):
        comp = {names[j]: float(vt[i, j]) for j in range(len(names))
                if abs(vt[i, j]) >= 0.3 and col[j] >= 0.1}
        if len(comp) >= 2:
            combos.append({"singular_value": float(s_full[i]), "components": comp})
    sensitive = [n for n, c in zip(names, col, strict=True) if c >= 0.1]
    return {"singular_values": [float(v) for v in s_full], "threshold": threshold,
            "n_significant": k, "scores": scores,
            "column_norms": {n: float(c) for n, c in zip(names, col, strict=True)},
            "identifiable": [n for n in names if scores[n] >= IDENTIFIABLE],
            "unidentifiable": [n for n in names if scores[n] < IDENTIFIABLE],
            "insensitive": [n for n in names if n not in sensitive],
            "unidentifiable_combinations": combos[:8],
            "method": "SVD of J_facts diag(prior sigma); score = sum of squared "
                      f"components in right singular vectors of singular values >= "
                      f"{threshold:g}; identifiable when >= {IDENTIFIABLE:g}"}


def screen_identifiability(screen_out, fitted, priors):
    """Identifiability among every screened parameter, from the screen's secants: the
    facts' change between the two ends of each range (sigma) over the coordinate's span.
    Not local (a range-wide secant at the published vehicle), but over all parameters,
    where the fit's own score is among the fitted few only."""
    names = [r["name"] for r in screen_out["rows"]]
    coords = [Coordinate(priors[n]) for n in names]
    jac = np.zeros((len(fitted), len(names)))
    for j, (row, c) in enumerate(zip(screen_out["rows"], coords, strict=True)):
        pts = [(0.0, np.zeros(len(fitted)))]
        for end in row["ends"].values():
            d = [0.0 if v is None else v for v in end["change_sigma"].values()]
            pts.append((c.coordinate(end["setting"]), np.array(d)))
        (x_lo, d_lo), (x_hi, d_hi) = min(pts, key=lambda t: t[0]), max(pts, key=lambda t: t[0])
        if x_hi > x_lo:
            jac[:, j] = (d_hi - d_lo) / (x_hi - x_lo)
    return identifiability(jac, coords, np.zeros(len(names)))


def all_parameter_jacobian(vehicle, priors, facts, settings, evaluator, *, step):
    """The facts' local Jacobian (sigma per unit coordinate) over every prior parameter at
    ``settings`` (the others published), by forward differences of ``step`` (inward at a
    range end): ``(jac, coords, x)``."""
    from nibble_drake.analysis.calibration.priors import vehicle_at

    coords = [Coordinate(p) for p in priors]
    x = np.array([c.coordinate(settings.get(c.prior.name, c.prior.nominal)) for c in coords])
    sig = np.array([f.uncertainty for f in facts])
    base = np.array(evaluator(vehicle_at(vehicle, priors, settings), facts), dtype=float)
    jac = np.zeros((len(facts), len(coords)))
    for j, c in enumerate(coords):
        h = step if x[j] + step <= c.upper else -step
        trial = dict(settings)
        trial[c.prior.name] = c.setting(x[j] + h)
        vals = evaluator(vehicle_at(vehicle, priors, trial), facts)
        jac[:, j] = np.array([0.0 if v is None else (v - b) / sg
                              for v, b, sg in zip(vals, base, sig, strict=True)]) / h
    return jac, coords, x


def overall_identifiable(ident):
    """The parameters the report calls identifiable: identifiable among the fitted ones
    and, after a screen, among every prior parameter at the solution too."""
    ok = set(ident["identifiable"])
    if "at_solution" in ident:
        ok &= set(ident["at_solution"]["identifiable"])
    return [n for n in ident["scores"] if n in ok]
