"""90 % intervals of the fitted effect parameters (the ``uncertainty.parameters_90`` key).

The selected effects' parameters are fitted jointly on all runs by weighted least squares
(``diagnose._Problem.fit``). Their interval is the linearised one of nonlinear regression
with the runs as the independent units, as the gap's bootstrap is over runs: the Jacobian
``J_i`` of run i's weighted residuals ``r_i`` at the fit (central differences in the
unit-scaled parameters), the cluster-robust (sandwich) covariance
``n/(n-p) B (sum_i J_i^T r_i r_i^T J_i) B`` with ``B = (sum_i J_i^T J_i)^+`` (the misfit
actually left sets the width, and the channels of one run are not taken as independent),
``t_{0.95, n-p} sigma`` for n runs and p parameters; combined in quadrature with the
parameter shift a systematic error of the fit's floor (``FIT_FLOOR``, 3 % in amplitude
and 0.03 rad in phase, per channel, the same in every run: a gauge calibration, a
nominal parameter a few per cent off) would cause, ``1.645 sigma_sys`` (a bias the
scatter over runs cannot show); mapped to the parameters' units on the fit's own scale
(log for a ``param:`` scale: :mod:`~nibble_drake.analysis.gap.model.scaling`) and
clipped to their bounds. ``2 p + 1`` evaluations of the forward model over the runs; no
refit.
"""

import math

import numpy as np
from scipy import stats

from nibble_drake.analysis.gap.fit import weights as wts
from nibble_drake.analysis.gap.model.scaling import unit_of_combo, value_at

__all__ = ["parameter_intervals"]

STEP = 1e-3
"""Finite-difference step in the unit-scaled parameters (the fit's ``diff_step``)."""


def parameter_intervals(problem, selected, fitted, residual_vector, *, floor=0.0,
                        level=0.90):
    """``{effect: {parameter: [low, high]}}`` at ``level`` for the fitted ``selected``.

    Args:
        problem: the diagnosis' ``_Problem`` (features and forward model).
        selected: the selected :class:`~nibble_drake.analysis.gap.model.effects.Effect` list.
        fitted: ``{effect: {parameter: value}}`` (parameters' own units).
        residual_vector: callable(ratios) -> weighted residual array (the fit's,
            :func:`~nibble_drake.analysis.gap.fit.weights.residual_vector`).
        floor: the systematic relative error per channel (amplitude, and phase in rad)
            common to all runs that the fit's weights assume (``diagnose.FIT_FLOOR``).
        level: two-sided coverage.
    """
    if not selected or any(e.name not in fitted for e in selected):
        return {}
    combo = [(e, {}) for e in selected]
    x0 = unit_of_combo([(e, fitted[e.name]) for e in selected])
    idx = list(range(len(problem.features)))

    def res(x):  # per run: its weighted residuals
        ratios = problem.ratios(idx, problem.combo(combo, x))
        return [residual_vector([r]) for r in ratios], ratios

    r0, ratios0 = res(x0)
    n, p = len(r0), x0.size
    if n <= p:
        return {}
    jac = [np.empty((r.size, p)) for r in r0]
    for k in range(p):
        up, dn = x0.copy(), x0.copy()
        up[k] = min(1.0, x0[k] + STEP)
        dn[k] = max(0.0, x0[k] - STEP)
        for j, a, b in zip(jac, res(up)[0], res(dn)[0], strict=True):
            j[:, k] = (a - b) / (up[k] - dn[k])
    bread = np.linalg.pinv(sum(j.T @ j for j in jac))
    meat = sum(np.outer(j.T @ r, j.T @ r) for j, r in zip(jac, r0, strict=True))
    cov_runs = n / (n - p) * bread @ meat @ bread
    # a systematic error of `floor` in one channel's order-1 amplitude (or phase), the same
    # in every run, moves the fit by -B sum_i J_i^T dr_i
    push = {}
    for j, ratio in zip(jac, ratios0, strict=True):
        for m, c in enumerate(sorted(ratio)):
            w1 = wts.weights(ratio[c][1], ratio[c][3], (floor, wts.FIT_FLOOR_2))[0] \
                if floor > 0 else 0.0
            for part in (wts.ORDER1_AMPLITUDE, wts.ORDER1_PHASE):
                key = (c, part)
                push[key] = push.get(key, 0.0) + j[wts.ROWS_PER_CHANNEL * m + part] * w1
    cov_sys = sum(np.outer(bread @ g, bread @ g) for g in push.values()) * floor**2 \
        if push else np.zeros((p, p))
    half = np.sqrt(stats.t.ppf(0.5 + level / 2, n - p) ** 2 * np.clip(np.diag(cov_runs), 0, None)
                   + stats.norm.ppf(0.5 + level / 2) ** 2 * np.clip(np.diag(cov_sys), 0, None))
    out, k = {}, 0
    for e in selected:
        out[e.name] = {}
        for prm in e.parameters:
            lo, hi = e.bounds[prm]
            a, b = value_at(e, prm, x0[k] - half[k]), value_at(e, prm, x0[k] + half[k])
            if not (math.isfinite(a) and math.isfinite(b)):
                a, b = lo, hi
            out[e.name][prm] = [_round(max(lo, a)), _round(min(hi, b))]
            k += 1
    return out


def _round(v):
    """Four significant digits."""
    return float(f"{float(v):.4g}")
