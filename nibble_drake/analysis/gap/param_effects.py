"""Any vehicle parameter as a candidate cause (issue 17): parameter effects and the screen.

A **parameter effect** ``param:NAME`` (NAME a dotted vehicle-file key, e.g.
``suspension.tie_rod_stiffness``, or a derived factor of
:data:`~nibble_drake.analysis.studies.vehicle_sensitivity.DERIVED`) scales one vehicle
parameter by a bounded factor ``scale`` (:data:`SCALE_BOUNDS`, fitted in log scale). It
is an :class:`~nibble_drake.analysis.gap.effects.Effect` with a ``vehicle`` hook: the
:class:`~nibble_drake.analysis.gap.param_forward.ParamForwardModel` re-linearises the
changed vehicle at the nodes of a log-scale grid (:data:`GRID_NODES`, ratio 2^(1/4)) and
interpolates the state space between them, cubically in ``ln scale``, the friction
operating state re-solved on it (:attr:`ParameterEffect.interpolation`; friction
parameters interpolate the predicted phasors); tested against the exact re-linearisation
between nodes. Its ``subsystem`` is the parameter's group (:data:`GROUP_SUBSYSTEM`).

The **screen** (:func:`screen_parameters`) ranks every scalable parameter
(:func:`screen_names`) by how much of the gap a change of it explains: the weighted
residual vector of the diagnosis (diagnose.py) at ``scale`` = 1/2, 1, 2 (each the
forward model re-linearised, friction re-balanced: secant gradients in ``ln scale``),
a quadratic in ``ln scale`` per residual, minimised over the bounds; score = the
in-sample shrink of the residual norm at the best scale.
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake.analysis.gap.effects import Effect, effect_by_name
from nibble_drake.errors import InputError

__all__ = ["GRID_NODES", "PARAM_PREFIX", "SCALE_BOUNDS", "SCREEN_FIT", "ParameterEffect",
           "effect_named", "is_param", "param_effect", "parse_param_effects",
           "screen_candidates", "screen_names", "screen_parameters", "valid_parameter"]

PARAM_PREFIX = "param:"
"""Prefix of a parameter effect's name (``param:suspension.tie_rod_stiffness``)."""
SCALE_BOUNDS = (0.25, 4.0)
"""Bounds of a parameter effect's scale factor (-)."""
GRID_NODES = tuple(float(2.0 ** (k / 4)) for k in range(-8, 9))
"""Re-linearised nodes of the scale (0.25 .. 4, ratio 2^(1/4))."""
GROUP_SUBSYSTEM = {"tire": "tire", "suspension": "suspension", "steering": "steering",
                   "friction": "steering"}
"""Vehicle-file group -> the subsystem a parameter effect reports (the steering friction
is part of the steering gear)."""
HELP_NAMES = ("valid names: the dotted vehicle-file keys of tire, suspension, steering, "
              "friction (nibble-drake vehicle show; nibble_drake/params.py), or the "
              "parameter_screen of diagnose --screen-params")

SCREEN_EXCLUDED = {
    "tire.rolling_radius": "the wheel frequency is measured (wheel angle), not derived",
    "tire.rim_radius": "where the weights sit: part of the recorded excitation",
    "suspension.curb_lca_angle": "an angle of the curb geometry, not a scalable property",
    "suspension.corner_load": "the operating load, not a design parameter",
    "friction.iwan.smoothing_exponent": "numerical smoothing of the sliders",
}
"""Parameters the screen leaves out (with the reason); ``--effects param:`` takes them."""

_EFFECTS = {}


def is_param(name):
    """True when ``name`` is a parameter effect's name (``param:...``)."""
    return str(name).startswith(PARAM_PREFIX)


def valid_parameter(key, vehicle=None):
    """Check a dotted parameter name against the vehicle's dataclasses (default: the
    built-in vehicle): a numeric, nonzero key of tire/suspension/steering/friction, or a
    derived factor. InputError (naming ``--effects`` and where valid names are) otherwise."""
    from nibble_drake.analysis.studies.vehicle_sensitivity import DERIVED
    from nibble_drake.params import Vehicle

    if key in DERIVED:
        return key
    obj = Vehicle() if vehicle is None else vehicle
    parts = str(key).split(".")
    ok = parts[0] in GROUP_SUBSYSTEM
    for part in parts:
        if not ok or not dc.is_dataclass(obj) or part not in {f.name for f in dc.fields(obj)}:
            ok = False
            break
        obj = getattr(obj, part)
    if ok and (isinstance(obj, bool) or not isinstance(obj, int | float)
               or not math.isfinite(obj) or obj == 0):
        ok = False
    if not ok:
        raise InputError(f"--effects: {PARAM_PREFIX}{key}: not a numeric, nonzero vehicle "
                         f"parameter ({HELP_NAMES})")
    return key


def parse_param_effects(token, vehicle=None):
    """``param:NAME[,NAME...]`` -> the effect names ``param:NAME`` (validated)."""
    body = str(token)[len(PARAM_PREFIX):]
    keys = [k.strip() for k in body.split(",")]
    if not body.strip() or not all(keys):
        raise InputError(f"--effects: expected param:NAME[,NAME...], got {token!r} "
                         f"({HELP_NAMES})")
    return [PARAM_PREFIX + valid_parameter(k, vehicle) for k in keys]


class ParameterEffect(Effect):
    """One vehicle parameter off by a factor ``scale`` (bounds :data:`SCALE_BOUNDS`).

    ``vehicle`` replaces the parameter's value ``p`` by ``scale x p`` (a derived factor:
    by ``scale``), the forward model re-linearises on :data:`GRID_NODES` and interpolates.
    ``synth_magnitude`` is the scale a synthetic truth uses (default 0.5).
    """

    parameters = ("scale",)
    bounds = {"scale": SCALE_BOUNDS}
    nominal = {"scale": 1.0}
    log_parameters = ("scale",)
    grid = ("scale", GRID_NODES)
    interpolation = "matrices"  # forward.py: state spaces interpolated (cubic in ln scale)
    is_parameter = True

    def __init__(self, key, synth_scale=0.5):
        self.key = key
        self.name = PARAM_PREFIX + key
        self.subsystem = GROUP_SUBSYSTEM[key.split(".")[0]]
        self.synth_magnitude = {"scale": float(synth_scale)}
        self._vehicles = {}  # (id(vehicle), scale) -> (vehicle, changed vehicle)
        if key.split(".")[0] == "friction":  # the contacts themselves change: phasors
            self.interpolation = "cubic"

    def vehicle(self, vehicle, values):
        from nibble_drake.analysis.studies.vehicle_sensitivity import (
            DERIVED,
            parameter_value,
            vehicle_with,
        )

        s = float(values["scale"])
        if s == 1.0:
            return vehicle
        hit = self._vehicles.get((id(vehicle), s))
        if hit is not None and hit[0] is vehicle:
            return hit[1]
        if self.key in DERIVED:
            changed = vehicle_with(vehicle, {self.key: s})
        else:
            changed = vehicle_with(vehicle, {self.key: parameter_value(vehicle, self.key) * s})
        if len(self._vehicles) > 256:
            self._vehicles.clear()
        self._vehicles[(id(vehicle), s)] = (vehicle, changed)  # keeps the key's id alive
        return changed

    def to_dict(self):
        return {**super().to_dict(), "parameter": self.key}


def param_effect(name, vehicle=None):
    """The (cached) :class:`ParameterEffect` of ``param:NAME``."""
    key = str(name)[len(PARAM_PREFIX):]
    eff = _EFFECTS.get(key)
    if eff is None:
        valid_parameter(key, vehicle)
        eff = _EFFECTS[key] = ParameterEffect(key)
    return eff


def effect_named(name):
    """A library effect or a ``param:NAME`` effect by name (InputError otherwise)."""
    return param_effect(name) if is_param(name) else effect_by_name(name)


def screen_names(vehicle):
    """The parameters the screen ranks: every numeric, nonzero, physical vehicle-file key
    (:func:`~nibble_drake.analysis.studies.vehicle_sensitivity.parameter_names`, friction
    slip keys included) but :data:`SCREEN_EXCLUDED`."""
    from nibble_drake.analysis.studies.vehicle_sensitivity import parameter_names

    return [n for n in parameter_names(vehicle) if n not in SCREEN_EXCLUDED
            and n.split(".")[0] in GROUP_SUBSYSTEM]


SCREEN_STEP = math.log(2.0)
"""Secant step of the screen in ``ln scale`` (scale 1/2 and 2)."""


def screen_parameters(problem, residual, names, *, progress=None):
    """Rank ``names`` by the gap a change of each explains (see the module docstring).

    Args:
        problem: diagnose's ``_Problem`` (runs, features, forward model).
        residual: callable ``combo -> weighted residual vector`` over all runs.
        names: dotted parameter names.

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
        except (InputError, ValueError, np.linalg.LinAlgError) as e:
            say(f"diagnose: screen {name}: skipped ({e})")
            continue
        if rm.shape != r0.shape or rp.shape != r0.shape:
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


def screen_candidates(problem, residual, vehicle, library, *, fit=SCREEN_FIT, progress=None):
    """``diagnose --screen-params``: the screen of every :func:`screen_names` parameter
    (:func:`screen_parameters`); its best ``fit`` with a positive score are appended to
    ``library`` (the candidate list, in place). Returns the screen (``parameter_screen``)."""
    say = progress or (lambda _m: None)
    say("diagnose: screening the vehicle parameters")
    screen = screen_parameters(problem, residual, screen_names(vehicle), progress=say)
    for r in screen[:fit]:
        eff = param_effect(r["name"])
        if r["score"] > 0 and eff not in library:
            library.append(eff)
    return screen
