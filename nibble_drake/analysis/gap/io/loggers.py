"""Logger files read directly: ASAM MDF (``.mf4``, MDF 3 ``.mdf``/``.dat``) and NI TDMS.

A logger file holds channels under the logger's names, each with its own unit and its
own time base (often several rates in one file). :func:`read_logger` takes the channels
a :class:`~nibble_drake.analysis.gap.io.mapping.ChannelMap` names (without a map: the
logged channels already named like the toolkit's), resolves each one's unit (the map's
``unit``, else the file's channel unit, else the run's ``NAME.json`` ``channels``; an
unknown or missing unit is an error naming the channel, never a silent 1.0), applies the
map's sign, unwraps angles, and resamples every channel onto one time base:

- **the time base** is that of the fastest mapped channel (the most samples per second;
  the first in the map on a tie), cut to the span every mapped channel covers (nothing
  is extrapolated);
- **the method** is piecewise-cubic Hermite interpolation (PCHIP, ``scipy``): it is
  exact on the samples, local, and never overshoots the logged values, so a clipped
  channel stays flat at its clip level and a dropout stays flat for the data-quality
  checks (a cubic spline rings at flat tops, linear interpolation attenuates): a
  12 Hz line logged at 500 Hz and resampled to 1 kHz keeps its order-1 amplitude to
  1.5e-5 (linear: 1.4e-3). A channel whose samples fall on the time base is copied,
  not interpolated;
- **angles** (``wheel_angle_*``) are unwrapped (period 360 deg in the channel's unit)
  before they are interpolated, so a logger's wrapped 0-360 deg saw-tooth is never
  interpolated across its wrap; they stay unwrapped, as ``nibble-run/1`` stores them.

The libraries are the optional extra ``mdf`` (``pip install -e ".[mdf]"``): asammdf for
MDF, npTDMS for TDMS; without them reading such a file is an error naming the extra.
Values are returned in the resolved unit (sign applied); ``load_run`` converts to SI.
docs/measured-data.md section 10.
"""

import contextlib
import dataclasses as dc
import difflib
import gc
import importlib
import logging
import math
import sys
from pathlib import Path

import numpy as np

from nibble_drake.analysis.gap.io.channels import (
    CHANNELS,
    UNITS,
    RunFileError,
    accepted_units,
    normalise_unit,
    unit_factor,
)
from nibble_drake.analysis.gap.io.mapping import MapEntry, quantity
from nibble_drake.analysis.gap.io.readers import TIME_NAMES_MAT

__all__ = ["EXTRA", "LOGGER_SUFFIXES", "MIN_RATE_HZ", "LoggedChannel", "LoggerData",
           "is_logger_file", "read_logger", "resample"]

LOGGER_SUFFIXES = {".mf4": "MDF", ".mdf": "MDF", ".dat": "MDF", ".tdms": "TDMS"}
"""Logger file suffixes (any case) and their format."""

EXTRA = 'pip install -e ".[mdf]"'
"""How to install the optional libraries (asammdf, npTDMS)."""

MIN_RATE_HZ = 40.0
"""A mapped channel logged slower than this gets a warning: the nibble-band comparison
needs 40 Hz or more (docs/measured-data.md section 8)."""

_LIBRARIES = {"MDF": ("asammdf", "asammdf"), "TDMS": ("nptdms", "npTDMS")}
_TRUNCATED = ("less data than expected",)  # npTDMS's warning on a cut-off last segment


@dc.dataclass
class LoggedChannel:
    """One channel as the file holds it: logger name, time (s), values, stated unit."""

    name: str
    time: np.ndarray  # s
    values: np.ndarray  # in ``unit``
    unit: str | None  # as the file states it (None: none stated)
    start_ns: int | None = None  # absolute start (TDMS wf_start_time), ns since 1970


@dc.dataclass
class LoggerData:
    """The mapped channels of a logger file on one time base (``time``, s).

    ``columns`` maps toolkit channels to values in ``units`` (sign applied, angles
    unwrapped); ``info`` says how they were read (file format, map, logger names, rates,
    the time base, which were resampled, the logged channels left unmapped).
    """

    time: np.ndarray  # s
    columns: dict  # toolkit channel -> values in units[channel]
    units: dict  # toolkit channel -> accepted unit spelling
    rate_hz: float  # mean rate of the time base, Hz
    info: dict
    warnings: list


def is_logger_file(path):
    """True for a ``.mf4``, ``.mdf``, ``.dat`` or ``.tdms`` file name."""
    return Path(path).suffix.lower() in LOGGER_SUFFIXES


# ------------------------------------------------------------ library plumbing
def _library(kind, path):
    module, package = _LIBRARIES[kind]
    try:
        return importlib.import_module(module)
    except ImportError:
        raise RunFileError(f"{path}: reading {kind} files needs {package}, the optional "
                           f"extra mdf: {EXTRA}") from None


@contextlib.contextmanager
def _library_log(prefix):
    """Collect the library's log records (WARNING and up) instead of printing them."""
    messages = []

    class Collect(logging.Handler):
        def emit(self, record):
            messages.append(record.getMessage())

    handler = Collect(logging.WARNING)
    names = [prefix] + [n for n in logging.root.manager.loggerDict if n.startswith(prefix + ".")]
    saved = []
    for name in names:
        log = logging.getLogger(name)
        saved.append((log, log.handlers[:], log.propagate))
        log.handlers[:] = [handler]
        log.propagate = False
    try:
        yield messages
    finally:
        for log, handlers, propagate in saved:
            log.handlers[:] = handlers
            log.propagate = propagate


def _reason(e, path):
    text = (str(e).splitlines() or [""])[0].replace(f'"{path}"', "the file")
    return f"{type(e).__name__}: {text.replace(str(path), 'the file')[:100]}"


class _Mdf:
    """An MDF file through asammdf: channels by name (master channels excluded)."""

    def __init__(self, path):
        asammdf = _library("MDF", path)
        self.path, self.warnings, reason = path, [], None
        previous = sys.unraisablehook
        sys.unraisablehook = lambda _u: None  # a half-built reader's __del__ fails loudly
        try:
            with _library_log("asammdf") as log:
                try:
                    self.mdf = asammdf.MDF(str(path))
                except Exception as e:  # noqa: BLE001 - asammdf raises many kinds
                    reason = _reason(e, path)
                gc.collect()
        finally:
            sys.unraisablehook = previous
        if reason is not None:
            raise RunFileError(f"{path}: not a readable MDF file (truncated or corrupt; "
                               f"{reason})")
        self.warnings += [f"asammdf: {m}" for m in log]
        self.kind = f"MDF {self.mdf.version}"
        masters = self.mdf.masters_db
        self.index = {}
        for name, where in self.mdf.channels_db.items():
            where = [(g, c) for g, c in where if masters.get(g) != c]
            if where:
                self.index[name] = where
        self.names = list(self.index)

    def get(self, name):
        where = self.index[name]
        if len(where) > 1:
            raise RunFileError(f"{self.path}: channel '{name}' appears in {len(where)} "
                               "channel groups of the file (ambiguous)")
        group, index = where[0]
        try:
            with _library_log("asammdf"):
                sig = self.mdf.get(name, group=group, index=index)
        except Exception as e:  # noqa: BLE001
            raise RunFileError(f"{self.path}: channel '{name}' cannot be read (truncated "
                               f"or corrupt; {_reason(e, self.path)})") from None
        values = np.asarray(sig.samples)
        records = getattr(getattr(self.mdf.groups[group], "channel_group", None),
                          "cycles_nr", None)
        if records is not None and values.shape[:1] != (records,):
            raise RunFileError(f"{self.path}: channel '{name}': {values.shape[0]} of "
                               f"{records} records could be read (the file is truncated)")
        bits = getattr(sig, "invalidation_bits", None)
        if bits is not None and np.any(np.asarray(bits)):
            raise RunFileError(f"{self.path}: channel '{name}': {int(np.sum(bits))} samples "
                               "flagged invalid (MDF invalidation bits): cut the record")
        return LoggedChannel(name, np.asarray(sig.timestamps, dtype=float), values,
                             str(sig.unit).strip() or None)

    def key(self, name):
        """The channel a name stands for (hashable)."""
        return tuple(self.index[name])

    def close(self):
        self.mdf.close()


class _Tdms:
    """A TDMS file through npTDMS: channels by name (``GROUP/CHANNEL`` where two groups
    share a name); time from the waveform properties or the group's time channel."""

    def __init__(self, path):
        nptdms = _library("TDMS", path)
        self.path, self.kind = path, "TDMS"
        with _library_log("nptdms") as log:
            try:
                self.file = nptdms.TdmsFile.read(str(path))
            except Exception as e:  # noqa: BLE001 - npTDMS raises many kinds
                raise RunFileError(f"{path}: not a readable TDMS file (truncated or "
                                   f"corrupt; {_reason(e, path)})") from None
        cut = [m for m in log if any(t in m for t in _TRUNCATED)]
        if cut:
            raise RunFileError(f"{path}: the file is truncated (npTDMS: {cut[0][:80]})")
        self.warnings = [f"npTDMS: {m}" for m in log]
        channels = [(g, c) for g in self.file.groups() for c in g.channels()
                    if c.name.lower() not in TIME_NAMES_MAT]
        counts = {}
        for _, c in channels:
            counts[c.name] = counts.get(c.name, 0) + 1
        self.index = {}
        for g, c in channels:
            self.index[c.name if counts[c.name] == 1 else f"{g.name}/{c.name}"] = (g, c)
        self.names = list(self.index)
        for g, c in channels:
            self.index.setdefault(f"{g.name}/{c.name}", (g, c))

    def get(self, name):
        group, ch = self.index[name]
        values = np.asarray(ch[:])
        props = ch.properties
        unit = props.get("unit_string")
        unit = None if unit is None else (str(unit).strip() or None)
        if "wf_increment" in props:
            if not float(props["wf_increment"]) > 0:
                raise RunFileError(f"{self.path}: channel '{name}': wf_increment "
                                   f"{props['wf_increment']} is not a time step > 0")
            time = np.asarray(ch.time_track(), dtype=float)
            try:
                start = int(np.datetime64(props["wf_start_time"], "ns").astype("int64"))
            except (KeyError, TypeError, ValueError):
                start = None
            return LoggedChannel(name, time, values, unit, start)
        clock = [c for c in group.channels() if c.name.lower() in TIME_NAMES_MAT]
        if not clock:
            raise RunFileError(f"{self.path}: channel '{name}': no time base (no "
                               f"wf_increment property and no time channel "
                               f"{'/'.join(TIME_NAMES_MAT)} in group '{group.name}')")
        time = np.asarray(clock[0][:], dtype=float)
        t_unit = str(clock[0].properties.get("unit_string", "s")).strip().lower() or "s"
        if t_unit not in ("s", "ms"):
            raise RunFileError(f"{self.path}: group '{group.name}': time channel "
                               f"'{clock[0].name}' in {t_unit!r} (expected s or ms)")
        time = time * (1e-3 if t_unit == "ms" else 1.0)
        if time.size != values.size:
            raise RunFileError(f"{self.path}: channel '{name}' has {values.size} samples, "
                               f"the time channel of group '{group.name}' {time.size}")
        return LoggedChannel(name, time, values, unit)

    def key(self, name):
        """The channel a name stands for (hashable)."""
        group, ch = self.index[name]
        return group.name, ch.name

    def close(self):
        pass


@contextlib.contextmanager
def _open(path):
    reader = (_Mdf if LOGGER_SUFFIXES[path.suffix.lower()] == "MDF" else _Tdms)(path)
    try:
        yield reader
    finally:
        reader.close()


# -------------------------------------------------------------------- reading
def _selected(f, channel_map, path):
    """Logger name -> MapEntry for the channels to read (map order), checked."""
    if channel_map is None:
        chosen = {n: MapEntry(n) for n in f.names if n in CHANNELS}
        if not chosen:
            raise RunFileError(f"{path}: no logged channel is named like a toolkit channel; "
                               f"give a channel map (--map MAP, docs/measured-data.md "
                               f"section 10). Logged: {_listing(f.names)}")
        return chosen
    chosen = {}
    for name, entry in channel_map.entries.items():
        if name in f.index:
            chosen[name] = entry
        elif not entry.optional:
            close = difflib.get_close_matches(name, f.names, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise RunFileError(f"{path}: the channel map {channel_map} names channel "
                               f"'{name}', which is not in the file{hint}; logged: "
                               f"{_listing(f.names)}")
    if not chosen:
        raise RunFileError(f"{path}: none of the channels of {channel_map} is in the file; "
                           f"logged: {_listing(f.names)}")
    return chosen


def _listing(names, n=8):
    more = f" (and {len(names) - n} more)" if len(names) > n else ""
    return (", ".join(names[:n]) or "none") + more


def _canonical(unit, dim):
    """The accepted spelling (a key of UNITS) of ``unit`` for ``dim``."""
    key = normalise_unit(unit)
    return next(u for u in UNITS[dim] if normalise_unit(u) == key)


def _unit(path, logged, entry, declared, meta_name, warnings):
    """The unit of a mapped channel: the map's, else the file's, else NAME.json's."""
    dim = CHANNELS[entry.channel]
    label = f"channel '{logged.name}'" + \
        (f" ({entry.channel})" if logged.name != entry.channel else "")
    stated = logged.unit
    if stated is not None and entry.unit is None and unit_factor(stated, dim) is None:
        raise RunFileError(f"{path}: {label}: unknown unit {stated[:30]!r} for "
                           f"{quantity(dim)} (accepted: {accepted_units(dim)}); "
                           "apply the calibration, or give the unit in the channel map")
    unit = entry.unit or stated or (declared or {}).get(entry.channel)
    if unit is None:
        raise RunFileError(f"{path}: {label}: no unit in the file; give it in the channel "
                           f"map ({logged.name}: {{channel: {entry.channel}, unit: ...}}) "
                           f"or in {meta_name} 'channels'")
    if entry.unit is not None and stated is not None and \
            unit_factor(stated, dim) != unit_factor(entry.unit, dim):
        warnings.append(f"{label}: the channel map's unit {entry.unit!r} overrides the "
                        f"file's {stated!r}")
    want = (declared or {}).get(entry.channel)
    if want is not None and unit_factor(want, dim) != unit_factor(unit, dim):
        raise RunFileError(f"{path}: {label}: unit {unit!r} contradicts {meta_name} "
                           f"channels.{entry.channel} {want!r}")
    return _canonical(unit, dim)


def _checked(path, logged):
    """The channel's time and float values, refusing what load_run refuses in a CSV."""
    label = f"channel '{logged.name}'"
    values = logged.values
    if values.dtype.kind not in "biuf" or values.dtype.kind == "b" or values.ndim != 1:
        raise RunFileError(f"{path}: {label} is not a numeric channel "
                           f"(dtype {values.dtype}, shape {values.shape})")
    values = values.astype(float)
    time = logged.time
    if time.size != values.size:
        raise RunFileError(f"{path}: {label}: {values.size} samples, {time.size} time stamps")
    if time.size < 2:
        raise RunFileError(f"{path}: {label}: expected at least 2 samples, got {time.size}")
    bad = np.flatnonzero(~np.isfinite(time))
    if bad.size:
        raise RunFileError(f"{path}: {label}: time stamp NaN or inf at sample {bad[0]}")
    bad = np.flatnonzero(~(np.diff(time) > 0))
    if bad.size:
        raise RunFileError(f"{path}: {label}: time is not strictly increasing at sample "
                           f"{bad[0] + 1} ({time[bad[0]]:g} s then {time[bad[0] + 1]:g} s)")
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise RunFileError(f"{path}: {label}: NaN or inf at {time[bad[0]]:g} s")
    return time, values


def read_logger(path, channel_map=None, *, declared=None, meta_name="NAME.json"):
    """Read the mapped channels of a logger file onto one time base.

    Args:
        path: a ``.mf4``, ``.mdf``, ``.dat`` or ``.tdms`` file.
        channel_map: a :class:`~nibble_drake.analysis.gap.io.mapping.ChannelMap`, or None
            (the logged channels named like toolkit channels).
        declared: the run's ``channels`` ({toolkit channel: unit}) from its metadata, or
            None: if given, the mapped channels must be exactly these, and a unit stated
            in the file or the map must agree with it.
        meta_name: the metadata file's name, for messages.

    Returns:
        :class:`LoggerData` (values in their resolved units, time in s).

    Raises:
        RunFileError: naming the file, the channel and what is wrong.
    """
    path = Path(path)
    warnings = []
    with _open(path) as f:
        chosen = _selected(f, channel_map, path)
        raw = {name: f.get(name) for name in chosen}
        used = {f.key(name) for name in chosen}
        unmapped = [n for n in f.names if f.key(n) not in used]
        warnings += f.warnings
        kind = f.kind
    if declared is not None:
        got = [e.channel for e in chosen.values()]
        missing = [ch for ch in declared if ch not in got]
        if missing:
            raise RunFileError(f"{path}: channel '{missing[0]}' declared in {meta_name} is "
                               "not in the file (nor mapped to it by the channel map)")
        extra = [ch for ch in got if ch not in declared]
        if extra:
            raise RunFileError(f"{path}: channel '{extra[0]}' is in the file but not "
                               f"declared in {meta_name} 'channels'")
    starts = [c.start_ns for c in raw.values()]
    first = None if None in starts else min(starts)  # TDMS groups with absolute starts
    series, units = {}, {}
    for name, entry in chosen.items():
        units[entry.channel] = unit = _unit(path, raw[name], entry, declared, meta_name,
                                            warnings)
        time, values = _checked(path, raw[name])
        if first is not None and raw[name].start_ns != first:
            time = time + (raw[name].start_ns - first) * 1e-9
        values = values * entry.sign
        if CHANNELS[entry.channel] == "angle":  # unwrap in the file's unit: 1 rev
            values = np.unwrap(values, period=2 * math.pi / unit_factor(unit, "angle"))
        series[entry.channel] = (name, time, values)
    base, columns, resampled, reference = resample(series, path)
    rates = {ch: float((t.size - 1) / (t[-1] - t[0])) for ch, (_, t, _) in series.items()}
    for ch, r in rates.items():
        if r < MIN_RATE_HZ:
            warnings.append(f"channel '{series[ch][0]}' ({ch}) is logged at {r:.3g} Hz, below "
                            f"the {MIN_RATE_HZ:g} Hz the nibble-band comparison needs")
    info = {"file": str(path), "format": kind,
            "map": None if channel_map is None else str(channel_map),
            "channels": {ch: name for ch, (name, _, _) in series.items()},
            "rates_hz": rates, "time_base": series[reference][0], "resampled": resampled,
            "unmapped": unmapped}
    rate = (base.size - 1) / (base[-1] - base[0])
    return LoggerData(time=base, columns=columns, units=units, rate_hz=float(rate),
                      info=info, warnings=warnings)


def resample(series, path="the file"):
    """Put channels on the time base of the fastest one (module docstring: PCHIP).

    Args:
        series: {channel: (logger name, time s, values)}, each time strictly increasing.

    Returns:
        (time base s, {channel: values on it}, [channels that were interpolated], the
        channel whose time base it is).
    """
    from scipy.interpolate import PchipInterpolator

    rates = {ch: (t.size - 1) / (t[-1] - t[0]) for ch, (_, t, _) in series.items()}
    fastest = max(rates.values())
    reference = next(ch for ch in series if rates[ch] == fastest)
    t0 = max(t[0] for _, t, _ in series.values())
    t1 = min(t[-1] for _, t, _ in series.values())
    ref_time = series[reference][1]
    keep = (ref_time >= t0) & (ref_time <= t1)
    base = ref_time[keep]
    if base.size < 2:
        raise RunFileError(f"{path}: the mapped channels' time spans do not overlap "
                           f"(the common span is {max(t1 - t0, 0.0):g} s)")
    columns, resampled = {}, []
    for ch, (_, time, values) in series.items():
        i0 = int(np.searchsorted(time, base[0]))
        if time[i0:i0 + base.size].shape == base.shape and \
                np.array_equal(time[i0:i0 + base.size], base):
            columns[ch] = values[i0:i0 + base.size]  # samples on the time base: copied
            continue
        columns[ch] = PchipInterpolator(time, values, extrapolate=False)(base)
        resampled.append(ch)
    return base, columns, resampled, reference
