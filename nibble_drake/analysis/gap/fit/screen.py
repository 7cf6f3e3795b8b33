"""The parameter screen (issue 17): every vehicle parameter ranked by the gap it explains.

The **screen** (:func:`screen_parameters`) ranks every scalable parameter
(:func:`screen_names`) by how much of the gap a change of it explains: the weighted
residual vector of the diagnosis (:func:`~nibble_drake.analysis.gap.fit.weights.
residual_vector`) at ``scale`` = 1/2, 1, 2 (each the forward model re-linearised, friction
re-balanced: secant gradients in ``ln scale``), a quadratic in ``ln scale`` per residual,
minimised over the bounds; score = the in-sample shrink of the residual norm at the best
scale. A parameter whose changed vehicle cannot be solved (no curb equilibrium, a
singular linearisation) is skipped and listed with the reason, never fatal.
"""

import math

import numpy as np

from nibble_drake.analysis.gap.model.param_effects import (
    GROUP_SUBSYSTEM,
    PARAM_PREFIX,
    SCALE_BOUNDS,
    param_effect,
)
from nibble_drake.errors import InputError, SimulationError

__all__ = ["SCREEN_EXCLUDED", "SCREEN_FIT", "screen_candidates", "screen_names",
           "screen_parameters"]

SCREEN_EXCLUDED = {
    "tire.rolling_radius": "the wheel frequency is measured (wheel angle), not derived",
    "tire.rim_radius": "where the weights sit: part of the recorded excitation",
    "suspension.curb_lca_angle": "an angle of the curb geometry, not a scalable property",
    "suspension.corner_load": "the operating load, not a design parameter",
    "friction.iwan.smoothing_exponent": "numerical smoothing of the sliders",
}
"""Parameters the screen leaves out (with the reason); ``--effects param:`` takes them."""


def screen_names(vehicle):
    """The parameters the screen ranks: every numeric, nonzero, physical vehicle-file key
    (:func:`~nibble_drake.analysis.studies.vehicle_sensitivity.parameter_names`, friction
    slip keys included) but :data:`SCREEN_EXCLUDED`."""
    from nibble_drake.analysis.studies.vehicle_sensitivity import parameter_names

    return [n for n in parameter_names(vehicle) if n not in SCREEN_EXCLUDED
            and n.split(".")[0] in GROUP_SUBSYSTEM]


SCREEN_STEP = math.log(2.0)
"""Secant step of the screen in ``ln scale`` (scale 1/2 and 2)."""


def screen_parameters(problem, residual, names, *, progress=None, skipped=None):
    """Rank ``names`` by the gap a change of each explains (see the module docstring).

    Args:
        problem: diagnose's ``_Problem`` (runs, features, forward model).
        residual: callable ``combo -> weighted residual vector`` over all runs.
        names: dotted parameter names.
        skipped: optional list; each parameter the screen cannot evaluate (its changed
            vehicle has no curb equilibrium, a singular linearisation, ...) is appended
            as ``{"name", "reason"}``.

    Returns:
        list of ``{"name", "subsystem", "score", "scale", "gap_ratio"}`` sorted by score
        (descending): ``score`` = 1 - |r(best)| / |r(nominal)| (in sample), ``scale`` the
        best factor within the bounds, ``gap_ratio`` = |r(best)| / |r(nominal)|.
    """
    say = progress or (lambda _m: None)
    r0 = residual([])
    n0 = float(np.linalg.norm(r0))
    h = SCREEN_STEP
    lo, hi = (math.log(b) for b in SCALE_BOUNDS)
    deltas = np.linspace(lo, hi, 161)
    out = []
    for k, name in enumerate(names):
        eff = param_effect(PARAM_PREFIX + name)
        try:
            rm = residual([(eff, {"scale": math.exp(-h), "_node": True})])
            rp = residual([(eff, {"scale": math.exp(h), "_node": True})])
        except (InputError, SimulationError, ValueError, np.linalg.LinAlgError) as e:
            reason = str(e).splitlines()[0] if str(e) else type(e).__name__
            say(f"diagnose: screen {name}: skipped ({reason})")
            if skipped is not None:
                skipped.append({"name": PARAM_PREFIX + name,
                                "reason": f"{type(e).__name__}: {reason}"})
            continue
        if rm.shape != r0.shape or rp.shape != r0.shape:
            if skipped is not None:
                skipped.append({"name": PARAM_PREFIX + name,
                                "reason": "the changed vehicle logs other channels"})
            continue
        b = (rp - rm) / (2 * h)
        c = (rp - 2 * r0 + rm) / (2 * h * h)
        norms = [float(np.linalg.norm(r0 + b * d + c * d * d)) for d in deltas]
        j = int(np.argmin(norms))
        ratio = norms[j] / n0 if n0 > 0 else 1.0
        out.append({"name": PARAM_PREFIX + name, "subsystem": eff.subsystem,
                    "score": round(1.0 - ratio, 5), "scale": round(math.exp(deltas[j]), 4),
                    "gap_ratio": round(ratio, 5)})
        if (k + 1) % 10 == 0:
            say(f"diagnose: screened {k + 1}/{len(names)} parameters")
    out.sort(key=lambda r: -r["score"])
    return out


SCREEN_FIT = 3
"""How many of the screen's best parameters are fitted as candidates (``--screen-params``)."""


def screen_candidates(problem, residual, vehicle, library, *, fit=SCREEN_FIT, progress=None,
                      skipped=None):
    """``diagnose --screen-params``: the screen of every :func:`screen_names` parameter
    (:func:`screen_parameters`); its best ``fit`` with a positive score are appended to
    ``library`` (the candidate list, in place). Returns the screen (``parameter_screen``);
    the parameters it could not evaluate go to ``skipped`` (``parameter_screen_skipped``)."""
    say = progress or (lambda _m: None)
    say("diagnose: screening the vehicle parameters")
    screen = screen_parameters(problem, residual, screen_names(vehicle), progress=say,
                               skipped=skipped)
    for r in screen[:fit]:
        eff = param_effect(r["name"])
        if r["score"] > 0 and eff not in library:
            library.append(eff)
    return screen
