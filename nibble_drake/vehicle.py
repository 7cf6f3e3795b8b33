"""Loading and validating vehicle files.

A vehicle file is YAML with the structure of :class:`nibble_drake.params.Vehicle`.
Any subset of keys may be given; it merges over the built-in F-150
(``vehicles/f150_2004.yaml``). Loading goes through
``pydrake.common.yaml.yaml_load_typed``; before that, the raw document is walked
against the schema so that a misspelt key or a wrong type is reported with its
full dotted key, and after it the physics rules are checked (positive masses,
inertias and stiffnesses, finite numbers, consistent geometry).
"""

import copy
import dataclasses as dc
import difflib
import math
import typing
from importlib import resources
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from nibble_drake.errors import InputError
from nibble_drake.params import PRESSURE_RANGE, Vehicle

DEFAULT_VEHICLE_NAME = "f150_2004.yaml"


class VehicleFileError(InputError):
    """A vehicle file (or parameter set) that cannot be used; names the key."""


#: Built-in vehicles ``--vehicle NAME`` takes: each a file in ``vehicles/`` merged over
#: the published F-150 (None: the published values themselves). ``f150-calibrated`` is
#: ``nibble-drake calibrate --facts thesis``'s overlay (docs/calibration.md): a second
#: vehicle, never a change to the published one.
BUILTIN_VEHICLES = {"f150": None, "f150-calibrated": "f150_calibrated.yaml"}


def builtin_vehicle_path(name):
    """Path of the packaged overlay of built-in vehicle ``name`` (None for ``f150``)."""
    file = BUILTIN_VEHICLES[name]
    return None if file is None else Path(str(resources.files("nibble_drake") / "vehicles"
                                              / file))


def default_vehicle_path():
    """Path of the packaged default vehicle file (the 2004 F-150)."""
    return Path(str(resources.files("nibble_drake") / "vehicles" / DEFAULT_VEHICLE_NAME))


# ------------------------------------------------------------ schema walk
def _is_number(value):
    if isinstance(value, bool):
        return False
    if isinstance(value, int | float):
        return True
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return False
        return True
    return False


def _check_raw(raw, schema, default, path, errors):
    """Check a raw YAML mapping against a dataclass schema; collect errors."""
    if not isinstance(raw, dict):
        errors.append(f"{path or 'top level'}: expected a mapping of keys, got "
                      f"{type(raw).__name__} {raw!r:.40}")
        return
    fields = {f.name: f for f in dc.fields(schema)}
    hints = typing.get_type_hints(schema)
    for key, value in raw.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in fields:
            close = difflib.get_close_matches(str(key), fields, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            errors.append(f"{where}: unknown key{hint}")
            continue
        hint = hints[key]
        current = getattr(default, key)
        if dc.is_dataclass(hint):
            _check_raw(value, hint, current, where, errors)
        elif hint is float:
            if not _is_number(value):
                errors.append(f"{where}: expected a number, got {value!r:.40}")
        elif hint is int:
            if isinstance(value, bool) or not isinstance(value, int):
                errors.append(f"{where}: expected an integer, got {value!r:.40}")
        elif hint is str:
            if not isinstance(value, str):
                errors.append(f"{where}: expected a string, got {value!r:.40}")
        elif typing.get_origin(hint) is list:
            if not isinstance(value, list) or not all(_is_number(v) for v in value):
                errors.append(f"{where}: expected a list of numbers, got {value!r:.60}")
            elif len(value) != len(current):
                errors.append(f"{where}: expected {len(current)} numbers, got {len(value)}")


# ------------------------------------------------------------ physics rules
_POSITIVE_WORDS = ("mass", "inertia", "stiffness", "radius", "length", "breakaway",
                   "rate_hz", "bandwidth", "travel", "load", "f0_hz", "slip_velocity")
# Leaves that may be zero (an absent element, no nonuniformity, no preload).
_MAY_BE_ZERO = {
    "tire.aligning_stiffness", "tire.relaxation_length",
    "steering.other_side_stiffness", "friction.iwan.residual_stiffness",
    "tire.tangential.k1", "tire.tangential.k2", "tire.radial.k1", "tire.radial.k2",
    "tire.torsional.k1", "tire.torsional.k2",
}


def _leaves(obj, path=""):
    """Yield (dotted key, value) for every numeric leaf of a dataclass tree."""
    for f in dc.fields(obj):
        value = getattr(obj, f.name)
        where = f"{path}.{f.name}" if path else f.name
        if dc.is_dataclass(value):
            yield from _leaves(value, where)
        elif isinstance(value, list):
            for i, v in enumerate(value):
                yield f"{where}[{i}]", v
        elif isinstance(value, int | float) and not isinstance(value, bool):
            yield where, value


def _rule_errors(v):
    errors = []
    for key, value in _leaves(v):
        name = key.rsplit(".", 1)[-1]
        if not math.isfinite(value):
            errors.append(f"{key}: expected a finite number, got {value}")
            continue
        if key.startswith("operating.") or "[" in key:
            continue
        if key.startswith("tire.") and name in ("k", "k1", "k2"):
            if value < 0 or (name == "k" and value == 0):
                errors.append(f"{key}: expected a positive stiffness, got {value}")
            continue
        if any(w in name for w in _POSITIVE_WORDS):
            if key in _MAY_BE_ZERO:
                if value < 0:
                    errors.append(f"{key}: expected a value >= 0, got {value}")
            elif value <= 0:
                errors.append(f"{key}: expected a positive value, got {value}")
        elif any(w in name for w in ("damping", "coefficient", "c_v", "c1", "c2", "noise",
                                     "gain", "ratio", "order")):
            if value < 0:
                errors.append(f"{key}: expected a value >= 0, got {value}")
    return errors


def pressure_law_errors(tire):
    """Why the inflation pressures of ``tire`` cannot be used ('dotted.key: what')."""
    p0 = tire.reference_pressure
    if not 5e4 <= p0 <= 1.5e6:
        return [f"tire.reference_pressure: expected a tire pressure between 50 and 1500 kPa "
                f"(Pa inside), got {p0} Pa"]
    errors = []
    lo, hi = PRESSURE_RANGE
    for side in ("left", "right"):
        p = getattr(tire.inflation_pressure, side)
        where = f"tire.inflation_pressure.{side}"
        if p <= 0:
            errors.append(f"{where}: expected a positive pressure (Pa), got {p}")
        elif not lo * p0 <= p <= hi * p0:
            errors.append(f"{where}: expected {lo:g}-{hi:g} x the reference "
                          f"{p0 / 1e3:g} kPa ({lo * p0 / 1e3:.0f}-{hi * p0 / 1e3:.0f} kPa, "
                          f"Pa inside), got {p:g} Pa")
        else:
            f = tire.pressure_law.factors((p - p0) / p0)
            for name in ("radial", "tangential", "cornering", "relaxation", "aligning"):
                if not f[name] > 0:
                    errors.append(f"tire.pressure_law: the {name} stiffness factor at "
                                  f"{where} = {p:g} Pa is {f[name]:.3g} (expected > 0)")
    return errors


def _choice(errors, key, value, allowed):
    if value not in allowed:
        errors.append(f"{key}: expected one of {', '.join(allowed)}, got {value!r}")


def _consistency_errors(v):
    """Cross-field rules: geometry, choices, discretisation."""
    errors = []
    t, s, st, fr, se, op = (v.tire, v.suspension, v.steering, v.friction, v.sensors,
                            v.operating)
    if t.rolling_radius <= t.rim_radius:
        errors.append(f"tire.rolling_radius: expected larger than tire.rim_radius "
                      f"({t.rim_radius} m), got {t.rolling_radius} m")
    if t.pressure_law.pky2 <= 0:
        errors.append(f"tire.pressure_law.pky2: expected a positive value, got "
                      f"{t.pressure_law.pky2}")
    else:
        errors += pressure_law_errors(t)
    if t.literature.ring_radius <= t.literature.hub_radius:
        errors.append("tire.literature.ring_radius: expected larger than "
                      "tire.literature.hub_radius")
    for c in (1, 2):
        if getattr(t.tangential, f"c{c}") <= 0 or getattr(t.radial, f"c{c}") <= 0 \
                or getattr(t.torsional, f"c{c}") <= 0:
            errors.append(f"tire.*.c{c}: expected a positive Maxwell damper")
    # Knuckle inertia: a physical (positive-definite) tensor.
    ixx, iyy, izz, ixy, ixz, iyz = s.knuckle_inertia
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if np.all(np.isfinite(inertia)):
        if np.min(np.linalg.eigvalsh(inertia)) <= 0:
            errors.append("suspension.knuckle_inertia: expected a positive-definite "
                          "inertia [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (kg m^2)")
        elif not (ixx + iyy >= izz and iyy + izz >= ixx and ixx + izz >= iyy):
            errors.append("suspension.knuckle_inertia: principal moments violate the "
                          "triangle inequality")
    # Ball-joint span reachable by rotating both arms about their pivot axes
    # (each within +-45 degrees of the design position).
    g = s.geometry
    lbj = np.array(g.lca_ball_joint)
    ubj = np.array(g.uca_ball_joint)
    origin = np.array(g.ua_origin)
    span = float(np.linalg.norm(g.knuckle_upper_joint))
    angles = np.linspace(-math.pi / 4, math.pi / 4, 91)
    if np.all(np.isfinite(lbj)) and np.all(np.isfinite(ubj)) and np.all(np.isfinite(origin)):

        def rot_x(p, a):
            return np.array([p[0] * np.ones_like(a),
                             p[1] * np.cos(a) - p[2] * np.sin(a),
                             p[1] * np.sin(a) + p[2] * np.cos(a)])

        # Degenerate joints: the kingpin axis runs from the lower to the upper ball joint.
        axis = origin + ubj - lbj
        if float(np.linalg.norm(axis)) < 0.01:
            errors.append("suspension.geometry.uca_ball_joint: the upper ball joint "
                          f"coincides with the lower one ({np.linalg.norm(axis) * 1e3:.1f} mm "
                          "apart at the design position): no kingpin axis")
        elif abs(axis[2]) < math.cos(math.radians(45.0)) * float(np.linalg.norm(axis)):
            tilt = math.degrees(math.acos(min(1.0, abs(axis[2]) / np.linalg.norm(axis))))
            errors.append("suspension.geometry.uca_ball_joint: the kingpin axis (lower to "
                          f"upper ball joint) is {tilt:.0f} deg from vertical (at most 45 "
                          "expected): not a kingpin axis")
        if span < 0.01:
            errors.append("suspension.geometry.knuckle_upper_joint: the upper ball joint "
                          f"coincides with the lower one on the knuckle ({span * 1e3:.1f} mm)")
        lower = rot_x(lbj, angles)  # 3 x N
        upper = origin[:, None] + rot_x(ubj, angles)
        d = np.linalg.norm(lower[:, :, None] - upper[:, None, :], axis=0)
        if not (d.min() <= span <= d.max()):
            errors.append(
                f"suspension.geometry.knuckle_upper_joint: ball-joint span {span*1e3:.1f} mm "
                f"is not reachable by the arms (range {d.min()*1e3:.1f}-{d.max()*1e3:.1f} mm)")
        inner = np.array(g.tie_rod_inner_joint)
        outer_design = lbj + np.array(g.knuckle_tie_rod_joint)
        dist = float(np.linalg.norm(outer_design - inner))
        if not (0.5 * dist <= s.tie_rod_free_length <= 1.5 * dist):
            errors.append(
                f"suspension.tie_rod_free_length: expected within 50% of the joint distance "
                f"{dist:.4f} m, got {s.tie_rod_free_length} m")
    # Rack-and-pinion: travel per revolution consistent with the pinion radius.
    circumference = 2 * math.pi * st.pinion_radius
    if not math.isfinite(circumference) \
            or abs(st.rack_travel_per_rev - circumference) > 0.1 * circumference:
        errors.append(
            f"steering.rack_travel_per_rev: expected within 10% of 2*pi*pinion_radius "
            f"({circumference:.5f} m), got {st.rack_travel_per_rev} m")
    _choice(errors, "friction.model", fr.model, ("iwan", "thesis", "linear"))
    _choice(errors, "friction.iwan.location", fr.iwan.location, ("mesh", "rack_housing"))
    _choice(errors, "friction.iwan.form", fr.iwan.form, ("discrete", "segalman"))
    if len(fr.iwan.element_slip) != len(fr.iwan.element_stiffness):
        errors.append("friction.iwan.element_stiffness: expected as many values as "
                      f"friction.iwan.element_slip ({len(fr.iwan.element_slip)})")
    if any(x <= 0 for x in fr.iwan.element_slip):
        errors.append("friction.iwan.element_slip: expected positive slip displacements")
    if any(x < 0 for x in fr.iwan.element_stiffness) or sum(fr.iwan.element_stiffness) <= 0:
        errors.append("friction.iwan.element_stiffness: expected values >= 0, not all 0")
    _choice(errors, "friction.thesis.amplitude_source", fr.thesis.amplitude_source,
            ("parameter", "estimator"))
    for key in ("force_amplitude", "estimator_time_constant"):
        if getattr(fr.thesis, key) <= 0:
            errors.append(f"friction.thesis.{key}: expected a positive value, got "
                          f"{getattr(fr.thesis, key)}")
    if fr.thesis.smoothing_exponent < 1.0:
        errors.append("friction.thesis.smoothing_exponent: expected >= 1, got "
                      f"{fr.thesis.smoothing_exponent}")
    _choice(errors, "operating.condition", op.condition, ("road", "shop"))
    if fr.iwan.n_elements < 1:
        errors.append(f"friction.iwan.n_elements: expected >= 1, got {fr.iwan.n_elements}")
    elif fr.iwan.n_elements > 1000:  # a bank that large is a typo, and would not fit in memory
        errors.append(f"friction.iwan.n_elements: expected <= 1000, got {fr.iwan.n_elements}")
    if not -1.0 < fr.iwan.chi < 1.0:
        errors.append(f"friction.iwan.chi: expected -1 < chi < 1, got {fr.iwan.chi}")
    if fr.iwan.smoothing_exponent < 1.0:
        errors.append("friction.iwan.smoothing_exponent: expected >= 1, got "
                      f"{fr.iwan.smoothing_exponent}")
    for key in ("accelerometer_filter_order", "gyro_filter_order", "strain_gauge_filter_order"):
        order = getattr(se, key)
        if not 0 <= order <= 8:
            errors.append(f"sensors.{key}: expected an order between 0 and 8, got {order}")
    if se.bandwidth_hz >= 0.5 * se.sample_rate_hz:
        errors.append(f"sensors.bandwidth_hz: expected below the Nyquist frequency "
                      f"{0.5 * se.sample_rate_hz} Hz, got {se.bandwidth_hz}")
    for side in ("left", "right"):
        nu = getattr(op, side)
        for name in ("rim_mass", "tread_mass", "runout_amplitude"):
            if getattr(nu, name) < 0:
                errors.append(f"operating.{side}.{name}: expected a value >= 0, got "
                              f"{getattr(nu, name)}")
        for name in ("stiffness_variation_1h", "stiffness_variation_2h"):
            if not 0 <= getattr(nu, name) < 1:
                errors.append(f"operating.{side}.{name}: expected 0 <= ratio < 1")
    if op.speed < 0:
        errors.append(f"operating.speed: expected a speed >= 0 m/s, got {op.speed}")
    return errors


def validation_errors(vehicle):
    """All rule violations of a loaded vehicle, each 'dotted.key: what'."""
    errors = _rule_errors(vehicle)
    if not errors:  # cross-field rules assume finite, signed-right leaves
        errors = _consistency_errors(vehicle)
    return errors


def validate(vehicle, source="vehicle"):
    """Raise VehicleFileError naming the first bad key; return the vehicle."""
    errors = validation_errors(vehicle)
    if errors:
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise VehicleFileError(f"{source}: {errors[0]}{more}")
    return vehicle


# ------------------------------------------------------------------ loading
def _load_text(text, source, defaults):
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise VehicleFileError(f"{source}: not valid YAML{where}") from None
    if raw is None:  # an empty file changes nothing
        return validate(copy.deepcopy(defaults), source)
    errors = []
    _check_raw(raw, Vehicle, defaults, "", errors)
    if errors:
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise VehicleFileError(f"{source}: {errors[0]}{more}")
    try:
        vehicle = yaml_load_typed(schema=Vehicle, data=text, defaults=defaults)
    except Exception as e:  # the walk above should have caught it; stay clean
        raise VehicleFileError(f"{source}: {str(e).splitlines()[0]}") from None
    return validate(vehicle, source)


_DEFAULT_CACHE = {}


def load_default_vehicle():
    """The built-in 2004 F-150 (a fresh copy each call)."""
    path = default_vehicle_path()
    if "v" not in _DEFAULT_CACHE:
        _DEFAULT_CACHE["v"] = _load_text(path.read_text(), str(path), Vehicle())
    return copy.deepcopy(_DEFAULT_CACHE["v"])


def load_vehicle(path=None, *, data=None):
    """Load a vehicle file (or YAML text), merged over the built-in F-150.

    Args:
        path: a YAML file, or the name of a built-in vehicle (:data:`BUILTIN_VEHICLES`:
            ``f150``, ``f150-calibrated``; a file of that name needs a directory part,
            ``./f150-calibrated``); None for the built-in F-150 alone.
        data: YAML text, merged after ``path`` (like ``--scenario_text``).

    Raises:
        VehicleFileError: naming the file and the dotted key that is wrong.
    """
    vehicle = load_default_vehicle()
    if isinstance(path, str) and path in BUILTIN_VEHICLES:
        path = builtin_vehicle_path(path)
    if path is not None:
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as e:
            raise VehicleFileError(f"{path}: cannot read ({e.strerror})") from None
        except UnicodeDecodeError:
            raise VehicleFileError(f"{path}: not UTF-8 text (a YAML file is expected)") from None
        vehicle = _load_text(text, str(path), vehicle)
    if data is not None:
        vehicle = _load_text(data, "vehicle text", vehicle)
    return vehicle


def vehicle_to_dict(vehicle):
    """The vehicle as nested plain dicts (SI values), for JSON output."""
    return dc.asdict(vehicle)


def dump_vehicle(vehicle):
    """The vehicle as YAML text (loadable by load_vehicle)."""
    return yaml_dump_typed(vehicle)


def get_parameter(vehicle, name):
    """The value of a dotted vehicle-file key, e.g. 'steering.sw_inertia'."""
    obj = vehicle
    for part in name.split("."):
        if not dc.is_dataclass(obj) or part not in {f.name for f in dc.fields(obj)}:
            raise VehicleFileError(f"parameter '{name}': no such key in the vehicle file")
        obj = getattr(obj, part)
    return obj


def with_parameter(vehicle, name, value):
    """A copy of the vehicle with one dotted key replaced (validated)."""
    get_parameter(vehicle, name)
    parts = name.split(".")

    def replace(obj, parts):
        if len(parts) == 1:
            return dc.replace(obj, **{parts[0]: value})
        return dc.replace(obj, **{parts[0]: replace(getattr(obj, parts[0]), parts[1:])})

    return validate(replace(vehicle, parts), f"parameter '{name}'")
