"""Measured facts as data: the ``nibble-facts/1`` file format and its loader.

A facts file is YAML (optional ``name`` and ``description`` beside ``format``)::

    format: nibble-facts/1
    facts:
      - name: critical_speed_28g      # unique, [a-z0-9_]
        kind: critical_speed          # one of KINDS
        quantity: speed               # critical_speed only: speed | frequency | level
        conditions: {imbalance_g: 28, speed_range_mph: [60, 90]}
        value: 75.0                   # in ``unit``
        uncertainty: 1.44             # 1-sigma, in ``unit``
        unit: mph
        source: "abstract; ch. 7 ..." # where it is stated
        status: measured              # measured | derived (then a ``note`` is required)
        holdout: false                # optional: predicted, not fitted

The kinds (the model's value is computed by :mod:`.evaluate`):

``critical_speed``
    The speed of the peak order-1 steering-wheel angular acceleration of a road sweep,
    ``imbalance_g`` on the left rim, sought in ``speed_range_mph`` (default [60, 90]);
    ``quantity`` ``speed`` (mph, m/s, km/h), ``frequency`` (the wheel = order-1 frequency
    there, Hz) or ``level`` (the peak, deg/s^2 or rad/s^2).
``order1_amplitude``
    The order-1 amplitude of ``channel`` (:data:`CHANNELS`) at ``speed_mph`` /
    ``imbalance_g``.
``rig_resonance``
    The steering modal-test rig's resonance (peak SW acceleration, Hz) at a shaker force
    amplitude ``force_lbf`` (eq. 5.6's backbone); ``rig``: ``steering`` (isolated).
``tie_rod_force``
    The order-1 amplitude of a tie-rod force ``channel`` (default ``tie_rod_force``, the
    loaded left one) at ``speed_mph`` / ``imbalance_g``, N or lbf; ``gauge: true``: read by
    the strain gauge (the model's force x ``sensors.strain_gauge_gain``; default false).
``ratio``
    ``numerator`` over ``denominator`` (two :data:`CHANNELS`, order-1 amplitudes in SI)
    at ``speed_mph`` / ``imbalance_g``; unit ``-``.

Conditions are in edge units (:attr:`Fact.speed_mps` etc. give SI); ``condition`` is
``road`` (default) or ``shop``; what each kind needs is :data:`CONDITIONS`.

**Variations** (a fact about a *changed* vehicle): ``variation: {parameter: NAME, scale:
S}`` (a dotted vehicle-file key or a derived factor such as
``friction.iwan.stiffness_scale``) and ``change``: ``relative`` (q(S)/q(1) - 1, unit
``-``) or ``difference`` (q(S) - q(1), in the quantity's unit). A variation stated only in
words is **qualitative**: no ``value``/``uncertainty`` but ``expect`` ``decrease`` (< 0),
``increase`` (> 0), ``small`` (|change| <= ``threshold``) or ``large`` (|change| >=
``threshold``), checked by :meth:`Fact.agrees`.

Errors raise :class:`~nibble_drake.errors.InputError` naming the file, the fact, the key
and what was expected.
"""

import dataclasses as dc
import difflib
import math
import re
from importlib import resources
from pathlib import Path

import yaml

from nibble_drake import units
from nibble_drake.errors import InputError

FORMAT = "nibble-facts/1"
"""The ``format:`` value of a facts file."""

BUILTIN = {"thesis": "facts_thesis.yaml"}
"""Built-in fact sets (name -> file in ``nibble_drake/vehicles/``, where the package-data
glob ``vehicles/*.yaml`` ships it)."""

KINDS = ("critical_speed", "order1_amplitude", "rig_resonance", "tie_rod_force", "ratio")
STATUSES = ("measured", "derived")
QUANTITIES = {"speed": "speed", "frequency": "frequency", "level": "angular_acceleration"}
"""critical_speed quantity -> its dimension."""
CHANGES = ("relative", "difference")
EXPECTATIONS = ("decrease", "increase", "small", "large")
RIGS = ("steering",)
ROAD_CONDITIONS = ("road", "shop")
DEFAULT_SPEED_RANGE_MPH = (60.0, 90.0)

UNITS = {
    "mph": ("speed", units.MPH_TO_MPS), "m/s": ("speed", 1.0),
    "km/h": ("speed", units.KMH_TO_MPS), "Hz": ("frequency", 1.0),
    "deg/s^2": ("angular_acceleration", units.DEG_TO_RAD),
    "rad/s^2": ("angular_acceleration", 1.0),
    "deg/s": ("angular_rate", units.DEG_TO_RAD), "rad/s": ("angular_rate", 1.0),
    "deg": ("angle", units.DEG_TO_RAD), "rad": ("angle", 1.0),
    "N": ("force", 1.0), "lbf": ("force", units.LBF_TO_N),
    "m/s^2": ("acceleration", 1.0), "-": ("ratio", 1.0),
}
"""Unit -> (dimension, factor to SI)."""

CHANNELS = {
    "sw_accel": "angular_acceleration", "sw_rate": "angular_rate",
    "pinion_rate": "angular_rate", "tie_rod_force": "force",
    "tie_rod_force_right": "force", "rack_force": "force",
    "rack_acceleration": "acceleration", "rack_housing_acceleration": "acceleration",
    "knuckle_yaw_rate": "angular_rate", "knuckle_yaw_rate_right": "angular_rate",
    "toe_angle": "angle", "toe_angle_right": "angle",
    "hub_force_x": "force", "hub_force_x_right": "force",
    "hub_force_z": "force", "hub_force_z_right": "force",
    "uca_acceleration_x": "acceleration", "uca_acceleration_x_right": "acceleration",
    "lca_acceleration_x": "acceleration", "lca_acceleration_x_right": "acceleration",
    "uca_acceleration_y": "acceleration", "uca_acceleration_y_right": "acceleration",
    "lca_acceleration_y": "acceleration", "lca_acceleration_y_right": "acceleration",
    "t1h": "force", "r1h": "force",
}
"""Order-1 channels of the vehicle's linear model (its outputs; ``_right`` ones on the
axle only) and their dimensions; ``t1h`` / ``r1h``: the tire's fore-aft / vertical force on
the left hub (blocked force + the tire's reaction), as in the sweep's summary."""

GAUGE_CHANNELS = ("tie_rod_force", "tie_rod_force_right")

CONDITIONS = {
    "critical_speed": ({"imbalance_g"}, {"speed_range_mph", "condition"}),
    "order1_amplitude": ({"speed_mph", "imbalance_g"}, {"condition"}),
    "tie_rod_force": ({"speed_mph", "imbalance_g"}, {"condition"}),
    "ratio": ({"speed_mph", "imbalance_g"}, {"condition"}),
    "rig_resonance": ({"force_lbf"}, {"rig"}),
}
"""kind -> (required, optional) condition keys."""

_FILE_KEYS = {"format", "name", "description", "facts"}
_FACT_KEYS = {"name", "kind", "quantity", "channel", "numerator", "denominator", "gauge",
              "conditions", "value", "uncertainty", "unit", "source", "status", "note",
              "holdout", "variation", "change", "expect", "threshold"}
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


@dc.dataclass(frozen=True)
class Variation:
    """The vehicle change a variation fact is about: ``parameter`` (dotted name) x ``scale``."""

    parameter: str
    scale: float


@dc.dataclass(frozen=True)
class Fact:
    """One fact: a quantity the model computes, its value, 1-sigma uncertainty and source.

    ``value``/``uncertainty``/``threshold`` are in ``unit`` (None for a qualitative fact's
    value and uncertainty); ``conditions`` are as written (edge units), the properties give
    them in SI. See the module docstring for the kinds and fields.
    """

    name: str
    kind: str
    unit: str
    source: str
    status: str
    conditions: dict
    value: float | None = None
    uncertainty: float | None = None
    note: str = ""
    quantity: str | None = None
    channel: str | None = None
    numerator: str | None = None
    denominator: str | None = None
    gauge: bool = False
    holdout: bool = False
    variation: Variation | None = None
    change: str | None = None
    expect: str | None = None
    threshold: float | None = None

    # ------------------------------------------------------------ conditions in SI
    @property
    def speed_mps(self):
        """Road speed, m/s (``speed_mph``)."""
        return units.mph_to_mps(self.speed_mph)

    @property
    def speed_mph(self):
        """Road speed, mph, as written (the linear models' speed grid is in mph)."""
        return float(self.conditions["speed_mph"])

    @property
    def imbalance_kg(self):
        """Wheel weight on the left rim, kg (``imbalance_g``)."""
        return units.g_to_kg(self.imbalance_g)

    @property
    def imbalance_g(self):
        """Wheel weight on the left rim, g, as written (the sweep's ``imbalance_g``)."""
        return float(self.conditions["imbalance_g"])

    @property
    def force_n(self):
        """Shaker force amplitude, N (``force_lbf``)."""
        return units.lbf_to_n(float(self.conditions["force_lbf"]))

    @property
    def speed_range_mph(self):
        """(low, high) speeds, mph, within which a critical speed is sought."""
        r = self.conditions.get("speed_range_mph", DEFAULT_SPEED_RANGE_MPH)
        return float(r[0]), float(r[1])

    @property
    def road_condition(self):
        """``road`` (default) or ``shop`` (on stands)."""
        return self.conditions.get("condition", "road")

    @property
    def rig(self):
        """The modal-test rig reading (``steering``)."""
        return self.conditions.get("rig", "steering")

    # ------------------------------------------------------------ units and checks
    @property
    def dimension(self):
        """The dimension of the fact's quantity (before any variation)."""
        return _dimension(self.kind, self.quantity, self.channel)

    @property
    def is_qualitative(self):
        """True for a fact stated in words only (``expect``, no value)."""
        return self.expect is not None

    def to_si(self, x):
        """A number in ``unit`` -> SI (a relative change stays as it is)."""
        return float(x) * UNITS[self.unit][1]

    def from_si(self, x):
        """An SI number -> ``unit``."""
        return float(x) / UNITS[self.unit][1]

    def base(self):
        """The fact's quantity on the unchanged vehicle (the variation removed)."""
        return dc.replace(self, variation=None, change=None, expect=None, threshold=None,
                          value=None, uncertainty=None)

    def residual(self, model_value):
        """(model - value) / uncertainty, or None for a qualitative fact."""
        if self.is_qualitative or model_value is None:
            return None
        return (float(model_value) - self.value) / self.uncertainty

    def agrees(self, model_value):
        """For a qualitative fact: does the model's value meet ``expect``? (None otherwise)"""
        if not self.is_qualitative or model_value is None or not math.isfinite(model_value):
            return None
        v = float(model_value)
        return {"decrease": v < 0, "increase": v > 0,
                "small": abs(v) <= (self.threshold or 0.0),
                "large": abs(v) >= (self.threshold or 0.0)}[self.expect]

    def to_dict(self):
        """The fact as it is written in a facts file (edge units)."""
        out = {"name": self.name, "kind": self.kind}
        for key in ("quantity", "channel", "numerator", "denominator"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        if self.gauge:
            out["gauge"] = True
        out["conditions"] = {k: (list(v) if isinstance(v, tuple | list) else v)
                             for k, v in self.conditions.items()}
        if self.variation is not None:
            out["variation"] = dc.asdict(self.variation)
            out["change"] = self.change
        for key in ("value", "uncertainty", "expect", "threshold"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        out.update({"unit": self.unit, "source": self.source, "status": self.status})
        if self.note:
            out["note"] = self.note
        if self.holdout:
            out["holdout"] = True
        return out


@dc.dataclass(frozen=True)
class FactSet:
    """The facts of one file, in file order; ``source`` the file (or text label) read."""

    facts: tuple
    name: str = ""
    description: str = ""
    source: str = ""

    def __iter__(self):
        return iter(self.facts)

    def __len__(self):
        return len(self.facts)

    def __getitem__(self, name):
        for f in self.facts:
            if f.name == name:
                return f
        raise InputError(f"{self.source}: no fact named {name!r} (facts: "
                         f"{', '.join(f.name for f in self.facts)})")

    def names(self):
        """The facts' names, in file order."""
        return [f.name for f in self.facts]

    def fitted(self):
        """The facts a fit uses: quantitative and not held out."""
        return [f for f in self.facts if not f.holdout and not f.is_qualitative]

    def held_out(self):
        """The facts marked ``holdout`` (predicted, not fitted)."""
        return [f for f in self.facts if f.holdout]


# ------------------------------------------------------------------ loading
def builtin_facts_path(name="thesis"):
    """Path of a built-in facts file (``nibble_drake/vehicles/facts_<name>.yaml``)."""
    if name not in BUILTIN:
        raise InputError(f"--facts {name}: no built-in fact set of that name (built in: "
                         f"{', '.join(BUILTIN)}; or give a nibble-facts/1 YAML file)")
    return Path(str(resources.files("nibble_drake") / "vehicles" / BUILTIN[name]))


def load_facts(path_or_name):
    """The facts of a ``nibble-facts/1`` file, or of a built-in set (``"thesis"``).

    Raises:
        InputError: naming the file, the fact and the key that is wrong.
    """
    text_name = str(path_or_name)
    path = builtin_facts_path(text_name) if text_name in BUILTIN else Path(text_name)
    try:
        text = path.read_text()
    except OSError as e:
        raise InputError(f"--facts {path}: cannot read ({e.strerror}); expected a "
                         f"{FORMAT} YAML file or one of: {', '.join(BUILTIN)}") from None
    except UnicodeDecodeError:
        raise InputError(f"--facts {path}: not UTF-8 text (a YAML file is expected)") from None
    return parse_facts(text, source=str(path))


def parse_facts(text, *, source="facts text"):
    """The :class:`FactSet` of a facts file's text (``source`` names it in errors)."""
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise InputError(f"{source}: not valid YAML{where}") from None
    if not isinstance(raw, dict):
        raise InputError(f"{source}: expected a mapping with format: {FORMAT} and facts:, "
                         f"got {type(raw).__name__}")
    _unknown_keys(raw, _FILE_KEYS, source)
    if raw.get("format") != FORMAT:
        raise InputError(f"{source}: format: expected {FORMAT}, got {raw.get('format')!r}")
    items = raw.get("facts")
    if not isinstance(items, list) or not items:
        raise InputError(f"{source}: facts: expected a non-empty list of facts, got "
                         f"{items!r:.40}")
    facts, seen = [], set()
    for i, item in enumerate(items):
        fact = _parse_fact(item, f"{source}: fact #{i + 1}")
        if fact.name in seen:
            raise InputError(f"{source}: fact {fact.name!r}: name: expected unique names, "
                             "this one is used twice")
        seen.add(fact.name)
        facts.append(fact)
    return FactSet(facts=tuple(facts), name=str(raw.get("name", "")),
                   description=str(raw.get("description", "")), source=source)


def dump_facts(facts, *, name=None, description=None):
    """A :class:`FactSet` (or a list of facts) as ``nibble-facts/1`` YAML text."""
    doc = {"format": FORMAT}
    name = getattr(facts, "name", "") if name is None else name
    description = getattr(facts, "description", "") if description is None else description
    if name:
        doc["name"] = name
    if description:
        doc["description"] = description
    doc["facts"] = [f.to_dict() for f in facts]
    return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=96)


def _unknown_keys(mapping, allowed, where):
    for key in mapping:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), sorted(allowed), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise InputError(f"{where}: {key}: unknown key{hint}; expected one of "
                             f"{', '.join(sorted(allowed))}")


def _number(raw, key, where, *, positive=False, minimum=None, maximum=None):
    value = raw.get(key) if isinstance(raw, dict) else raw
    if isinstance(value, bool) or not isinstance(value, int | float) \
            or not math.isfinite(value):
        raise InputError(f"{where}: {key}: expected a finite number, got {value!r:.40}")
    value = float(value)
    if positive and value <= 0:
        raise InputError(f"{where}: {key}: expected a positive number, got {value:g}")
    if minimum is not None and value < minimum:
        raise InputError(f"{where}: {key}: expected >= {minimum:g}, got {value:g}")
    if maximum is not None and value > maximum:
        raise InputError(f"{where}: {key}: expected <= {maximum:g}, got {value:g}")
    return value


def _choice(raw, key, allowed, where, *, default=None):
    value = raw.get(key, default)
    if value not in allowed:
        raise InputError(f"{where}: {key}: expected one of {', '.join(map(str, allowed))}, "
                         f"got {value!r}")
    return value


def _text(raw, key, where, *, required=True):
    value = raw.get(key)
    if value is None and not required:
        return ""
    if not isinstance(value, str) or not value.strip():
        raise InputError(f"{where}: {key}: expected a non-empty text, got {value!r:.40}")
    return value.strip()


def _conditions(raw, kind, where):
    cond = raw.get("conditions")
    if not isinstance(cond, dict):
        raise InputError(f"{where}: conditions: expected a mapping (for {kind}: "
                         f"{', '.join(sorted(CONDITIONS[kind][0]))}), got {cond!r:.40}")
    required, optional = CONDITIONS[kind]
    _unknown_keys(cond, required | optional, f"{where}: conditions")
    for key in sorted(required):
        if key not in cond:
            raise InputError(f"{where}: conditions.{key}: missing (a {kind} fact needs "
                             f"{', '.join(sorted(required))})")
    w = f"{where}: conditions"
    out = {}
    if "speed_mph" in cond:
        out["speed_mph"] = _number(cond, "speed_mph", w, positive=True, maximum=200.0)
    if "imbalance_g" in cond:
        out["imbalance_g"] = _number(cond, "imbalance_g", w, positive=True, maximum=5000.0)
    if "force_lbf" in cond:
        out["force_lbf"] = _number(cond, "force_lbf", w, positive=True, maximum=500.0)
    if "speed_range_mph" in cond:
        r = cond["speed_range_mph"]
        if not isinstance(r, list) or len(r) != 2:
            raise InputError(f"{w}.speed_range_mph: expected [low, high] in mph, got {r!r:.40}")
        lo = _number(r[0], "speed_range_mph", w, positive=True, maximum=200.0)
        hi = _number(r[1], "speed_range_mph", w, positive=True, maximum=200.0)
        if hi - lo < 10.0:
            raise InputError(f"{w}.speed_range_mph: expected high >= low + 10 mph (the "
                             f"coarse grid needs room), got [{lo:g}, {hi:g}]")
        out["speed_range_mph"] = [lo, hi]
    if "condition" in cond:
        out["condition"] = _choice(cond, "condition", ROAD_CONDITIONS, w)
    if "rig" in cond:
        out["rig"] = _choice(cond, "rig", RIGS, w)
    return out


def _channel(raw, key, where, *, default=None, dimension=None):
    value = raw.get(key, default)
    if value not in CHANNELS or (dimension is not None and CHANNELS[value] != dimension):
        allowed = [c for c, d in CHANNELS.items() if dimension is None or d == dimension]
        close = difflib.get_close_matches(str(value), allowed, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise InputError(f"{where}: {key}: expected one of {', '.join(allowed)}, got "
                         f"{value!r}{hint}")
    return value


def _variation(raw, where):
    var = raw.get("variation")
    if var is None:
        for key in ("change", "expect", "threshold"):
            if key in raw:
                raise InputError(f"{where}: {key}: only with variation: {{parameter, scale}}")
        return None, None
    if not isinstance(var, dict):
        raise InputError(f"{where}: variation: expected {{parameter: NAME, scale: S}}, got "
                         f"{var!r:.40}")
    _unknown_keys(var, {"parameter", "scale"}, f"{where}: variation")
    name = var.get("parameter")
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"{where}: variation.parameter: expected a dotted vehicle-file key "
                         f"(e.g. steering.sw_inertia), got {name!r:.40}")
    _check_parameter(name.strip(), f"{where}: variation.parameter")
    scale = _number(var, "scale", f"{where}: variation", positive=True)
    if scale == 1.0:
        raise InputError(f"{where}: variation.scale: expected a change (not 1)")
    change = _choice(raw, "change", CHANGES, where)
    return Variation(parameter=name.strip(), scale=scale), change


def _check_parameter(name, where):
    """A vehicle parameter a variation or prior may scale (InputError otherwise)."""
    from nibble_drake.analysis.studies.vehicle_sensitivity import parameter_value
    from nibble_drake.params import Vehicle

    try:
        value = parameter_value(Vehicle(), name)
    except InputError as e:
        raise InputError(f"{where}: {name!r}: not a numeric vehicle parameter ({e})") from None
    if value == 0:
        raise InputError(f"{where}: {name!r}: its published value is 0, which no scale moves")


def _parse_fact(raw, where):
    if not isinstance(raw, dict):
        raise InputError(f"{where}: expected a mapping of fact keys, got {raw!r:.40}")
    name = raw.get("name")
    if not isinstance(name, str) or not _NAME.match(name):
        raise InputError(f"{where}: name: expected a lower-case identifier ([a-z0-9_]), got "
                         f"{name!r:.40}")
    where = f"{where.rsplit(': fact #', 1)[0]}: fact {name!r}"
    _unknown_keys(raw, _FACT_KEYS, where)
    kind = _choice(raw, "kind", KINDS, where)
    fields = {"name": name, "kind": kind}
    if kind == "critical_speed":
        fields["quantity"] = _choice(raw, "quantity", tuple(QUANTITIES), where,
                                     default="speed")
    elif "quantity" in raw:
        raise InputError(f"{where}: quantity: only for critical_speed facts")
    if kind == "order1_amplitude":
        fields["channel"] = _channel(raw, "channel", where)
    elif kind == "tie_rod_force":
        fields["channel"] = _channel(raw, "channel", where, default="tie_rod_force",
                                     dimension="force")
    elif "channel" in raw:
        raise InputError(f"{where}: channel: not for {kind} facts")
    if kind == "ratio":
        fields["numerator"] = _channel(raw, "numerator", where)
        fields["denominator"] = _channel(raw, "denominator", where)
    elif "numerator" in raw or "denominator" in raw:
        raise InputError(f"{where}: numerator/denominator: only for ratio facts")
    if "gauge" in raw:
        if not isinstance(raw["gauge"], bool):
            raise InputError(f"{where}: gauge: expected true or false, got {raw['gauge']!r}")
        if raw["gauge"] and fields.get("channel") not in GAUGE_CHANNELS:
            raise InputError(f"{where}: gauge: only for the tie-rod channels "
                             f"({', '.join(GAUGE_CHANNELS)})")
        fields["gauge"] = raw["gauge"]
    fields["conditions"] = _conditions(raw, kind, where)
    variation, change = _variation(raw, where)
    fields.update(variation=variation, change=change)
    fields["unit"] = _unit(raw, where, kind, fields, change)
    _values(raw, where, fields, variation)
    fields["source"] = _text(raw, "source", where)
    fields["status"] = _choice(raw, "status", STATUSES, where)
    fields["note"] = _text(raw, "note", where, required=fields["status"] == "derived")
    if "holdout" in raw and not isinstance(raw["holdout"], bool):
        raise InputError(f"{where}: holdout: expected true or false, got {raw['holdout']!r}")
    fields["holdout"] = bool(raw.get("holdout", False))
    return Fact(**fields)


def _dimension(kind, quantity, channel):
    """The dimension of a kind's quantity (:data:`UNITS`' first column)."""
    if kind == "critical_speed":
        return QUANTITIES[quantity]
    if kind in ("order1_amplitude", "tie_rod_force"):
        return CHANNELS[channel]
    return {"rig_resonance": "frequency", "ratio": "ratio"}[kind]


def _unit(raw, where, kind, fields, change):
    unit = raw.get("unit")
    dim = "ratio" if change == "relative" else _dimension(kind, fields.get("quantity"),
                                                          fields.get("channel"))
    allowed = [u for u, (d, _) in UNITS.items() if d == dim]
    if unit not in allowed:
        why = " (a relative change)" if change == "relative" else ""
        raise InputError(f"{where}: unit: expected {' or '.join(allowed)}{why}, got {unit!r}")
    return unit


def _values(raw, where, fields, variation):
    """value / uncertainty, or expect / threshold for a qualitative variation."""
    if "expect" in raw:
        if variation is None:
            raise InputError(f"{where}: expect: only with variation (a qualitative change)")
        for key in ("value", "uncertainty"):
            if key in raw:
                raise InputError(f"{where}: {key}: not with expect (a qualitative fact has "
                                 "no value)")
        fields["expect"] = _choice(raw, "expect", EXPECTATIONS, where)
        if fields["expect"] in ("small", "large"):
            fields["threshold"] = _number(raw, "threshold", where, positive=True)
        elif "threshold" in raw:
            raise InputError(f"{where}: threshold: only with expect small or large")
        return
    for key in ("value", "uncertainty"):
        if key not in raw:
            raise InputError(f"{where}: {key}: missing (a fact needs value and uncertainty "
                             "in its unit, or a variation with expect)")
    positive = variation is None
    fields["value"] = _number(raw, "value", where, positive=positive)
    fields["uncertainty"] = _number(raw, "uncertainty", where, positive=True)
    if "threshold" in raw:
        raise InputError(f"{where}: threshold: only with expect small or large")
