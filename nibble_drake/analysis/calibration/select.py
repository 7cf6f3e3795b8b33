"""Which parameters a screened calibration fits: a greedy forward selection on the
screen's one-sided secants (no more evaluations).

The screen moved every parameter to each end of its range alone; the facts' change from
the published vehicle to an end over the coordinate's span is that side's secant. The
facts are taken as linear in each parameter on the side it is moved to, and additive:
``r(x) = r0 + sum_j s_j x_j`` (sigma) with the prior term ``x_j / sigma_j``. Starting from
no parameter, each step adds the (parameter, side) whose bounded linear least squares
(:func:`scipy.optimize.lsq_linear`, the selected ones kept on their sides) lowers the
total chi^2 most, while it lowers it by at least ``minimum``. Unlike ranking each
parameter alone, this sees two parameters that explain the facts only together (a
friction element's breakaway and stiffness, each partly moving the rig resonances) and
does not pick a second parameter that only repeats the first's correction. The linear
solution of the selected set is offered to the fit as a start (:func:`linear_start`).
"""

import numpy as np

from nibble_drake.analysis.calibration.identify import Coordinate


def side_secants(row, coord):
    """``{"low"|"high": (x_end, secant)}`` of one screen row (secant: sigma per unit x)."""
    out = {}
    for side, end in row["ends"].items():
        x_end = coord.coordinate(end["setting"])
        if x_end == 0 or None in end["change_sigma"].values():
            continue
        out[side] = (x_end, np.array(list(end["change_sigma"].values()), dtype=float) / x_end)
    return out


def _solve(r0, cols, bounds, sigmas):
    from scipy.optimize import lsq_linear

    a = np.vstack([np.column_stack(cols), np.diag(1.0 / np.array(sigmas))])
    b = np.concatenate([-r0, np.zeros(len(cols))])
    lo, hi = zip(*bounds, strict=True)
    sol = lsq_linear(a, b, bounds=(np.array(lo), np.array(hi)))
    res = a @ sol.x - b
    return sol.x, float(res @ res)


def forward_selection(rows, r0, priors, *, top=6, minimum=1.0):
    """Greedy selection (module docstring): ``(selected names in order, steps, x)``, x the
    linear solution of the selected set (fit coordinates), steps one dict per addition."""
    r0 = np.asarray(r0, dtype=float)
    cand = {}
    for row in rows:
        c = Coordinate(priors[row["name"]])
        for side, (x_end, s) in side_secants(row, c).items():
            sigma = c.sigma_up if x_end > 0 else c.sigma_down
            cand[(row["name"], side)] = (s, (min(0.0, x_end), max(0.0, x_end)), sigma)
    chosen, steps, x = [], [], np.zeros(0)
    cost = float(r0 @ r0)
    while len(chosen) < top:
        best = None
        names = {n for n, _ in chosen}
        for key in cand:
            if key[0] in names:
                continue
            keys = chosen + [key]
            xs, c = _solve(r0, [cand[k][0] for k in keys], [cand[k][1] for k in keys],
                           [cand[k][2] for k in keys])
            if best is None or c < best[1]:
                best = (key, c, xs)
        if best is None or cost - best[1] < minimum:
            break
        chosen.append(best[0])
        steps.append({"parameter": best[0][0], "side": best[0][1],
                      "linear_chi2": best[1], "reduction": cost - best[1]})
        cost, x = best[1], best[2]
    return [n for n, _ in chosen], steps, x
