"""The fitting problem of a diagnosis: runs, their features, the forward model, the fits.

:class:`FitProblem` holds the usable runs' features and the forward model; it predicts
the runs under a combination of effects (with each run's unknown phases aligned,
:mod:`~nibble_drake.analysis.gap.fit.align`), forms the log ratios, and fits effects'
unit-scaled parameters by bounded least squares (:func:`scipy.optimize.least_squares`,
weights :mod:`~nibble_drake.analysis.gap.fit.weights`) with the build tolerance projected
out as nuisance (:mod:`~nibble_drake.analysis.gap.fit.nuisance`). :func:`squared_gaps`,
:func:`overall_gap` and :func:`per_channel_gap` aggregate the gap (rms complex log ratio
net of the noise, dimensionless) over runs and channels.
"""

import copy
import math

import numpy as np
from scipy.optimize import least_squares, minimize_scalar

from nibble_drake.analysis.gap.fit import nuisance as tol
from nibble_drake.analysis.gap.fit.align import align
from nibble_drake.analysis.gap.fit.locate import log_ratios, squared_gap
from nibble_drake.analysis.gap.fit.weights import FIT_FLOOR, FIT_FLOOR_2, residual_vector
from nibble_drake.analysis.gap.model.scaling import combo_from_unit
from nibble_drake.analysis.gap.model.tolerance import tolerance_hook

__all__ = ["FitProblem", "overall_gap", "per_channel_gap", "squared_gaps"]


def squared_gaps(ratios):
    """Per run: {channel: squared gap net of the noise} (``locate.squared_gap``; the means
    are clipped at 0 in :func:`overall_gap`, :func:`per_channel_gap`)."""
    return [{c: squared_gap(v) for c, v in r.items()} for r in ratios]


def overall_gap(sq, idx=None):
    idx = range(len(sq)) if idx is None else idx
    vals = [v for i in idx for v in sq[i].values()]
    return math.sqrt(max(float(np.mean(vals)), 0.0)) if vals else 0.0


def per_channel_gap(sq, idx=None):
    idx = range(len(sq)) if idx is None else idx
    chans = sorted({c for i in idx for c in sq[i]})
    return {c: math.sqrt(max(float(np.mean([sq[i][c] for i in idx if c in sq[i]])), 0.0))
            for c in chans}


class FitProblem:
    """The runs, their features and the forward model, with fitting helpers; with
    ``tolerance`` the build tolerance is nuisance in every fit (:class:`tol.Nuisance`), and
    significance and the first effect are judged beyond it (docs/gap.md)."""

    def __init__(self, features, forward, *, tolerance=True):
        self.features = features
        self.forward = forward
        self.mask = [set(f.phasors) for f in features]
        self.friction_offset = {}
        if forward.friction == "operating":
            for i, f in enumerate(features):
                if f.needs_alignment and f.reference.free_offset(f.run):
                    self.friction_offset[i] = self._nominal_offset(i)
        idx = list(range(len(features)))
        self.tol = tol.Nuisance(tol.sensitivities(lambda hook: [
            {c: np.array([v[0], v[2]]) for c, v in r.items()}
            for r in self.ratios(idx, [], core_hook=hook)]) if tolerance else None,
            (FIT_FLOOR, FIT_FLOOR_2))

    def with_features(self, features):
        """This problem (forward model, masks, friction offsets, nuisance) over other
        features of the same runs (e.g. with measurement faults corrected)."""
        other = copy.copy(self)
        other.features = features
        return other

    def _nominal_offset(self, i):
        """The unknown wheel offset of run i fitted under the nominal model with the friction
        state re-balanced at every trial offset (the friction amplitude depends on it):
        a 10-degree grid refined by a bounded scalar search. Kept for the friction state
        while effects are fitted (the offset itself is re-fitted in ``align``)."""
        f = self.features[i]

        def cost(d):
            parts = self.forward.predict(f.run, channels=sorted(self.mask[i]),
                                         reference=f.reference, parts=True, friction_offset=d)
            return align(f, parts, with_offset=True, fixed_offset=d)[2]

        grid = np.linspace(0.0, 2 * np.pi, 36, endpoint=False)
        costs = [cost(d) for d in grid]
        d0 = grid[int(np.argmin(costs))]
        step = grid[1] - grid[0]
        sol = minimize_scalar(cost, bounds=(d0 - step, d0 + step), method="bounded",
                              options={"xatol": 1e-4})
        return float(sol.x)

    def predictions(self, idx, combo, core_hook=None):
        out = []
        for i in idx:
            f = self.features[i]
            if f.needs_alignment:
                parts = self.forward.predict(f.run, effects=combo, channels=sorted(self.mask[i]),
                                             reference=f.reference, parts=True,
                                             core_hook=core_hook)
                if i in self.friction_offset:  # friction state at the nominal's offset
                    parts = self.forward.predict(
                        f.run, effects=combo, channels=sorted(self.mask[i]),
                        reference=f.reference, parts=True,
                        friction_offset=self.friction_offset[i], core_hook=core_hook)
                out.append(align(f, parts))
            else:
                out.append(self.forward.predict(f.run, effects=combo,
                                                channels=sorted(self.mask[i]),
                                                reference=f.reference, core_hook=core_hook))
        return out

    def ratios(self, idx, combo, core_hook=None):
        feats = [self.features[i] for i in idx]
        return log_ratios(feats, self.predictions(idx, combo, core_hook))

    def heldout_ratios(self, idx, combo, z):
        """Log ratios of runs ``idx`` under ``combo`` with the build-tolerance deviations
        ``z`` (sigma, fitted on other runs). For a library effect (a perturbation of the
        nominal) the linearised nuisance (:meth:`~.nuisance.Nuisance.adjusted`, its
        sensitivities on the nominal, as in the fit). For a ``param:`` effect (the vehicle
        itself changed and re-linearised) exactly, as the core transform
        (``model.tolerance.tolerance_hook``) of the changed vehicle: the nominal's
        sensitivities near a sharp nominal resonance are not the changed vehicle's (issue 25:
        a held-out run of the halved tie rod got a gap of 1.95 from them). Exact for every
        effect was tried and not kept: it moves a library effect's own excitation with the
        tire's transmission, which the fit's linearised nuisance did not (the default road
        check's second-order cases' held-out gaps 0.024 -> 0.083, above the limit)."""
        if self.tol.sens is None or len(z) == 0:
            return self.ratios(idx, combo)
        if not any(getattr(e, "is_parameter", False) for e, _ in combo):
            return self.tol.adjusted(self.ratios(idx, combo), idx, z)
        return self.ratios(idx, combo, core_hook=tolerance_hook(tol.deviations(z)))

    @staticmethod
    def combo(effects, x):
        """``[(effect, values)]`` at the unit-scaled parameter vector ``x``
        (:func:`~nibble_drake.analysis.gap.model.scaling.combo_from_unit`)."""
        return combo_from_unit(effects, x)

    def fit(self, effects, idx, starts):
        """Fit the parameters of ``effects`` on runs ``idx`` (with the tolerance nuisance
        projected out at every trial); return (x, cost, nuisance z in sigma)."""
        def fun_z(x):
            ratios = self.ratios(idx, self.combo(effects, x))
            r, z = self.tol.fit(residual_vector(ratios), ratios, idx)
            return np.concatenate([r, tol.PRIOR_WEIGHT * z]), z

        if not any(len(x0) for x0 in starts):  # no effect parameters: the nuisance alone
            r, z = fun_z(np.zeros(0))
            return np.zeros(0), 0.5 * float(r @ r), z
        best = None
        for x0 in starts:
            try:
                sol = least_squares(lambda x: fun_z(x)[0], x0, bounds=(0.0, 1.0),
                                    diff_step=1e-3, max_nfev=40 * (len(x0) + 1), x_scale=1.0)
            except (ValueError, np.linalg.LinAlgError):
                continue
            if best is None or sol.cost < best[1]:
                best = (sol.x, float(sol.cost))
        return None if best is None else (best[0], best[1], fun_z(best[0])[1])
