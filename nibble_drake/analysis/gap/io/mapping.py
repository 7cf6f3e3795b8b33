"""The channel map ``nibble-map/1``: a logger's channel names -> the toolkit's channels.

A campaign's logger names its channels its own way (``TieRod_L_Force``, ``SW_Acc``); a
small YAML file, one per campaign, says which toolkit channel
(:data:`~nibble_drake.analysis.gap.io.channels.CHANNELS`) each logged channel is, and
optionally the unit its values are in (overriding the unit the file states) and a sign
(``-1``: a gauge wired the other way round)::

    format: nibble-map/1
    channels:
      SW_Acc: sw_angular_acceleration                 # logger name: toolkit channel
      TieRod_L_Force: {channel: tie_rod_force_left, unit: N, sign: -1}
      WheelAngle_L: wheel_angle_left

docs/measured-data.md section 10 is the specification. The map is read with PyYAML's
``safe_load`` (as the vehicle files are, :mod:`nibble_drake.vehicle`), with duplicate keys
refused; every problem raises :class:`~nibble_drake.errors.InputError` naming the map
file and the key.
"""

import dataclasses as dc
from pathlib import Path

import yaml

from nibble_drake.analysis.gap.io.channels import (
    CHANNELS,
    accepted_units,
    unit_factor,
    unknown_channel,
)
from nibble_drake.errors import InputError

__all__ = ["MAP_FORMAT", "ChannelMap", "MapEntry", "load_map", "map_text", "parse_map",
           "quantity"]

MAP_FORMAT = "nibble-map/1"
"""The format identifier of a channel map (YAML key ``format``)."""

_TOP_KEYS = ("format", "channels", "notes")
_ENTRY_KEYS = ("channel", "unit", "sign", "optional")


@dc.dataclass(frozen=True)
class MapEntry:
    """What one logged channel is: the toolkit channel, its unit, its sign.

    ``unit`` (None: the unit the logger file states) overrides the file's unit; ``sign``
    (+1 or -1) multiplies the logged values; ``optional`` lets a run's file lack the
    channel (a channel only some runs of the campaign log, e.g. the shaker load cell).
    """

    channel: str  # a key of CHANNELS
    unit: str | None = None  # an accepted spelling for the channel's quantity, or None
    sign: float = 1.0  # +1 or -1
    optional: bool = False


@dc.dataclass
class ChannelMap:
    """A campaign's channel map: ``entries`` maps logger names to :class:`MapEntry`."""

    entries: dict  # logger name -> MapEntry, in the map's order
    source: Path | None = None  # the YAML file it was read from
    notes: str | None = None

    def __str__(self):
        return str(self.source) if self.source is not None else "the channel map"


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing a key written twice in one mapping."""


def _construct_mapping(loader, node, deep=False):
    loader.flatten_mapping(node)  # YAML merge keys (<<), as the safe loader does
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            duplicate = key in seen
            seen.add(key)
        except TypeError:  # an unhashable key: the safe loader reports it
            continue
        if duplicate:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 _construct_mapping)


def quantity(dim):
    """'an angular acceleration', 'a force': a dimension of UNITS for messages."""
    text = dim.replace("_", " ")
    return f"{'an' if text[0] in 'aeiou' else 'a'} {text}"


def load_map(path, *, option="--map"):
    """Read and check a channel map file (YAML, ``format: nibble-map/1``).

    Raises:
        InputError: ``--map PATH: ...`` naming the file, the key and what was expected.
    """
    p = Path(path)
    where = f"{option} {p}" if option else str(p)
    if p.is_dir():
        raise InputError(f"{where}: is a directory (expected a {MAP_FORMAT} YAML file)")
    try:
        text = p.read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        raise InputError(f"{where}: no such file") from None
    except OSError as e:
        raise InputError(f"{where}: cannot read ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise InputError(f"{where}: not UTF-8 text (expected a {MAP_FORMAT} YAML file)") \
            from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or ""
        problem = f" ({problem})" if problem else ""
        raise InputError(f"{where}: not valid YAML{at}{problem}") from None
    return parse_map(data, where, source=p)


def _known_keys(mapping, allowed, where):
    """InputError naming the first key of ``mapping`` not in ``allowed``."""
    for key in mapping:
        if key not in allowed:
            raise InputError(f"{where}: unknown key {str(key)[:40]!r} (expected "
                             f"{', '.join(allowed)})")


def parse_map(data, where="the channel map", *, source=None):
    """A :class:`ChannelMap` from the parsed YAML document ``data`` (checked)."""
    if not isinstance(data, dict):
        raise InputError(f"{where}: expected a mapping with keys format and channels, got "
                         f"{'an empty file' if data is None else type(data).__name__}")
    _known_keys(data, _TOP_KEYS, where)
    fmt = data.get("format")
    if fmt is None:
        raise InputError(f"{where}: missing key 'format' (expected {MAP_FORMAT})")
    if not isinstance(fmt, str) or fmt.strip() != MAP_FORMAT:
        raise InputError(f"{where}: format: expected {MAP_FORMAT}, got {str(fmt)[:40]!r}")
    channels = data.get("channels")
    if not isinstance(channels, dict) or not channels:
        raise InputError(f"{where}: channels: expected a mapping of logger channel names to "
                         "toolkit channels (at least one)")
    entries, owner = {}, {}
    for name, value in channels.items():
        if not isinstance(name, str) or not name.strip():
            raise InputError(f"{where}: channels: a logger channel name must be a "
                             f"non-empty string, got {name!r}")
        entry = _entry(value, f"{where}: channels.{name}")
        if entry.channel in owner:
            raise InputError(f"{where}: channels.{name}: toolkit channel {entry.channel!r} "
                             f"is already mapped from {owner[entry.channel]!r}")
        owner[entry.channel] = name
        entries[name] = entry
    notes = data.get("notes")
    return ChannelMap(entries=entries, source=source,
                      notes=None if notes is None else str(notes))


def _entry(value, where):
    """One map entry: a toolkit channel name, or ``{channel, unit, sign, optional}``."""
    if isinstance(value, str):
        value = {"channel": value}
    if not isinstance(value, dict):
        raise InputError(f"{where}: expected a toolkit channel name or {{channel, unit, "
                         f"sign}}, got {type(value).__name__}")
    _known_keys(value, _ENTRY_KEYS, where)
    channel = value.get("channel")
    if not isinstance(channel, str):
        raise InputError(f"{where}: missing key 'channel' (the toolkit channel)")
    channel = channel.strip()
    if channel not in CHANNELS:
        raise InputError(f"{where}: {unknown_channel(channel)}")
    dim = CHANNELS[channel]
    unit = value.get("unit")
    if unit is not None:
        if not isinstance(unit, str) or unit_factor(unit, dim) is None:
            raise InputError(f"{where}.unit: unknown unit {str(unit)[:30]!r} for "
                             f"{quantity(dim)} (accepted: {accepted_units(dim)})")
    sign = value.get("sign", 1)
    if isinstance(sign, bool) or not isinstance(sign, int | float) or sign not in (1, -1):
        raise InputError(f"{where}.sign: expected 1 or -1, got {str(sign)[:30]!r}")
    optional = value.get("optional", False)
    if not isinstance(optional, bool):
        raise InputError(f"{where}.optional: expected true or false, got "
                         f"{str(optional)[:30]!r}")
    return MapEntry(channel=channel, unit=unit, sign=float(sign), optional=optional)


def map_text(channel_map):
    """The YAML text of a channel map (the short form where unit and sign are plain)."""
    channels = {}
    for name, e in channel_map.entries.items():
        if e.unit is None and e.sign == 1.0 and not e.optional:
            channels[name] = e.channel
            continue
        item = {"channel": e.channel}
        if e.unit is not None:
            item["unit"] = e.unit
        if e.sign != 1.0:
            item["sign"] = int(e.sign)
        if e.optional:
            item["optional"] = True
        channels[name] = item
    doc = {"format": MAP_FORMAT, "channels": channels}
    if channel_map.notes is not None:
        doc["notes"] = channel_map.notes
    return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, default_flow_style=None)
