"""Any vehicle parameter as a candidate cause (issue 17): parameter effects.

A **parameter effect** ``param:NAME`` (NAME a dotted vehicle-file key, e.g.
``suspension.tie_rod_stiffness``, or a derived factor of
:data:`~nibble_drake.analysis.studies.vehicle_sensitivity.DERIVED`) scales one vehicle
parameter by a bounded factor ``scale`` (:data:`SCALE_BOUNDS`, fitted in log scale). It
is an :class:`~nibble_drake.analysis.gap.model.effects.Effect` with a ``vehicle`` hook: the
:class:`~nibble_drake.analysis.gap.model.param_forward.ParamForwardModel` re-linearises the
changed vehicle at the nodes of a log-scale grid (:data:`GRID_NODES`, ratio 2^(1/4)) and
interpolates the state space between them, cubically in ``ln scale``, the friction
operating state re-solved on it (:attr:`ParameterEffect.interpolation`; friction
parameters interpolate the predicted phasors); tested against the exact re-linearisation
between nodes. Its ``subsystem`` is the parameter's group (:data:`GROUP_SUBSYSTEM`).

The screen that ranks every parameter by the gap a change of it explains is
:mod:`~nibble_drake.analysis.gap.fit.screen`.
"""

import dataclasses as dc
import math

from nibble_drake.analysis.gap.model.effects import Effect, effect_by_name
from nibble_drake.errors import InputError

__all__ = ["GRID_NODES", "GROUP_SUBSYSTEM", "PARAM_PREFIX", "SCALE_BOUNDS", "ParameterEffect",
           "effect_named", "is_param", "param_effect", "parse_param_effects", "valid_parameter"]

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
