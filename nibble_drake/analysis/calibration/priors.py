"""The calibration's prior: each calibratable vehicle parameter's plausible range, its
uncertainty class and the reason (the ``nibble-priors/1`` file format and its loader).

A priors file is YAML::

    format: nibble-priors/1
    vehicle: f150_2004              # the vehicle the ranges are written for (a label)
    parameters:
      - name: steering.sw_inertia   # dotted vehicle-file key, or a derived factor
        scale: [0.8, 1.25]          # plausible range as factors on the published value
        class: measured             # measured | estimated | tuned
        reason: "..."               # what in the source leaves it uncertain
        source: "T5.1 K&C"          # where the published value comes from
      - name: tire.aligning_stiffness
        absolute: [0.0, 2750.0]     # a published 0 cannot be scaled: SI values instead
        class: estimated
        reason: "..."
        source: "..."

Names are the ones of the gap diagnosis's parameter effects and of ``sensitivity``
(``suspension.tie_rod_stiffness``; the derived ``friction.iwan.stiffness_scale`` scales
every stiffness of the steering-wheel friction element, its published value is 1). A
``scale`` range must contain 1 and be positive, an ``absolute`` range the published value;
the loader checks every name against the vehicle (numeric, and nonzero for ``scale``) and
that the vehicle at both ends of each range is a valid vehicle. Classes:

``measured``
    read off a test or a drawing (a table value with a clear source); narrow range.
``estimated``
    not measured for this truck: a literature, public-figure or modelling value, or a
    table whose reading is ambiguous (parameters.md's "?" entries); wide range.
``tuned``
    fitted by this project or by hand in the thesis to match a measured law (eq. 5.6), so
    its published value is already a calibration of something else.

Errors raise :class:`~nibble_drake.errors.InputError` naming the file, the parameter and
the key.
"""

import dataclasses as dc
import difflib
import math
from importlib import resources
from pathlib import Path

import yaml

from nibble_drake.errors import InputError

FORMAT = "nibble-priors/1"
"""The ``format:`` value of a priors file."""

BUILTIN = {"f150": "priors_f150.yaml"}
"""Built-in priors (name -> file in ``nibble_drake/vehicles/``)."""

CLASSES = ("measured", "estimated", "tuned")
_FILE_KEYS = {"format", "vehicle", "description", "parameters"}
_KEYS = {"name", "scale", "absolute", "class", "reason", "source"}


@dc.dataclass(frozen=True)
class Prior:
    """One calibratable parameter.

    Attributes:
        name: dotted vehicle-file key (or derived factor).
        kind: ``scale`` (``low``/``high`` are factors on the published value) or
            ``absolute`` (``low``/``high`` are SI values; the published value is 0).
        low, high: the plausible range (factor, or SI value).
        uncertainty_class: measured | estimated | tuned.
        reason: what leaves the published value uncertain.
        source: where the published value comes from.
        published: the published (SI) value on the vehicle the priors were loaded
            against (1.0 for a derived factor).
    """

    name: str
    kind: str
    low: float
    high: float
    uncertainty_class: str
    reason: str
    source: str
    published: float

    @property
    def nominal(self):
        """The published setting in the range's coordinates: 1 for ``scale``, the
        published SI value for ``absolute``."""
        return 1.0 if self.kind == "scale" else self.published

    def contains(self, setting):
        """True when ``setting`` (a factor or an SI value) is inside the range."""
        return self.low <= float(setting) <= self.high

    def value_at(self, setting):
        """The parameter's SI value at ``setting`` (a factor for ``scale`` priors, an SI
        value for ``absolute`` ones); for a derived factor the factor itself."""
        from nibble_drake.analysis.studies.vehicle_sensitivity import DERIVED

        if self.kind == "absolute" or self.name in DERIVED:
            return float(setting)
        return self.published * float(setting)

    def to_dict(self):
        """The prior as it is written in a priors file."""
        return {"name": self.name, self.kind: [self.low, self.high],
                "class": self.uncertainty_class, "reason": self.reason, "source": self.source}


@dc.dataclass(frozen=True)
class PriorSet:
    """The priors of one file, in file order."""

    priors: tuple
    vehicle: str = ""
    description: str = ""
    source: str = ""

    def __iter__(self):
        return iter(self.priors)

    def __len__(self):
        return len(self.priors)

    def __getitem__(self, name):
        for p in self.priors:
            if p.name == name:
                return p
        close = difflib.get_close_matches(str(name), self.names(), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise InputError(f"{self.source}: no prior for parameter {name!r}{hint}")

    def names(self):
        """The parameters' names, in file order."""
        return [p.name for p in self.priors]


def vehicle_at(vehicle, priors, settings):
    """A copy of ``vehicle`` with ``{name: setting}`` applied (each a factor or SI value as
    its prior says; :class:`PriorSet` ``priors`` names them). The published values are the
    vehicle's own, so settings compose over it, not over the priors' load vehicle."""
    from nibble_drake.analysis.studies.vehicle_sensitivity import (
        DERIVED,
        parameter_value,
        vehicle_with,
    )

    values = {}
    for name, setting in settings.items():
        p = priors[name]
        if p.kind == "absolute" or name in DERIVED:
            values[name] = float(setting)
        else:
            values[name] = parameter_value(vehicle, name) * float(setting)
    return vehicle_with(vehicle, values)


def builtin_priors_path(name="f150"):
    """Path of a built-in priors file (``nibble_drake/vehicles/priors_<name>.yaml``)."""
    if name not in BUILTIN:
        raise InputError(f"--priors {name}: no built-in priors of that name (built in: "
                         f"{', '.join(BUILTIN)}; or give a {FORMAT} YAML file)")
    return Path(str(resources.files("nibble_drake") / "vehicles" / BUILTIN[name]))


def load_priors(path_or_name="f150", *, vehicle=None, check_ends=True):
    """The priors of a ``nibble-priors/1`` file or a built-in set (``"f150"``), checked
    against ``vehicle`` (default the built-in F-150).

    ``check_ends``: build the vehicle at both ends of every range and validate it (a few
    ms each). Raises InputError naming the file, the parameter and the key.
    """
    text_name = str(path_or_name)
    path = builtin_priors_path(text_name) if text_name in BUILTIN else Path(text_name)
    try:
        text = path.read_text()
    except OSError as e:
        raise InputError(f"--priors {path}: cannot read ({e.strerror}); expected a {FORMAT} "
                         f"YAML file or one of: {', '.join(BUILTIN)}") from None
    except UnicodeDecodeError:
        raise InputError(f"--priors {path}: not UTF-8 text (a YAML file is expected)") from None
    return parse_priors(text, source=str(path), vehicle=vehicle, check_ends=check_ends)


def parse_priors(text, *, source="priors text", vehicle=None, check_ends=True):
    """The :class:`PriorSet` of a priors file's text (see :func:`load_priors`)."""
    if vehicle is None:
        from nibble_drake.vehicle import load_vehicle

        vehicle = load_vehicle()
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise InputError(f"{source}: not valid YAML{where}") from None
    if not isinstance(raw, dict):
        raise InputError(f"{source}: expected a mapping with format: {FORMAT} and "
                         f"parameters:, got {type(raw).__name__}")
    _unknown(raw, _FILE_KEYS, source)
    if raw.get("format") != FORMAT:
        raise InputError(f"{source}: format: expected {FORMAT}, got {raw.get('format')!r}")
    items = raw.get("parameters")
    if not isinstance(items, list) or not items:
        raise InputError(f"{source}: parameters: expected a non-empty list, got "
                         f"{items!r:.40}")
    priors, seen = [], set()
    for i, item in enumerate(items):
        p = _parse_prior(item, f"{source}: parameter #{i + 1}", vehicle)
        if p.name in seen:
            raise InputError(f"{source}: parameter {p.name!r}: name: listed twice")
        seen.add(p.name)
        priors.append(p)
    out = PriorSet(priors=tuple(priors), vehicle=str(raw.get("vehicle", "")),
                   description=str(raw.get("description", "")), source=source)
    if check_ends:
        for p in out:
            for key, end in (("low", p.low), ("high", p.high)):
                try:
                    vehicle_at(vehicle, out, {p.name: end})
                except InputError as e:
                    raise InputError(f"{source}: parameter {p.name!r}: {p.kind}: the {key} "
                                     f"end {end:g} is not a valid vehicle ({e})") from None
    return out


def dump_priors(priors):
    """A :class:`PriorSet` as ``nibble-priors/1`` YAML text."""
    doc = {"format": FORMAT}
    if priors.vehicle:
        doc["vehicle"] = priors.vehicle
    if priors.description:
        doc["description"] = priors.description
    doc["parameters"] = [p.to_dict() for p in priors]
    return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=96)


def _unknown(mapping, allowed, where):
    for key in mapping:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), sorted(allowed), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise InputError(f"{where}: {key}: unknown key{hint}; expected one of "
                             f"{', '.join(sorted(allowed))}")


def _published(vehicle, name, where):
    from nibble_drake.analysis.studies.vehicle_sensitivity import parameter_value

    try:
        return parameter_value(vehicle, name)
    except InputError:
        from nibble_drake.analysis.studies.vehicle_sensitivity import parameter_names

        close = difflib.get_close_matches(name, parameter_names(vehicle), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise InputError(f"{where}: name: {name!r} is not a numeric parameter of the vehicle"
                         f"{hint}; expected a dotted vehicle-file key (nibble-drake vehicle "
                         "show) or friction.iwan.stiffness_scale") from None


def _range(raw, key, where):
    r = raw[key]
    ok = (isinstance(r, list) and len(r) == 2
          and all(isinstance(x, int | float) and not isinstance(x, bool)
                  and math.isfinite(x) for x in r))
    if not ok:
        raise InputError(f"{where}: {key}: expected [low, high] (two finite numbers), got "
                         f"{r!r:.40}")
    low, high = float(r[0]), float(r[1])
    if not low < high:
        raise InputError(f"{where}: {key}: expected low < high, got [{low:g}, {high:g}]")
    return low, high


def _parse_prior(raw, where, vehicle):
    if not isinstance(raw, dict):
        raise InputError(f"{where}: expected a mapping of prior keys, got {raw!r:.40}")
    name = raw.get("name")
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"{where}: name: expected a dotted vehicle-file key, got "
                         f"{name!r:.40}")
    name = name.strip()
    where = f"{where.rsplit(': parameter #', 1)[0]}: parameter {name!r}"
    _unknown(raw, _KEYS, where)
    published = _published(vehicle, name, where)
    if ("scale" in raw) == ("absolute" in raw):
        raise InputError(f"{where}: expected exactly one of scale: [low, high] (factors) "
                         "and absolute: [low, high] (SI values, for a published 0)")
    kind = "scale" if "scale" in raw else "absolute"
    low, high = _range(raw, kind, where)
    if kind == "scale":
        if published == 0:
            raise InputError(f"{where}: scale: the published value is 0, which no factor "
                             "moves; give absolute: [low, high] in SI instead")
        if not 0 < low <= 1.0 <= high:
            raise InputError(f"{where}: scale: expected 0 < low <= 1 <= high (the published "
                             f"value must be plausible), got [{low:g}, {high:g}]")
    elif not low <= published <= high:
        raise InputError(f"{where}: absolute: expected low <= {published:g} (the published "
                         f"value) <= high, got [{low:g}, {high:g}]")
    cls = raw.get("class")
    if cls not in CLASSES:
        raise InputError(f"{where}: class: expected one of {', '.join(CLASSES)}, got {cls!r}")
    texts = {}
    for key in ("reason", "source"):
        value = raw.get(key)
        if not isinstance(value, str) or not value.strip():
            raise InputError(f"{where}: {key}: expected a non-empty text, got {value!r:.40}")
        texts[key] = " ".join(value.split())
    return Prior(name=name, kind=kind, low=low, high=high, uncertainty_class=cls,
                 reason=texts["reason"], source=texts["source"], published=float(published))
