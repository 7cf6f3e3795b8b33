"""The verdict of a diagnosis in words: where, which effect with its parameters and their
90 % intervals, where each effect acts, and how far the held-out gap shrinks.

One source for the plain-text summary of ``diagnose`` and the opening of ``report.html``;
it reads only the result dict (``diagnose``'s JSON: ``effects``, ``parameters``,
``uncertainty.parameters_90``, ``location.gaps``, ``gap_before``, ``gap_after``,
``shrink_fraction``), so it works on a saved ``diagnosis.json`` too.
"""

from nibble_drake.analysis.gap.fit.faults import fault_text
from nibble_drake.analysis.gap.io.quality import format_warning

__all__ = ["CHANNEL_LABELS", "effect_lines", "fault_lines", "how_far_line", "parameter_label",
           "parameter_text", "verdict_lines", "where_line"]

CHANNEL_LABELS = {
    "sw_angular_acceleration": "SW angular acceleration",
    "sw_angular_rate": "SW angular rate",
    "pinion_angular_rate": "pinion angular rate",
    "tie_rod_force_left": "tie-rod force, left",
    "tie_rod_force_right": "tie-rod force, right",
    "rack_acceleration": "rack acceleration",
    "rack_housing_acceleration": "rack-housing acceleration",
    "uca_acceleration_x": "upper-arm acceleration x",
    "uca_acceleration_y": "upper-arm acceleration y",
    "lca_acceleration_x": "lower-arm acceleration x",
    "lca_acceleration_y": "lower-arm acceleration y",
    "knuckle_yaw_rate": "knuckle yaw rate",
    "shaker_force": "shaker force",
}
"""Channel name (docs/measured-data.md) -> words for a report (SW: steering wheel)."""

# parameter-name suffix -> unit as written (longest suffixes first)
_SUFFIXES = (("_N_per_radps", "N/(rad/s)"), ("_Nms_per_rad", "N m s/rad"),
             ("_Nm_per_rad", "N m/rad"), ("_Ns_per_m", "N s/m"), ("_N_per_m", "N/m"),
             ("_kgm2", "kg m^2"), ("_kg", "kg"), ("_deg", "deg"), ("_hz", "Hz"),
             ("_Nm", "N m"), ("_N", "N"), ("_m", "m"), ("_s", "s"))


def parameter_label(name):
    """(words, unit) of an effect parameter from its name: ``rack_damping_Ns_per_m`` ->
    ``('rack damping', 'N s/m')``; a name without a unit suffix is dimensionless ('')."""
    for suffix, unit in _SUFFIXES:
        if name.endswith(suffix) and len(name) > len(suffix):
            return name[:-len(suffix)].replace("_", " "), unit
    return name.replace("_", " "), ""


def _num(v):
    """Four significant digits, no exponent for ordinary sizes."""
    v = float(v)
    if v != 0 and (abs(v) >= 1e5 or abs(v) < 1e-3):
        return f"{v:.3e}"
    return f"{v:.4g}"


def parameter_text(name, value, interval=None):
    """``'rack damping 6183 N s/m (90 %: 6109-6257)'``."""
    words, unit = parameter_label(name)
    text = f"{words} {_num(value)}" + (f" {unit}" if unit else "")
    if interval is not None and len(interval) == 2:
        text += f" (90 %: {_num(interval[0])}-{_num(interval[1])})"
    return text


def _speeds(entry):
    speeds = entry.get("speeds_mph") or []
    if not speeds:
        return ""
    span = (f"{speeds[0]:g} mph" if len(speeds) == 1
            else f"{min(speeds):g}-{max(speeds):g} mph")
    text = f"at all speeds, {span}" if entry.get("all_speeds") else f"at {span}"
    peak = entry.get("peak_speed_mph")
    if peak is not None and not entry.get("all_speeds"):
        text += f", peak at {peak:g} mph"
    band = entry.get("band_hz")
    if band:
        text += f" (wheel {band[0]:.2f}-{band[1]:.2f} Hz)"
    return text


def _where_it_acts(entry, max_channels=4):
    """'acts on A, B (+2 more) at 52.5-74 mph, peak at 67.5 mph (wheel ... Hz); in the
    modal runs at 11-13 Hz'."""
    chans = entry.get("channels") or []
    if not chans:
        return "changes no channel by more than the gap floor"
    shown = ", ".join(chans[:max_channels])
    if len(chans) > max_channels:
        shown += f" (+{len(chans) - max_channels} more)"
    parts = [f"acts on {shown}"]
    speeds = _speeds(entry)
    if speeds:
        parts.append(speeds)
    modal = entry.get("modal_band_hz")
    if modal:
        parts.append(f"in the modal runs at {modal[0]:g}-{modal[1]:g} Hz shaker frequency"
                     if modal[0] != modal[1] else
                     f"in the modal runs at {modal[0]:g} Hz shaker frequency")
    return " ".join(parts[:2]) + ("; " + parts[2] if len(parts) > 2 else "")


def effect_lines(result, *, max_channels=4):
    """One entry per selected effect: ``(head, [detail lines])`` with its parameters
    (units, 90 % interval) and where it acts (channels, at most ``max_channels`` named,
    speeds, modal frequencies)."""
    effects = [e for e in result.get("effects", []) if e != "unexplained"]
    shown = effects or list(result.get("partial_effects") or [])
    params = result.get("parameters") or {}
    intervals = (result.get("uncertainty") or {}).get("parameters_90") or {}
    gaps = {g["effect"]: g for g in (result.get("location") or {}).get("gaps", [])}
    out = []
    for name in shown:
        entry = gaps.get(name, {})
        head = name + (f" ({entry['subsystem']})" if entry.get("subsystem") else "")
        details = [parameter_text(p, v, intervals.get(name, {}).get(p))
                   for p, v in (params.get(name) or {}).items()]
        if entry:
            details.append(_where_it_acts(entry, max_channels))
        out.append((head, details))
    return out


def where_line(result):
    """'Where: the sensor layer (the path departs at ...; resonance ...)'."""
    loc = result.get("location") or {}
    sub = loc.get("subsystem", "unknown")
    text = "where: " + (f"the {sub} subsystem" if sub not in ("none", "unknown") else sub)
    extra = []
    if loc.get("link"):
        extra.append(f"the gap grows most along {loc['link']}")
    res = loc.get("resonance") or {}
    if res.get("measured_hz") is not None and res.get("simulated_hz") is not None:
        extra.append(f"resonance {res['measured_hz']:.2f} Hz measured, "
                     f"{res['simulated_hz']:.2f} Hz in the model")
    mres = loc.get("modal_resonance") or {}
    if mres.get("measured_hz") is not None and mres.get("simulated_hz") is not None:
        extra.append(f"modal resonance {mres['measured_hz']:.2f} Hz measured, "
                     f"{mres['simulated_hz']:.2f} Hz in the model")
    return text + (f" ({'; '.join(extra)})" if extra else "")


def how_far_line(result):
    """'held-out gap 0.299 -> 0.037, shrink 0.88 (90 %: 0.83-0.91)'."""
    before = (result.get("gap_before") or {}).get("overall")
    after = (result.get("gap_after") or {}).get("overall")
    unc = result.get("uncertainty") or {}
    text = f"gap (overall) {before:.3f}" if before is not None else "gap: n/a"
    if after is not None and result.get("effects") != ["unexplained"]:
        text += f" -> {after:.3f} held out"
        shrink = result.get("shrink_fraction")
        if shrink is not None:
            text += f", shrink {shrink:.2f}"
            iv = unc.get("shrink_fraction_90")
            if iv:
                text += f" (90 %: {iv[0]:.2f}-{iv[1]:.2f})"
    return text


def fault_lines(result):
    """One line per measurement fault (``measurement_faults``, fit/faults.fault_text) and
    data-quality warning (``data_quality``, io/quality.format_warning), as an engineer would
    say it: what looks wrong, the evidence, and what was done about it."""
    return ([fault_text(f, below=True) for f in result.get("measurement_faults") or []]
            + [f"data quality: {format_warning(w, with_run=True)}"
               for w in result.get("data_quality") or []])


def verdict_lines(result):
    """The verdict as lines of plain text (``diagnose`` without ``--json``)."""
    effects = [e for e in result.get("effects", []) if e != "unexplained"]
    lines = fault_lines(result) + [where_line(result)]
    if effects:
        lines.append(f"effects: {', '.join(effects)}")
    elif result.get("partial_effects"):
        lines.append("effects: unexplained (partly explained by "
                     f"{', '.join(result['partial_effects'])}: the gap left is still "
                     "above the limit)")
    elif not result.get("significant_gap", True):
        lines.append("effects: none needed (no significant gap)")
    else:
        lines.append("effects: unexplained (no effect of the library shrinks the gap "
                     "enough)")
    for head, details in effect_lines(result):
        lines.append(f"  {head}")
        lines += [f"    {d}" for d in details]
    lines.append(how_far_line(result))
    return lines
