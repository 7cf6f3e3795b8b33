"""Measured runs: the ``nibble-run/1`` format (docs/measured-data.md).

A run is ``NAME.json`` (metadata) beside ``NAME.csv`` (header ``time_s,<channel>,...``)
or ``NAME.mat`` (MATLAB, one variable per channel plus a time variable, as exported
by dSPACE ControlDesk), or a logger's ``NAME.mf4``/``.mdf``/``.dat``/``.tdms`` read
through a channel map (:mod:`~.loggers`, :mod:`~.mapping`). :func:`load_run` reads and
validates one run into a :class:`Run` whose ``time`` is in s and whose ``channels``
are SI (rad, rad/s, rad/s^2, m/s^2, N) whatever units the file declares;
:func:`write_run` writes one atomically. Every problem raises :class:`RunFileError`
(an ``InputError``) whose message starts with the file and says what is wrong.

The reader relies on the documented format only and is tolerant where it allows:
any column order, any subset of the known channels, unit spellings from
:data:`UNITS` (case-insensitive, ``deg/s^2`` = ``deg/s²`` = ``deg/sec/sec``), a UTF-8
byte-order mark, CRLF line ends, blank lines, ``#`` comment lines and trailing
commas in the CSV,
numbers written as strings in the JSON, unknown extra metadata keys (kept in
``Run.extra`` with a warning).
"""

import dataclasses as dc
import io
import json
import math
import os
from pathlib import Path

import numpy as np

from nibble_drake.analysis.gap.io.channels import (
    CHANNELS,
    SI_UNITS,
    UNITS,
    RunFileError,
    accepted_units,
    normalise_unit,
    unit_factor,
    unknown_channel,
)
from nibble_drake.analysis.gap.io.data_sets import check_one_data_set
from nibble_drake.analysis.gap.io.loggers import is_logger_file, read_logger
from nibble_drake.analysis.gap.io.metadata_values import (
    Shaker,
    mapping_in,
    number_in,
    parse_shaker,
    parse_tire_pressure,
    tire_pressure_metadata,
)
from nibble_drake.analysis.gap.io.readers import read_csv_columns, read_mat_columns, run_files
from nibble_drake.errors import InputError
from nibble_drake.files import atomic_write_bytes
from nibble_drake.units import MPH_TO_MPS

__all__ = [
    "CHANNELS",
    "FORMAT",
    "TESTS",
    "UNITS",
    "Imbalance",
    "Run",
    "SI_UNITS",
    "RunFileError",
    "Shaker",
    "load_run",
    "load_runs",
    "normalise_unit",
    "unit_factor",
    "write_run",
]

FORMAT = "nibble-run/1"
"""The format identifier this reader knows (JSON key ``"format"``)."""

TESTS = ("road", "shop", "modal")
"""Allowed values of ``"test"``."""

RIGS = ("steering", "vehicle_one_knuckle", "axle")
"""Allowed values of ``"rig"`` (modal runs): the test setup the forward model takes
(docs/measured-data.md section 2, docs/gap.md "Forward model")."""
DEFAULT_RIG = "steering"
"""A modal run without ``"rig"``: the steering isolated (App. D as the steering
identification models it)."""

_KNOWN_KEYS = {"format", "test", "speed_mph", "imbalance", "shaker", "rig", "sample_rate_hz",
               "channels", "vehicle", "notes", "data_set", "tire_pressure_kpa"}
_RATE_TOLERANCE = 0.01


# ---------------------------------------------------------------- dataclasses
@dc.dataclass
class Imbalance:
    """A wheel weight at the rim: which wheel, mass (g) and angle (deg)."""

    wheel: str  # "left" or "right"
    mass_g: float  # g
    angle_deg: float  # deg, at the rim, in the wheel's spin direction

    @property
    def mass_kg(self):
        """Mass in kg."""
        return self.mass_g * 1e-3

    @property
    def angle_rad(self):
        """Angle in rad."""
        return math.radians(self.angle_deg)


@dc.dataclass(eq=False)
class Run:
    """One measured (or simulated) run.

    ``time`` is in s; ``channels`` maps channel names (:data:`CHANNELS`) to SI
    arrays of the same length; ``units`` holds the unit each channel is written
    in (defaults to SI; :func:`load_run` keeps the file's units so a round trip
    preserves them).
    """

    name: str
    test: str  # "road", "shop" or "modal"
    sample_rate_hz: float  # Hz
    time: np.ndarray  # s
    channels: dict  # name -> np.ndarray, SI
    units: dict = dc.field(default_factory=dict)  # name -> unit spelling
    speed_mph: float | None = None  # mph (road, shop)
    imbalance: list = dc.field(default_factory=list)  # list[Imbalance]
    shaker: Shaker | None = None  # modal
    rig: str | None = None  # modal: the test setup (RIGS); None = DEFAULT_RIG
    vehicle: str | dict | None = None
    notes: str | None = None
    data_set: str | None = None  # which data set (test campaign, synthetic truth) it is of
    extra: dict = dc.field(default_factory=dict)  # unknown metadata keys, kept
    source: Path | None = None  # the data file it was read from
    warnings: list = dc.field(default_factory=list)
    logger: dict | None = None  # read from a logger file: LoggerData.info (map, unmapped...)
    tire_pressure: dict | None = None  # {"left": Pa, "right": Pa} (tire_pressure_kpa)

    def __post_init__(self):
        for name in self.channels:
            if name not in self.units and name in CHANNELS:
                self.units[name] = SI_UNITS[CHANNELS[name]]

    @property
    def speed_mps(self):
        """Speed in m/s (None for modal tests without a speed)."""
        return None if self.speed_mph is None else self.speed_mph * MPH_TO_MPS

    @property
    def duration_s(self):
        """Length of the record, s."""
        return float(self.time[-1] - self.time[0])

    def channel(self, name):
        """The SI array of one channel; InputError naming the run if absent."""
        if name not in self.channels:
            raise RunFileError(f"{self.source or self.name}: no channel '{name}' "
                               f"(has {', '.join(self.channels) or 'none'})")
        return self.channels[name]

    def metadata(self):
        """The JSON metadata of the run (a dict in the file's units)."""
        meta = {"format": FORMAT, "test": self.test}
        if self.speed_mph is not None:
            meta["speed_mph"] = float(self.speed_mph)
        meta["imbalance"] = [{"wheel": i.wheel, "mass_g": float(i.mass_g),
                              "angle_deg": float(i.angle_deg)} for i in self.imbalance]
        if self.shaker is not None:
            meta["shaker"] = self.shaker.metadata()
        if self.rig is not None:
            meta["rig"] = self.rig
        if self.tire_pressure is not None:
            meta["tire_pressure_kpa"] = tire_pressure_metadata(self.tire_pressure)
        meta["sample_rate_hz"] = float(self.sample_rate_hz)
        meta["channels"] = {name: self.units[name] for name in self.channels}
        if self.vehicle is not None:
            meta["vehicle"] = self.vehicle
        if self.notes is not None:
            meta["notes"] = self.notes
        if self.data_set is not None:
            meta["data_set"] = self.data_set
        for key, value in self.extra.items():
            meta.setdefault(key, value)
        return meta


# ------------------------------------------------------------- JSON metadata
def _no_duplicates(pairs):
    keys = [k for k, _ in pairs]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise ValueError(f"duplicate key '{dup[0]}'")
    return dict(pairs)


def _reject_constant(name):
    raise ValueError(f"non-finite number {name} (not valid JSON)")


def _read_json(path):
    try:
        data = path.read_bytes()
    except OSError as e:
        raise RunFileError(f"{path}: cannot read ({e.strerror or e})") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise RunFileError(f"{path}: not UTF-8 text") from None
    try:
        return json.loads(text, object_pairs_hook=_no_duplicates,
                          parse_constant=_reject_constant)
    except json.JSONDecodeError as e:
        raise RunFileError(f"{path}: not valid JSON ({e.msg} at line {e.lineno}, "
                           f"column {e.colno})") from None
    except (ValueError, RecursionError) as e:
        raise RunFileError(f"{path}: not valid JSON ({str(e).splitlines()[0][:80]})") from None


def _parse_test(raw, src):
    """The checked ``format`` key and the normalised ``test`` key (road, shop or modal)."""
    fmt = raw.get("format")
    if fmt is None:
        raise RunFileError(f"{src}: missing key 'format' (expected \"{FORMAT}\")")
    if not isinstance(fmt, str) or fmt.strip() != FORMAT:
        if isinstance(fmt, str) and fmt.strip().startswith("nibble-run/"):
            raise RunFileError(f"{src}: format: unknown version {fmt!r} (this reader knows "
                               f"\"{FORMAT}\")")
        raise RunFileError(f"{src}: format: expected \"{FORMAT}\", got {json.dumps(fmt)[:40]}")
    test = raw.get("test")
    if test is None:
        raise RunFileError(f"{src}: missing key 'test' (expected one of {', '.join(TESTS)})")
    if not isinstance(test, str) or test.strip().lower() not in TESTS:
        raise RunFileError(f"{src}: test: expected one of {', '.join(TESTS)}, got "
                           f"{json.dumps(test)[:40]}")
    return test.strip().lower()


def _parse_imbalance(raw, src, warnings):
    """The ``imbalance`` list as :class:`Imbalance` (g, deg); unknown keys go to ``warnings``."""
    imbalance = []
    raw_imb = [] if raw.get("imbalance") is None else raw["imbalance"]
    if not isinstance(raw_imb, list):
        raise RunFileError(f"{src}: imbalance: expected a list of {{\"wheel\", \"mass_g\", "
                           f"\"angle_deg\"}} objects, got {type(raw_imb).__name__}")
    for i, entry in enumerate(raw_imb):
        where = f"imbalance[{i}]"
        entry = mapping_in(entry, where, src)
        for key in ("wheel", "mass_g", "angle_deg"):
            if key not in entry:
                raise RunFileError(f"{src}: {where}: missing key '{key}'")
        wheel = entry["wheel"]
        if not isinstance(wheel, str) or wheel.strip().lower() not in ("left", "right"):
            raise RunFileError(f"{src}: {where}.wheel: expected \"left\" or \"right\", got "
                               f"{json.dumps(wheel)[:40]}")
        mass = number_in(entry["mass_g"], f"{where}.mass_g", src, nonnegative=True)
        angle = number_in(entry["angle_deg"], f"{where}.angle_deg", src)
        for key in sorted(set(entry) - {"wheel", "mass_g", "angle_deg"}):
            warnings.append(f"{where}: ignored unknown key '{key}'")
        imbalance.append(Imbalance(wheel.strip().lower(), mass, angle))
    return imbalance


def _parse_units(raw, src):
    """The ``channels`` key: channel name -> the unit spelling declared for it (checked)."""
    if "channels" not in raw:
        raise RunFileError(f"{src}: missing key 'channels' ({{channel name: unit}})")
    channels = mapping_in(raw["channels"], "channels", src)
    if not channels:
        raise RunFileError(f"{src}: channels: expected at least one channel")
    for name, unit in channels.items():
        dim = CHANNELS.get(name)
        if dim is None:
            raise RunFileError(f"{src}: channels: {unknown_channel(name)}")
        if not isinstance(unit, str):
            raise RunFileError(f"{src}: channels.{name}: expected a unit string, got "
                               f"{json.dumps(unit)[:40]}")
        if unit_factor(unit, dim) is None:
            raise RunFileError(f"{src}: channels.{name}: unknown unit {unit!r} for a "
                               f"{dim.replace('_', ' ')} (accepted: {accepted_units(dim)})")
    return dict(channels)


def _parse_meta(raw, src):
    """Validate the metadata dict; return the Run fields (without data)."""
    if not isinstance(raw, dict):
        raise RunFileError(f"{src}: expected a JSON object at the top level, got "
                           f"{type(raw).__name__}")
    warnings = []
    test = _parse_test(raw, src)
    rolling = test in ("road", "shop")  # speed_mph required and > 0; modal: optional, >= 0
    speed = raw.get("speed_mph")
    if rolling and speed is None:
        raise RunFileError(f"{src}: missing key 'speed_mph' (required for a {test} test)")
    if speed is not None:
        speed = number_in(speed, "speed_mph", src, positive=rolling, nonnegative=not rolling)
    imbalance = _parse_imbalance(raw, src, warnings)
    shaker = parse_shaker(raw, test, src, warnings)
    tire_pressure = parse_tire_pressure(raw, test, src)
    rig = raw.get("rig")
    if rig is not None:
        if test != "modal":
            raise RunFileError(f"{src}: rig: only for a modal test (this run is {test})")
        if not isinstance(rig, str) or rig.strip().lower() not in RIGS:
            raise RunFileError(f"{src}: rig: expected one of {', '.join(RIGS)}, got "
                               f"{json.dumps(rig)[:40]}")
        rig = rig.strip().lower()
    if "sample_rate_hz" not in raw:
        raise RunFileError(f"{src}: missing key 'sample_rate_hz'")
    rate = number_in(raw["sample_rate_hz"], "sample_rate_hz", src, positive=True)
    units = _parse_units(raw, src)
    vehicle = raw.get("vehicle")
    if vehicle is not None and not isinstance(vehicle, str | dict):
        raise RunFileError(f"{src}: vehicle: expected a string (name or vehicle file) or an "
                           f"object, got {type(vehicle).__name__}")
    notes = raw.get("notes")
    if notes is not None and not isinstance(notes, str):
        notes = json.dumps(notes)
        warnings.append("notes: not a string, kept as JSON text")
    data_set = raw.get("data_set")
    if data_set is not None and (not isinstance(data_set, str) or not data_set.strip()):
        raise RunFileError(f"{src}: data_set: expected a non-empty string (the data set the "
                           f"run belongs to), got {json.dumps(data_set)[:40]}")
    extra = {k: v for k, v in raw.items() if k not in _KNOWN_KEYS}
    warnings += [f"ignored unknown metadata key '{key}'" for key in sorted(extra, key=str)]
    return dict(test=test, speed_mph=speed, imbalance=imbalance, shaker=shaker, rig=rig,
                tire_pressure=tire_pressure, sample_rate_hz=rate, units=units, vehicle=vehicle,
                notes=notes,
                data_set=None if data_set is None else data_set.strip(), extra=extra,
                warnings=warnings)


# -------------------------------------------------------------------- loading
def load_run(path, channel_map=None):
    """Load and validate one run (NAME.json, or its data file with the JSON beside).

    ``channel_map`` (a :class:`~.mapping.ChannelMap`) names a logger file's channels; the
    JSON of a logger run may then leave out ``channels`` and ``sample_rate_hz``.

    Returns:
        :class:`Run` with ``time`` in s and ``channels`` in SI.

    Raises:
        RunFileError: naming the file and what is wrong.
    """
    js, data_path, warnings = run_files(path)
    raw, logged = _read_json(js), None
    if is_logger_file(data_path) and isinstance(raw, dict):
        logged = read_logger(data_path, channel_map, meta_name=js.name,
                             declared=_parse_units(raw, js) if "channels" in raw else None)
        raw = {"sample_rate_hz": logged.rate_hz, **raw, "channels": logged.units}
        warnings = warnings + logged.warnings
    meta = _parse_meta(raw, js)
    if logged is not None:
        time, cols, linenos = logged.time, logged.columns, None
    elif data_path.suffix.lower() == ".csv":
        time, cols, linenos = read_csv_columns(data_path)
    else:
        time, cols, linenos = read_mat_columns(data_path)
    src = data_path

    def where(i):
        return f"line {linenos[i]}" if linenos is not None else f"sample {i}"

    declared = meta["units"]
    for name in cols:
        if name not in CHANNELS:
            raise RunFileError(f"{src}: {unknown_channel(name)}")
    extra = [n for n in cols if n not in declared]
    if extra:
        raise RunFileError(f"{src}: channel '{extra[0]}' is in the data but not declared in "
                           f"{js.name} 'channels'")
    missing = [n for n in declared if n not in cols]
    if missing:
        raise RunFileError(f"{src}: channel '{missing[0]}' declared in {js.name} is missing "
                           "from the data")
    if time.size < 2:
        raise RunFileError(f"{src}: expected at least 2 samples, got {time.size}")
    bad = np.flatnonzero(~np.isfinite(time))
    if bad.size:
        raise RunFileError(f"{src}: time: NaN or inf at {where(bad[0])}")
    step = np.diff(time)
    bad = np.flatnonzero(~(step > 0))
    if bad.size:
        raise RunFileError(f"{src}: time is not strictly increasing at {where(bad[0] + 1)} "
                           f"({time[bad[0]]:g} s then {time[bad[0] + 1]:g} s)")
    for name, values in cols.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise RunFileError(f"{src}: channel '{name}': NaN or inf at {where(bad[0])}")
    rate = (time.size - 1) / (time[-1] - time[0])
    stated = meta["sample_rate_hz"]
    if not math.isfinite(rate) or abs(rate - stated) > _RATE_TOLERANCE * stated:
        raise RunFileError(f"{src}: sample_rate_hz {stated:g} in {js.name} contradicts the "
                           f"time column ({rate:.6g} Hz mean rate; allowed difference 1%)")
    channels = {}
    for name in declared:
        factor = unit_factor(declared[name], CHANNELS[name])
        channels[name] = np.asarray(cols[name], dtype=float) * factor
    _check_consistency(src, js, time, channels, meta, where)
    return Run(name=js.stem, time=np.asarray(time, dtype=float), channels=channels,
               source=src, logger=None if logged is None else logged.info,
               **{**meta, "warnings": warnings + meta["warnings"]})


def _check_consistency(src, js, time, channels, meta, where):
    """Metadata that contradicts the data (besides the sample rate)."""
    for name in ("wheel_angle_left", "wheel_angle_right"):
        if name in channels:
            jumps = np.flatnonzero(np.abs(np.diff(channels[name])) > math.pi)
            if jumps.size:
                raise RunFileError(
                    f"{src}: channel '{name}': jumps by more than half a revolution at "
                    f"{where(jumps[0] + 1)}; expected an unwrapped angle (and a sample rate "
                    "above twice the wheel frequency)")
    shaker = meta["shaker"]
    if meta["test"] == "modal" and "shaker_force" in channels and \
            (time[-1] - time[0]) * shaker.frequency_hz >= 10:
        force = channels["shaker_force"] - np.mean(channels["shaker_force"])
        w = 2 * math.pi * shaker.frequency_hz * time
        basis = np.column_stack([np.cos(w), np.sin(w)])
        coef, *_ = np.linalg.lstsq(basis, force, rcond=None)
        at_stated = float(np.sqrt(np.mean((basis @ coef) ** 2)))
        total = float(np.sqrt(np.mean(force ** 2)))
        if total > 0 and at_stated < 0.2 * total:
            raise RunFileError(
                f"{src}: shaker.frequency_hz {shaker.frequency_hz:g} in {js.name} contradicts "
                f"the shaker_force channel (only {100 * at_stated / total:.0f}% of its rms is "
                "at that frequency)")


def _is_run_json(path):
    try:
        raw = json.loads(path.read_bytes().decode("utf-8-sig"))
    except (OSError, ValueError, RecursionError):
        return True  # let load_run report it
    fmt = raw.get("format") if isinstance(raw, dict) else None
    return isinstance(fmt, str) and fmt.strip().startswith("nibble-run")


def load_runs(paths_or_dirs, channel_map=None):
    """Load runs from files and directories (every run ``*.json`` in a directory);
    ``channel_map`` as for :func:`load_run` (logger files).

    In a directory, JSON files whose ``"format"`` is not ``nibble-run/...`` are
    skipped (reports, configs); a run file with an error raises. Runs are
    returned in sorted path order, each file once.
    """
    if isinstance(paths_or_dirs, str | os.PathLike):
        paths_or_dirs = [paths_or_dirs]
    files = []
    for entry in paths_or_dirs:
        p = Path(entry)
        if p.is_dir():
            found = [j for j in sorted(p.glob("*.json")) if _is_run_json(j)]
            if not found:
                raise RunFileError(f"{p}: no measured runs (NAME.json with "
                                   f"\"format\": \"{FORMAT}\") in this directory")
            files += found
        else:
            files.append(p)
    seen, runs = set(), []
    for f in files:
        key = run_files(f)[0].resolve()
        if key in seen:
            continue
        seen.add(key)
        runs.append(load_run(f, channel_map))
    for entry in paths_or_dirs:
        d = Path(entry)
        if d.is_dir():
            check_one_data_set(d, [r for r in runs if r.source is not None
                                    and Path(r.source).resolve().parent == d.resolve()])
    return runs


# -------------------------------------------------------------------- writing
def _check_run(run):
    name = run.name or "run"
    if run.test not in TESTS:
        raise RunFileError(f"{name}: test: expected one of {', '.join(TESTS)}, got {run.test!r}")
    if run.rig is not None and (run.test != "modal" or run.rig not in RIGS):
        raise RunFileError(f"{name}: rig: expected one of {', '.join(RIGS)} on a modal run")
    time = np.asarray(run.time, dtype=float).ravel()
    if time.size < 2 or not np.all(np.isfinite(time)) or np.any(np.diff(time) <= 0):
        raise RunFileError(f"{name}: time: expected >= 2 finite, strictly increasing samples")
    if not run.channels:
        raise RunFileError(f"{name}: channels: expected at least one channel")
    for ch, values in run.channels.items():
        if ch not in CHANNELS:
            raise RunFileError(f"{name}: {unknown_channel(ch)}")
        if np.asarray(values).size != time.size:
            raise RunFileError(f"{name}: channel '{ch}' has {np.asarray(values).size} "
                               f"samples, time has {time.size}")
        if unit_factor(run.units.get(ch, SI_UNITS[CHANNELS[ch]]), CHANNELS[ch]) is None:
            raise RunFileError(f"{name}: channels.{ch}: unknown unit {run.units.get(ch)!r}")
    return time


def write_run(run, path, *, data_format="csv"):
    """Write a run as NAME.json + NAME.csv (or NAME.mat), each atomically.

    Channels are written in ``run.units`` (converted from SI). The data file is
    written first and the JSON last, each to a temporary file renamed into
    place, so a reader never sees a half-written run. A stale data file of the
    other format beside it is removed (it would shadow or contradict the new one).

    Args:
        run: the :class:`Run`.
        path: NAME.json, NAME.csv, NAME.mat or NAME (directory must exist).
        data_format: ``"csv"`` or ``"mat"`` (a .csv/.mat ``path`` overrides it).

    Returns:
        The path of the JSON file.
    """
    p = Path(path)
    if p.suffix.lower() in (".csv", ".mat"):
        data_format = p.suffix.lower()[1:]
    if data_format not in ("csv", "mat"):
        raise InputError(f"data_format: expected 'csv' or 'mat', got {data_format!r}")
    stem = p.with_suffix("") if p.suffix.lower() in (".json", ".csv", ".mat") else p
    if not stem.parent.is_dir():
        raise InputError(f"{stem.parent}: no such directory")
    time = _check_run(run)
    names = list(run.channels)
    units = {n: run.units.get(n, SI_UNITS[CHANNELS[n]]) for n in names}
    file_values = [np.asarray(run.channels[n], dtype=float).ravel()
                   / unit_factor(units[n], CHANNELS[n]) for n in names]
    data_path = Path(f"{stem}.{data_format}")
    if data_format == "csv":
        def write(fh):
            buf = io.StringIO()
            np.savetxt(buf, np.column_stack([time, *file_values]), delimiter=",",
                       fmt="%.17g", header=",".join(["time_s", *names]), comments="")
            fh.write(buf.getvalue().encode())
    else:
        from scipy import io as sio

        def write(fh):
            sio.savemat(fh, {"time_s": time, **dict(zip(names, file_values, strict=True))},
                        do_compression=True, oned_as="column")
    atomic_write_bytes(data_path, write)
    other = Path(f"{stem}.{'mat' if data_format == 'csv' else 'csv'}")
    if other.exists():
        other.unlink()
    meta = run.metadata()
    meta["channels"] = units
    js = Path(f"{stem}.json")
    atomic_write_bytes(js, lambda fh: fh.write((json.dumps(meta, indent=2) + "\n").encode()))
    return js
