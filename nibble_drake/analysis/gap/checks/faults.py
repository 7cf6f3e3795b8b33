"""Measurement faults in the synthesis: the data mistakes of real test campaigns (issue 28).

A fault acts on the LOGGED channels of synthetic runs: on the ``Run.channels`` arrays (SI)
as :func:`~nibble_drake.analysis.gap.checks.synth.synth_runs` makes them, after the sensor
model and the noise, before :func:`~nibble_drake.analysis.gap.checks.synth.write_synth`
writes them in their declared units (which a fault never changes). So a run file read
back shows each fault the way the real mistake shows in a campaign's files.

The ``--fault`` grammar (:data:`FAULT_SPEC_HELP`, docs/gap.md "Measurement faults in the
synthesis"): ``KIND[:ARG][,KIND[:ARG]...]``, applied in the order given:

* ``polarity[:CHANNEL]``: a strain gauge wired the other way round (:class:`Polarity`);
* ``unit[:CHANNEL[=CONFUSION]]``: a channel exported in one unit, labelled another
  (:class:`UnitConfusion`, :data:`CONFUSIONS`);
* ``swap[:A+B]``: two channels swapped in the channel map (:class:`Swap`);
* ``delay[:SECONDS]``, ``delay:CHANNEL[=SECONDS]``: a DAQ delay (:class:`Delay`);
* ``dropout[:CHANNEL]``: a loose connector (:class:`Dropout`);
* ``clipping[:CHANNEL]``: the input range set too small (:class:`Clipping`).

:func:`apply_faults` returns the faulty runs (copies; the inputs are not changed) and one
truth record per fault: ``{"fault", "channel" or "channels", "runs", ...}``.
"""

import dataclasses as dc

import numpy as np

from nibble_drake.analysis.gap.io.channels import CHANNELS, SI_UNITS, UNITS, unknown_channel
from nibble_drake.errors import InputError

__all__ = ["CONFUSIONS", "DEFAULT_CONFUSION", "DEFAULT_DELAY_S", "FAULTS", "FAULT_SPEC_HELP",
           "REFERENCE_CHANNELS", "Clipping", "Delay", "Dropout", "Polarity", "Swap",
           "UnitConfusion", "apply_faults", "parse_faults"]

REFERENCE_CHANNELS = ("wheel_angle_left", "wheel_angle_right", "shaker_force")
"""The phase references (wheel angles, shaker load cell): a delay of every channel leaves
them alone (they come on their own path: encoder, shaker controller; a delay of all
channels and the references alike would shift nothing the diagnosis sees)."""

DEFAULT_DELAY_S = 0.008
"""``delay`` without seconds: 8 ms."""

CONFUSIONS = {
    "lbf/N": {"force": ("lbf", "N")},
    "kN/N": {"force": ("kN", "N")},
    "deg/rad": {"angular_acceleration": ("deg/s^2", "rad/s^2"),
                "angular_rate": ("deg/s", "rad/s"), "angle": ("deg", "rad")},
    "g/(m/s^2)": {"acceleration": ("g", "m/s^2")},
    "mm/m": {"acceleration": ("mm/s^2", "m/s^2")},
}
"""Confusion ``EXPORTED/LABELLED`` -> {channel kind: (exported unit, labelled unit)}: the
logged number is the number in the exported unit while the file says the labelled one."""

DEFAULT_CONFUSION = {"force": "lbf/N", "angular_acceleration": "deg/rad",
                     "angular_rate": "deg/rad", "angle": "deg/rad",
                     "acceleration": "g/(m/s^2)"}
"""The confusion of ``unit:CHANNEL`` by the channel's kind."""

FAULT_SPEC_HELP = (
    "measurement faults on the logged channels, KIND[:ARG] items joined by commas: "
    "polarity[:CHANNEL] (a gauge wired the other way: x -1; default tie_rod_force_right), "
    "unit[:CHANNEL[=CONFUSION]] (exported in one unit, labelled another; CONFUSION lbf/N or "
    "kN/N for forces, deg/rad for angles, rates and angular accelerations, g/(m/s^2) or mm/m "
    "for accelerations; default per kind lbf/N, deg/rad, g/(m/s^2); without CHANNEL both "
    "tie-rod forces in lbf labelled N), swap[:A+B] (two channels of one kind swapped; "
    "default the two tie-rod forces), delay[:SECONDS] or delay:CHANNEL[=SECONDS] (a DAQ "
    "delay, default 0.008 s, on every channel but the wheel angles and the shaker force, or "
    "on one), dropout[:CHANNEL] (a loose connector: 0.3 s of zeros at a seeded place on 2 "
    "seeded runs; default tie_rod_force_left), clipping[:CHANNEL] (range too small: clipped "
    "at 0.6 x its peak on the runs at or above the median speed; default "
    "sw_angular_acceleration); e.g. polarity,delay:0.01")
"""The ``--fault`` grammar (docs/gap.md "Measurement faults in the synthesis")."""


def _bad(item, expected):
    return InputError(f"--fault: expected {expected}, got {item!r}")


def _kind(channel):
    """'a force', 'an acceleration', ...: the kind of a channel, for messages."""
    kind = CHANNELS[channel].replace("_", " ")
    return f"{'an' if kind[0] in 'aeiou' else 'a'} {kind}"


def _channel(name, item):
    """A known channel name, else InputError naming --fault, the item and the channel."""
    if name not in CHANNELS:
        raise InputError(f"--fault: expected a known channel name, got {item!r}: "
                         f"{unknown_channel(name)}")
    return name


def _seconds(text, item):
    try:
        x = float(text)
    except ValueError:
        x = float("nan")
    if not 0.0 < x <= 0.5:  # nan fails too
        raise _bad(item, "delay SECONDS > 0 and <= 0.5 (delay:0.008)")
    return x


def _copy(run):
    """A run whose channel and unit dicts are its own (the arrays are replaced, never
    written into, so they may be shared)."""
    return dc.replace(run, channels=dict(run.channels), units=dict(run.units))


def _having(runs, channel, item):
    """The runs that log ``channel``; InputError when none does."""
    have = [r for r in runs if channel in r.channels]
    if not have:
        logged = sorted({c for r in runs for c in r.channels})
        raise InputError(f"--fault: {item}: no run logs {channel!r} (the runs log "
                         f"{', '.join(logged)})")
    return have


@dc.dataclass(frozen=True)
class Polarity:
    """A strain gauge (or any sensor) wired the other way round: the channel x -1."""

    channel: str = "tie_rod_force_right"
    item: str = "polarity"

    def apply(self, runs, rng):
        """Negate the channel on every run that logs it; the truth record."""
        hit = _having(runs, self.channel, self.item)
        for r in hit:
            r.channels[self.channel] = -r.channels[self.channel]
        return {"fault": "polarity", "channel": self.channel, "runs": [r.name for r in hit]}


@dc.dataclass(frozen=True)
class UnitConfusion:
    """A channel exported in one unit but labelled another, e.g. a tie-rod force exported
    in lbf whose file says N: the logged number is the lbf number, so the value read is
    ``factor`` = 1/4.448 x the true one. ``confusion`` names it (:data:`CONFUSIONS`)."""

    channels: tuple = ("tie_rod_force_left", "tie_rod_force_right")
    confusion: str = "lbf/N"
    item: str = "unit"

    @property
    def factor(self):
        """Read value / true value: the labelled unit's SI factor over the exported one's."""
        dim = CHANNELS[self.channels[0]]
        exported, labelled = CONFUSIONS[self.confusion][dim]
        return UNITS[dim][labelled] / UNITS[dim][exported]

    def apply(self, runs, rng):
        """Scale the channels by :attr:`factor` on every run that logs them."""
        f = self.factor
        hit = []
        for c in self.channels:
            for r in _having(runs, c, self.item):
                r.channels[c] = r.channels[c] * f
                hit.append(r.name)
        where = {"channel": self.channels[0]} if len(self.channels) == 1 else \
            {"channels": list(self.channels)}
        return {"fault": "unit", **where, "runs": list(dict.fromkeys(hit)), "factor": f,
                "confusion": self.confusion}


@dc.dataclass(frozen=True)
class Swap:
    """Two channels swapped in the channel map (e.g. the left and right tie-rod gauges):
    each column holds the other's signal, in its own declared unit."""

    channels: tuple = ("tie_rod_force_left", "tie_rod_force_right")
    item: str = "swap"

    def apply(self, runs, rng):
        """Exchange the two arrays on every run that logs both."""
        a, b = self.channels
        for c in (a, b):
            _having(runs, c, self.item)
        hit = [r for r in runs if a in r.channels and b in r.channels]
        if not hit:
            raise InputError(f"--fault: {self.item}: no run logs both {a!r} and {b!r}")
        for r in hit:
            r.channels[a], r.channels[b] = r.channels[b], r.channels[a]
        return {"fault": "swap", "channels": [a, b], "runs": [r.name for r in hit]}


@dc.dataclass(frozen=True)
class Delay:
    """A DAQ time delay ``delay_s`` (e.g. 8 ms) on every channel but the phase references
    (:data:`REFERENCE_CHANNELS`), or on one channel: ``y(t) -> y(t - delay_s)``.

    Done by linear interpolation at ``t - delay_s`` (exact for a whole number of samples:
    8 ms at 1 kHz is 8 samples; a fraction of a sample attenuates order 1 by < 1e-3). The
    first ``delay_s`` of the record holds the first sample (the DAQ has nothing before the
    delayed signal arrives; holding it adds no step and no wrapped-round end, as np.roll
    would)."""

    delay_s: float = DEFAULT_DELAY_S
    channel: str | None = None  # None: every channel but the references
    item: str = "delay"

    def apply(self, runs, rng):
        """Shift the channel(s) of every run; the truth record."""
        if self.channel is not None:
            hit = _having(runs, self.channel, self.item)
        else:
            hit = runs
        names = []
        for r in hit:
            t = np.asarray(r.time, dtype=float)
            chans = [self.channel] if self.channel is not None else \
                [c for c in r.channels if c not in REFERENCE_CHANNELS]
            for c in chans:
                r.channels[c] = np.interp(t - self.delay_s, t, r.channels[c])
            names += chans
        where = {"channel": self.channel} if self.channel is not None else \
            {"channels": list(dict.fromkeys(names))}
        return {"fault": "delay", **where, "runs": [r.name for r in hit],
                "delay_s": self.delay_s}


@dc.dataclass(frozen=True)
class Dropout:
    """A loose connector: the channel reads zero for ``span_s`` (0.3 s) at a seeded random
    place, on ``n_runs`` (2) seeded random runs of those that log it."""

    channel: str = "tie_rod_force_left"
    span_s: float = 0.3
    n_runs: int = 2
    item: str = "dropout"

    def apply(self, runs, rng):
        """Zero the stretches; the record holds the runs and each stretch's start (s)."""
        have = _having(runs, self.channel, self.item)
        pick = sorted(rng.choice(len(have), size=min(self.n_runs, len(have)), replace=False))
        starts = {}
        for i in pick:
            r = have[int(i)]
            y = np.array(r.channels[self.channel], dtype=float)
            n = min(y.size, int(round(self.span_s * r.sample_rate_hz)))
            i0 = int(rng.integers(0, y.size - n + 1))
            y[i0:i0 + n] = 0.0
            r.channels[self.channel] = y
            starts[r.name] = float(r.time[i0] - r.time[0])
        return {"fault": "dropout", "channel": self.channel, "runs": list(starts),
                "span_s": self.span_s, "start_s": starts}


@dc.dataclass(frozen=True)
class Clipping:
    """The input range set too small: the channel clipped at +-``fraction`` (0.6) of its
    peak |value| on the faster runs (at or above the median speed of the runs that log it
    and have a speed; runs without a speed are left alone unless no run has one: then
    every run). Each run is clipped at its own level (the record's ``levels``, SI)."""

    channel: str = "sw_angular_acceleration"
    fraction: float = 0.6
    item: str = "clipping"

    def apply(self, runs, rng):
        """Clip the channel on the faster runs; the record holds each run's level."""
        have = _having(runs, self.channel, self.item)
        speeds = [r.speed_mph for r in have if r.speed_mph is not None]
        if speeds:
            median = float(np.median(speeds))
            have = [r for r in have if r.speed_mph is not None and r.speed_mph >= median]
        levels = {}
        for r in have:
            y = np.asarray(r.channels[self.channel], dtype=float)
            level = self.fraction * float(np.max(np.abs(y)))
            r.channels[self.channel] = np.clip(y, -level, level)
            levels[r.name] = level
        return {"fault": "clipping", "channel": self.channel, "runs": list(levels),
                "fraction": self.fraction, "levels": levels,
                "unit": SI_UNITS[CHANNELS[self.channel]]}


def _unit(arg, item):
    """``unit[:CHANNEL[=CONFUSION]]`` -> :class:`UnitConfusion`."""
    if arg is None:
        return UnitConfusion(item=item)
    name, sep, confusion = arg.partition("=")
    channel = _channel(name.strip(), item)
    dim = CHANNELS[channel]
    confusion = confusion.strip() if sep else DEFAULT_CONFUSION.get(dim)
    if confusion not in CONFUSIONS:
        raise _bad(item, f"unit:CHANNEL=CONFUSION with CONFUSION one of "
                         f"{', '.join(CONFUSIONS)}")
    if dim not in CONFUSIONS[confusion]:
        fits = ", ".join(k for k, v in CONFUSIONS.items() if dim in v)
        raise _bad(item, f"a confusion of {_kind(channel)} channel for {channel} ({fits})")
    return UnitConfusion((channel,), confusion, item)


def _swap(arg, item):
    """``swap[:A+B]`` -> :class:`Swap` (two different channels of one kind)."""
    if arg is None:
        return Swap(item=item)
    parts = [p.strip() for p in arg.split("+")]
    if len(parts) != 2 or parts[0] == parts[1]:
        raise _bad(item, "swap:CHANNEL_A+CHANNEL_B (two different channels)")
    a, b = (_channel(p, item) for p in parts)
    if CHANNELS[a] != CHANNELS[b]:
        raise _bad(item, f"two channels of one kind ({a} is {_kind(a)}, {b} {_kind(b)})")
    return Swap((a, b), item)


def _delay(arg, item):
    """``delay[:SECONDS]``, ``delay:CHANNEL[=SECONDS]`` -> :class:`Delay`."""
    if arg is None:
        return Delay(item=item)
    name, sep, seconds = arg.partition("=")
    name = name.strip()
    if not sep and name not in CHANNELS:
        try:
            float(name)
        except ValueError:
            raise InputError(f"--fault: expected delay:SECONDS or delay:CHANNEL[=SECONDS], "
                             f"got {item!r}: {unknown_channel(name)}") from None
        return Delay(_seconds(name, item), None, item)
    channel = _channel(name, item)
    return Delay(_seconds(seconds, item) if sep else DEFAULT_DELAY_S, channel, item)


FAULTS = {
    "polarity": lambda arg, item: Polarity(item=item) if arg is None
    else Polarity(_channel(arg, item), item),
    "unit": _unit,
    "swap": _swap,
    "delay": _delay,
    "dropout": lambda arg, item: Dropout(item=item) if arg is None
    else Dropout(_channel(arg, item), item=item),
    "clipping": lambda arg, item: Clipping(item=item) if arg is None
    else Clipping(_channel(arg, item), item=item),
}
"""Fault kind -> its parser ``(ARG or None, item text) -> fault``."""


def parse_faults(spec):
    """``--fault`` -> list of faults (grammar: :data:`FAULT_SPEC_HELP`); InputError naming
    ``--fault``, the bad item and what was expected."""
    text = "" if spec is None else str(spec).strip()
    expected = (f"KIND[:ARG] items joined by commas, KIND one of {', '.join(FAULTS)} "
                "(e.g. polarity:tie_rod_force_right,delay:0.008)")
    if not text:
        raise _bad(text, expected)
    out = []
    for item in text.split(","):
        item = item.strip()
        kind, sep, arg = item.partition(":")
        kind = kind.strip().lower()
        if kind not in FAULTS:
            raise _bad(item, expected)
        arg = arg.strip()
        if sep and not arg:
            raise _bad(item, f"an argument after ':' in {kind}:ARG (or {kind} alone)")
        out.append(FAULTS[kind](arg or None, item))
    return out


def apply_faults(runs, spec, rng):
    """Apply the faults of ``spec`` (a ``--fault`` string or a list of faults) in order.

    Args:
        runs: the synthetic runs (channels SI, after the sensor model and the noise).
        spec: ``KIND[:ARG][,KIND[:ARG]...]`` (:data:`FAULT_SPEC_HELP`) or parsed faults.
        rng: the generator of the faults' random draws (dropout's runs and places).

    Returns:
        (faulty copies of the runs, list of truth records, one per fault).
    """
    faults = parse_faults(spec) if isinstance(spec, str) else list(spec)
    out = [_copy(r) for r in runs]
    return out, [f.apply(out, rng) for f in faults]
