"""The calibration's vehicle overlay: a vehicle YAML with only the changed parameters,
merged over the built-in F-150 by ``--vehicle PATH`` (:func:`nibble_drake.vehicle.load_vehicle`).

Each changed parameter is written as its vehicle-file key(s) with the calibrated SI value
and a comment: the scale on the published value, the prior's plausible range and class,
and the reason it is uncertain. A derived factor (``friction.iwan.stiffness_scale``) is
written as the keys it scales (``friction.iwan.stiffness``, ``residual_stiffness``).
"""

from pathlib import Path

from nibble_drake.errors import InputError

HEADER = ("# Vehicle overlay written by `nibble-drake calibrate` (issue 26): merged over the "
          "built-in\n# 2004 F-150 by --vehicle PATH. Only the changed parameters; SI values.\n")


def overlay_values(result, vehicle=None, priors=None):
    """``{vehicle-file key: (SI value, parameter row)}`` of a calibration result."""
    from nibble_drake.analysis.calibration.priors import load_priors, vehicle_at
    from nibble_drake.analysis.studies.vehicle_sensitivity import DERIVED
    from nibble_drake.vehicle import get_parameter, load_vehicle

    vehicle = load_vehicle() if vehicle is None else vehicle
    priors = load_priors("f150", vehicle=vehicle) if priors is None else priors
    rows = result["changed_parameters"]
    calibrated = vehicle_at(vehicle, priors, {r["name"]: r["setting"] for r in rows})
    out = {}
    for r in rows:
        for key in DERIVED.get(r["name"], (r["name"],)):
            out[key] = (float(get_parameter(calibrated, key)), r)
    return out


def _comment(row):
    lo, hi = row["prior_range"]
    if row["kind"] == "scale":
        what = f"x{row['scale']:.4g} of the published {row['published_si']:.6g}"
        rng = f"plausible x{lo:g}-{hi:g}"
    else:
        what = f"published {row['published_si']:.6g}"
        rng = f"plausible {lo:g}-{hi:g} (SI)"
    iv = row["interval_90_si"]
    text = (f"{row['name']}: {what}; 90 % interval {iv[0]:.6g}-{iv[1]:.6g}; {rng}, "
            f"{row['class']}; identifiability {row.get('identifiability', 0.0):.2f}. "
            f"Why uncertain: {row['reason']}")
    words, lines, line = text.split(), [], "#"
    for w in words:
        if len(line) + 1 + len(w) > 92:
            lines.append(line)
            line = "#"
        line += " " + w
    lines.append(line)
    return lines


def overlay_text(result, vehicle=None, priors=None):
    """The overlay's YAML text (module docstring)."""
    import json

    from nibble_drake.vehicle import load_vehicle

    vehicle = load_vehicle() if vehicle is None else vehicle
    values = overlay_values(result, vehicle, priors)
    tree = {}
    for key, (value, row) in values.items():
        node = tree
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = (value, row)
    facts = result.get("facts_name") or result.get("facts_source")
    lines = [HEADER.rstrip("\n")]
    if facts:
        lines.append(f"# Facts: {facts} (--facts {facts}).")
    lines.append("name: " + json.dumps(f"{vehicle.name} (calibrated)"))
    if not values:
        lines.append("# (no parameter changed)")

    def emit(node, depth):
        for k, v in node.items():
            pad = "  " * depth
            if isinstance(v, dict):
                lines.append(f"{pad}{k}:")
                emit(v, depth + 1)
            else:
                value, row = v
                lines.extend(pad + c for c in _comment(row))
                lines.append(f"{pad}{k}: {value!r}")

    emit(tree, 0)
    return "\n".join(lines) + "\n"


def write_overlay(result, path, *, vehicle=None, priors=None):
    """Write the overlay of a valid calibration ``result`` to ``path`` atomically; a fit
    that needs a parameter outside its plausible range is refused (InputError)."""
    from nibble_drake.files import atomic_write_bytes

    if not result.get("valid"):
        raise InputError(f"no overlay: {result.get('note', 'not a valid calibration')}")
    text = overlay_text(result, vehicle, priors)
    atomic_write_bytes(Path(path), lambda fh: fh.write(text.encode()))
    return str(path)
