"""An effect's parameters on the unit scale the fits work in, and back.

Every fit, interval, Jacobian and prior of the diagnosis and the test planner works in
unit-scaled parameters ``u`` in [0, 1] across an effect's ``bounds``; a parameter in the
effect's ``log_parameters`` (the ``param:`` effects' ``scale``, a factor 0.25-4) is
scaled in log, the others linearly:

``value = lo (hi / lo) ** u`` (log) or ``value = lo + u (hi - lo)`` (linear).

:func:`to_unit` and :func:`from_unit` are the two directions for one effect,
:func:`combo_from_unit` / :func:`unit_of_combo` for a list of effects (the fits' parameter
vector: each effect's parameters in order), :func:`between` interpolates between two
values of a parameter in its own scale (the synthesis's magnitude), and :func:`unit_step`
turns a standard deviation on the unit scale into the parameter's unit at a value.
"""

import math

import numpy as np

__all__ = ["between", "combo_from_unit", "from_unit", "to_unit", "unit_of_combo", "unit_step",
           "value_at"]


def _is_log(eff, p):
    return p in getattr(eff, "log_parameters", ())


def to_unit(eff, values):
    """The unit-scaled parameters (list, effect order) of ``values`` (``{parameter: value}``
    in the parameters' own units); not clipped."""
    out = []
    for p in eff.parameters:
        lo, hi = eff.bounds[p]
        v = values[p]
        out.append(math.log(v / lo) / math.log(hi / lo) if _is_log(eff, p)
                   else (v - lo) / (hi - lo))
    return out


def value_at(eff, p, u):
    """Parameter ``p`` (its unit) at the unit-scaled ``u`` (not clipped)."""
    lo, hi = eff.bounds[p]
    return lo * (hi / lo) ** u if _is_log(eff, p) else lo + u * (hi - lo)


def from_unit(eff, u, fixed=None):
    """``{parameter: value}`` of the unit-scaled ``u`` (effect order), each clipped to
    [0, 1] first, over the ``fixed`` values (other keys the effect takes)."""
    vals = dict(fixed or {})
    for p, x in zip(eff.parameters, u, strict=True):
        vals[p] = value_at(eff, p, float(np.clip(x, 0.0, 1.0)))
    return vals


def combo_from_unit(effects, x):
    """``[(effect, values)]`` of ``effects`` (``[(effect, fixed values)]``) at the
    parameter vector ``x`` (the effects' parameters in order, unit scale)."""
    out, k = [], 0
    for eff, fixed in effects:
        n = len(eff.parameters)
        out.append((eff, from_unit(eff, x[k:k + n], fixed)))
        k += n
    return out


def unit_of_combo(combo):
    """The parameter vector (unit scale, clipped to [0, 1]) of ``[(effect, values)]``."""
    x = [u for eff, values in combo for u in to_unit(eff, values)]
    return np.clip(np.array(x, dtype=float), 0.0, 1.0)


def unit_step(eff, p, value, du):
    """The change of parameter ``p`` (its unit) at ``value`` for a change ``du`` on the
    unit scale, to first order: ``du (hi - lo)`` linear, ``du value ln(hi / lo)`` log."""
    lo, hi = eff.bounds[p]
    return du * value * math.log(hi / lo) if _is_log(eff, p) else du * (hi - lo)


def between(eff, p, a, b, t):
    """The value a fraction ``t`` of the way from ``a`` to ``b`` in parameter ``p``'s own
    scale: ``a (b / a) ** t`` for a log parameter, ``a + t (b - a)`` otherwise."""
    return a * (b / a) ** t if _is_log(eff, p) else a + t * (b - a)
