"""Test helper: a ``nibble-run/1`` run written as a logger would write it (the inverse of
``runs convert``): MDF 4 (``.mf4``), MDF 3 (``.mdf``) or TDMS, with a campaign's channel
names, the file's own units, a wrapped 0-360 deg wheel angle, tie rods logged
compression-positive (``sign: -1`` in the map), optional channels at half the rate, and a
few unmapped bus channels; beside it ``NAME.json`` without ``channels``, and the channel
map (``nibble-map/1``) that reads it back.

Uses the libraries themselves (asammdf's ``MDF.append`` of ``Signal``s, npTDMS's
``TdmsWriter``): the extra ``mdf``.
"""

import json
import math
from pathlib import Path

import numpy as np

from nibble_drake.analysis.gap.io.channels import CHANNELS, unit_factor
from nibble_drake.analysis.gap.io.runs import load_runs

LOGGER_NAMES = {
    "sw_angular_acceleration": "SW_Acc",
    "sw_angular_rate": "SW_Rate",
    "pinion_angular_rate": "Pinion_Rate",
    "tie_rod_force_left": "TieRod_L_Force",
    "tie_rod_force_right": "TieRod_R_Force",
    "rack_acceleration": "Rack_AccY",
    "rack_housing_acceleration": "RackHousing_AccY",
    "uca_acceleration_x": "UCA_AccX",
    "uca_acceleration_y": "UCA_AccY",
    "lca_acceleration_x": "LCA_AccX",
    "lca_acceleration_y": "LCA_AccY",
    "knuckle_yaw_rate": "Knuckle_YawRate",
    "wheel_angle_left": "WheelAngle_L",
    "wheel_angle_right": "WheelAngle_R",
    "shaker_force": "Shaker_Force",
}
"""Toolkit channel -> the campaign's logger name."""

SIGNS = {"tie_rod_force_left": -1, "tie_rod_force_right": -1}
"""Channels the logger records with the other sign (gauges wired compression-positive)."""

FILE_UNITS = {"sw_angular_acceleration": "°/s²", "sw_angular_rate": "°/s",
              "pinion_angular_rate": "deg/s", "knuckle_yaw_rate": "deg/sec",
              "wheel_angle_left": "°", "wheel_angle_right": "°"}
"""Units as the logger spells them (the rest: the run's own units)."""

UNITLESS = ("tie_rod_force_right",)
"""Channels logged without a unit: the map gives it (``unit: N``)."""

TIE_RODS = ("tie_rod_force_left", "tie_rod_force_right")

BUS_CHANNELS = {"Vehicle_Speed": "km/h", "Battery_Voltage": "V"}
"""Unmapped channels of the file (logged at 10 Hz): the map leaves them out."""

SUFFIX = {"mf4": ".mf4", "mdf3": ".mdf", "tdms": ".tdms"}


def channel_map_doc(channels):
    """The ``nibble-map/1`` document (a dict) for these toolkit channels."""
    out = {}
    for ch in channels:
        entry = {"channel": ch}
        if ch in SIGNS:
            entry["sign"] = SIGNS[ch]
        if ch in UNITLESS:
            entry["unit"] = "N"
        out[LOGGER_NAMES[ch]] = entry if len(entry) > 1 else ch
    return {"format": "nibble-map/1", "channels": out}


def write_map(path, channels):
    """Write the channel map for ``channels`` as YAML; returns the path."""
    import yaml

    path = Path(path)
    path.write_text(yaml.safe_dump(channel_map_doc(channels), sort_keys=False,
                                   allow_unicode=True))
    return path


def _logged(run, ch):
    """(unit as logged, values as logged) of one toolkit channel of ``run``."""
    unit = FILE_UNITS.get(ch, run.units[ch])
    values = np.asarray(run.channels[ch], dtype=float) / unit_factor(unit, CHANNELS[ch])
    if CHANNELS[ch] == "angle":  # an encoder's wrapped angle: 0-360 deg
        values = np.mod(values, 2 * math.pi / unit_factor(unit, "angle"))
    values = values * SIGNS.get(ch, 1)
    return ("" if ch in UNITLESS else unit), values


def _groups(run, slow):
    """{rate label: (time s, [(logger name, unit, values)])}: fast, slow (every 2nd
    sample) and the 10 Hz bus group."""
    fast, half = [], []
    for ch in run.channels:
        unit, values = _logged(run, ch)
        (half if ch in slow else fast).append((LOGGER_NAMES[ch], unit, values))
    t = np.asarray(run.time, dtype=float)
    groups = {"fast": (t, fast)}
    if half:
        groups["slow"] = (t[::2], [(n, u, v[::2]) for n, u, v in half])
    t_bus = np.arange(t[0], t[-1], 0.1)
    groups["bus"] = (t_bus, [(n, u, np.full(t_bus.size, 12.5 if u == "V" else 80.0))
                             for n, u in BUS_CHANNELS.items()])
    return groups


def write_mdf(path, groups, version="4.10"):
    """Write the groups as an MDF file with asammdf (one channel group per rate)."""
    from asammdf import MDF, Signal

    mdf = MDF(version=version)
    for label, (time, signals) in groups.items():
        if signals:
            mdf.append([Signal(v, time, name=n, unit=u) for n, u, v in signals],
                       comment=f"{label} channels")
    mdf.save(str(path), overwrite=True)
    mdf.close()


def write_tdms(path, groups, time_channel=False):
    """Write the groups as a TDMS file with npTDMS: one group per rate, time from the
    waveform properties (``wf_increment``, ``wf_start_offset``, ``wf_start_time``) or,
    with ``time_channel``, from a ``Time`` channel (s) in each group."""
    from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

    objects = [RootObject({"name": Path(path).stem})]
    start = np.datetime64("2024-05-01T10:00:00.000000", "us")
    for label, (time, signals) in groups.items():
        if not signals:
            continue
        group = label.capitalize()
        objects.append(GroupObject(group))
        if time_channel:
            objects.append(ChannelObject(group, "Time", time, properties={"unit_string": "s"}))
        for name, unit, values in signals:
            props = {"unit_string": unit} if unit else {}
            if not time_channel:
                props.update(wf_increment=float((time[-1] - time[0]) / (time.size - 1)),
                             wf_start_offset=float(time[0]), wf_start_time=start)
            objects.append(ChannelObject(group, name, values, properties=props))
    with TdmsWriter(str(path)) as w:
        w.write_segment(objects)


def write_logger_run(run, directory, fmt="mf4", *, slow=(), time_channel=False,
                     keep_rate=True):
    """Write ``run`` as a logger file NAME.<fmt suffix> + NAME.json (no ``channels``).

    ``slow``: toolkit channels logged at half the rate; ``keep_rate``: keep
    ``sample_rate_hz`` in the JSON (else it is left out, the reader takes the time base's).
    Returns the JSON path.
    """
    directory = Path(directory)
    data = directory / f"{run.name}{SUFFIX[fmt]}"
    groups = _groups(run, set(slow))
    if fmt == "tdms":
        write_tdms(data, groups, time_channel=time_channel)
    else:
        write_mdf(data, groups, version="3.30" if fmt == "mdf3" else "4.10")
    meta = run.metadata()
    del meta["channels"]
    if not keep_rate:
        del meta["sample_rate_hz"]
    js = directory / f"{run.name}.json"
    js.write_text(json.dumps(meta, indent=2) + "\n")
    return js


def write_logger_campaign(src, directory, fmt="mf4", *, slow=(), time_channel=False):
    """Every run of the ``nibble-run/1`` directory ``src`` as logger files in
    ``directory`` (created), with the campaign's channel map ``directory/map.yaml``.
    Returns the map's path."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    runs = load_runs(src)
    channels = []
    for run in runs:
        write_logger_run(run, directory, fmt, slow=slow, time_channel=time_channel)
        channels += [ch for ch in run.channels if ch not in channels]
    return write_map(directory / "map.yaml", channels)
