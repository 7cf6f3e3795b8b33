"""Measurement faults: channels that are the model's but for a mistake of the campaign.

Before any effect is fitted, every usable channel's nominal log ratio
``e1 = log(measured / model)`` at the first wheel order (per run; its real part the log
amplitude ratio, its imaginary part the phase in rad, :func:`~.locate.log_ratios`) is
compared with the signature of each fault a test engineer meets first:

* ``polarity``: a gauge wired the other way round: ``e1 = +-i pi`` (180 deg off the
  model, amplitude ratio 1);
* ``unit``: a channel exported in one unit and labelled another: ``e1 = ln r`` with ``r`` a
  known confusion of the channel's dimension (:data:`CONFUSIONS`: lbf/N, kN/N, deg/rad,
  g/(m/s^2), mm/m, either way round: :func:`confusions`), phase 0;
* ``swap``: two channels of one dimension exchanged in the channel map: each matches the
  other's prediction;
* ``delay``: a DAQ time delay ``tau`` on every channel: ``e1 = -i 2 pi f tau`` (phase
  linear in the wheel frequency ``f``, amplitude ratio 1).

A fault is named only when it beats the physics clearly (the rule, docs/gap.md
"Measurement faults"): its signature holds within :data:`AMPLITUDE_TOL` (log amplitude)
and :data:`PHASE_TOL` (rad) on at least :data:`MIN_FRACTION` of the channel's runs (and on
:data:`MIN_RUNS` runs at least), measured relative to each run's other channels (their
median log ratio: a physical effect acting beside the fault moves the run's channels
together, the fault one channel alone); correcting it takes at least :data:`MIN_SHRINK` of the
gap it is judged on (the channel's, the pair's, or for a delay every channel's order-1
gap) away; and the gap before was above the gap floor. No library effect moves one
channel by exactly 180 deg at every speed, scales it by a factor of 4 or more, exchanges
two channels, or shifts every channel's phase in proportion to frequency with no
amplitude change; a physical cause that came close on most runs would still fail the
fraction or the shrink. Polarity, unit and swap are found greedily (the one that takes
most of its gap away first, at most :data:`MAX_FAULTS`), each correction applied before
the next is sought, and the diagnosis then runs on the corrected features
(:func:`corrected`). A delay is the exception: a sensor low-pass far above the band lags
the phase as a delay does (``sensor_filter``), so it is never corrected and named only
where the diagnosis finds no effect (:func:`find_delay`).
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake.analysis.gap.fit.locate import GAP_FLOOR, log_ratios
from nibble_drake.analysis.gap.io.channels import CHANNELS, UNITS

__all__ = ["AMPLITUDE_TOL", "CONFUSIONS", "MAX_FAULTS", "confusions", "MIN_FRACTION", "MIN_RUNS",
           "MIN_SHRINK", "PHASE_TOL", "SET_ASIDE", "Fault", "corrected", "fault_text",
           "find_delay", "find_faults", "set_aside"]

AMPLITUDE_TOL = 0.25
"""Largest |log amplitude ratio| (28 %) off a fault's signature on a run that still shows it,
measured relative to the run's other channels (see the module text): far inside the
distance of every signature from 1 (ln 4 = 1.39 for a unit, the phase for the others),
wide enough for a physical effect acting beside the fault."""
PHASE_TOL = 0.5
"""Largest phase (rad, 29 deg) off a fault's signature on a run that still shows it (relative
to the run's other channels)."""
MIN_FRACTION = 0.8
"""Smallest fraction of a channel's usable runs that must show the signature."""
MIN_RUNS = 3
"""Fewest runs showing the signature for a fault to be named."""
MIN_SHRINK = 0.75
"""Smallest fraction of the gap a correction must take away (rms over runs)."""
MAX_FAULTS = 4
"""Most faults named in one data set."""
MIN_DELAY_S = 0.001
"""Smallest DAQ delay named (s)."""
SET_ASIDE = ("dropout", "clipping")
"""The data-quality kinds (io/quality.py) whose channel is set aside on the runs that show
them (:func:`set_aside`): their order phasors are biased (a clipped sine's fundamental is
low, a stretch of zeros takes its share of the amplitude away)."""

CONFUSIONS = {
    "force": (("lbf", "N"), ("kN", "N")),
    "angular_acceleration": (("deg/s^2", "rad/s^2"),),
    "angular_rate": (("deg/s", "rad/s"),),
    "acceleration": (("g", "m/s^2"), ("mm/s^2", "m/s^2")),
}
"""Per dimension: the unit confusions checked, each ``(unit written, unit labelled)`` and
the reverse. Numbers written in unit X and labelled L are read as ``f_L / f_X`` times the
true value (``f``: the unit's factor to SI, io/channels.UNITS): lbf labelled N 1/4.448,
deg/s^2 labelled rad/s^2 57.30, g labelled m/s^2 1/9.807, kN labelled N 1/1000, mm/s^2
labelled m/s^2 1000; every ratio is 4 or more from 1."""


def confusions(dimension):
    """``[(name, ratio)]`` of a dimension's unit confusions, both ways round: ``name`` as
    ``"lbf labelled N"``, ``ratio`` what the data read over the true value."""
    f = UNITS.get(dimension, {})
    out = []
    for x, lab in CONFUSIONS.get(dimension, ()):
        out += [(f"{x} labelled {lab}", f[lab] / f[x]), (f"{lab} labelled {x}", f[x] / f[lab])]
    return out


@dc.dataclass
class Fault:
    """One named measurement fault: ``fault`` (polarity, unit, swap, delay), ``channels``
    (one, two for a swap, every used channel for a delay), the runs that show it, the
    ``factor`` applied to the measured phasors to correct it (complex; a delay's is per
    order and frequency: ``delay_s``), the evidence in words and its numbers."""

    fault: str
    channels: list
    runs: list
    evidence: str
    factor: complex = 1.0
    confusion: str = None
    delay_s: float = None
    numbers: dict = dc.field(default_factory=dict)

    def to_dict(self):
        out = {"channel": "+".join(self.channels), "fault": self.fault, "runs": self.runs,
               "evidence": self.evidence, "correction": self.correction(), **self.numbers}
        if self.fault == "swap":
            out["channels"] = list(self.channels)
        if self.fault == "unit":
            out.update(factor=round(1.0 / abs(self.factor), 6), confusion=self.confusion)
        if self.fault == "delay":
            out["delay_s"] = round(self.delay_s, 6)
        return out

    def correction(self):
        if self.fault in SET_ASIDE:
            return f"set aside on {len(self.runs)} run{'s' * (len(self.runs) != 1)}"
        return {"polarity": "sign reversed", "unit": f"multiplied by {1 / abs(self.factor):.4g}",
                "swap": "channels exchanged",
                "delay": "none: named where no effect explains the gap"}[self.fault]


def _rms(values):
    return math.sqrt(float(np.mean(np.abs(np.asarray(values)) ** 2))) if len(values) else 0.0


def _rows(ratios, channel):
    """``[(run index, e1)]`` of a channel's usable runs."""
    return [(i, r[channel][0]) for i, r in enumerate(ratios) if channel in r]


def _reference(ratio, exclude):
    """A run's common log ratio: the median (real and imaginary parts apart) of its other
    channels' ``e1``; 0 with fewer than two of them. A physical effect moves a run's
    channels together; a fault moves the faulted channel alone."""
    others = [v[0] for c, v in ratio.items() if c not in exclude]
    if len(others) < 2:
        return 0j
    return complex(np.median([e.real for e in others]), np.median([e.imag for e in others]))


def _relative(ratios, rows, exclude):
    """``[(run index, e1 - the run's reference)]``."""
    return [(i, e - _reference(ratios[i], exclude)) for i, e in rows]


def _polarity(features, ratios, channel):
    rows = _rows(ratios, channel)
    rel = _relative(ratios, rows, {channel})
    shows = [(i, e) for i, e in rel if abs(e.real) < AMPLITUDE_TOL
             and abs(abs(e.imag) - math.pi) < PHASE_TOL]
    if not _enough(shows, rows):
        return None
    fixed = [e - 1j * math.pi * np.sign(e.imag) for _, e in rows]
    shown = {i for i, _ in shows}
    off = np.degrees([abs(e.imag) for i, e in rows if i in shown])
    ratio = float(np.exp(np.median([e.real for i, e in rows if i in shown])))
    evidence = (f"{np.mean(off):.0f} +- {np.std(off):.0f} deg off the model on {len(shows)} "
                f"of {len(rows)} runs, amplitude ratio {ratio:.2f}")
    return _judged(Fault("polarity", [channel], _names(features, shows), evidence, -1.0,
                         numbers={"phase_off_deg": round(float(np.mean(off)), 2),
                                  "amplitude_ratio": round(ratio, 4)}),
                   [e for _, e in rows], fixed)


def _unit(features, ratios, channel):
    rows = _rows(ratios, channel)
    best = None
    rel = _relative(ratios, rows, {channel})
    for how, r in confusions(CHANNELS.get(channel)):
        shows = [(i, e) for i, e in rel if abs(e.real - math.log(r)) < AMPLITUDE_TOL
                 and abs(e.imag) < PHASE_TOL]
        if not _enough(shows, rows):
            continue
        shown = {i for i, _ in shows}
        ratio = float(np.exp(np.median([e.real for i, e in rows if i in shown])))
        evidence = (f"amplitude {ratio:.4g} x the model on {len(shows)} of {len(rows)} "
                    f"runs, in phase: {how} ({r:.4g})")
        cand = _judged(Fault("unit", [channel], _names(features, shows), evidence, r,
                             confusion=how, numbers={"amplitude_ratio": round(ratio, 5)}),
                       [e for _, e in rows], [e - math.log(r) for _, e in rows])
        if cand is not None and (best is None or cand[1] > best[1]):
            best = cand
    return best


def _swap(features, ratios, predictions, a, b):
    pairs = []
    for i, f in enumerate(features):
        if a in ratios[i] and b in ratios[i]:
            ma, mb = f.phasors[a][1], f.phasors[b][1]
            sa, sb = predictions[i][a][1], predictions[i][b][1]
            if min(abs(sa), abs(sb)) > 0:
                ref = _reference(ratios[i], {a, b})
                pairs.append((i, (ratios[i][a][0], ratios[i][b][0]),
                              (complex(np.log(ma / sb)) - ref, complex(np.log(mb / sa)) - ref),
                              (complex(np.log(ma / sb)), complex(np.log(mb / sa)))))
    shows = [(i, e) for i, e, s, _ in pairs
             if all(abs(x.real) < AMPLITUDE_TOL and abs(x.imag) < PHASE_TOL for x in s)]
    if not _enough(shows, pairs):
        return None
    before = [x for _, e, _, _ in pairs for x in e]
    after = [x for *_, s in pairs for x in s]
    evidence = (f"{a} matches the model's {b} and {b} the model's {a} on {len(shows)} of "
                f"{len(pairs)} runs (gap {_rms(before):.2f} -> {_rms(after):.3f})")
    return _judged(Fault("swap", [a, b], _names(features, shows), evidence), before, after)


def _delay(features, ratios):
    """A common delay: the weighted least-squares tau of ``Im e1 = -2 pi f tau`` over every
    channel and run (order 1), amplitude ratios 1."""
    rows = [(i, c, r[c][0], r[c][1]) for i, r in enumerate(ratios) for c in r]
    if not rows:
        return None
    w = np.array([1.0 / max(n, 1e-3) ** 2 for *_, n in rows])
    x = np.array([2 * math.pi * features[i].wheel_hz for i, *_ in rows])
    y = np.array([-e.imag for _, _, e, _ in rows])
    tau = float(np.sum(w * x * y) / np.sum(w * x * x))
    if abs(tau) < MIN_DELAY_S:
        return None
    fixed = [e + 1j * 2 * math.pi * features[i].wheel_hz * tau for i, _, e, _ in rows]
    ok = [abs(f.real) < AMPLITUDE_TOL and abs(f.imag) < PHASE_TOL for f in fixed]
    runs = sorted({i for (i, *_), k in zip(rows, ok, strict=True) if k})
    all_runs = sorted({i for i, *_ in rows})
    if sum(ok) < MIN_FRACTION * len(rows) or len(runs) < MIN_RUNS:
        return None
    channels = sorted({c for _, c, _, _ in rows})
    evidence = (f"every channel's phase lags the model in proportion to the wheel frequency "
                f"({tau * 1e3:.2f} ms on {len(runs)} of {len(all_runs)} runs), amplitudes as "
                f"the model's")
    return _judged(Fault("delay", channels, [features[i].name for i in runs], evidence,
                         delay_s=tau), [e for _, _, e, _ in rows], fixed)


def _enough(shows, rows):
    return len(shows) >= max(MIN_RUNS, MIN_FRACTION * len(rows))


def _names(features, shows):
    return [features[i].name for i, _ in shows]


def _judged(fault, before, after):
    """``(fault, shrink)`` when the correction takes :data:`MIN_SHRINK` of a gap above the
    floor away, else None."""
    g0, g1 = _rms(before), _rms(after)
    if g0 <= GAP_FLOOR or 1 - g1 / g0 < MIN_SHRINK:
        return None
    fault.numbers["gap_before"], fault.numbers["gap_after"] = round(g0, 5), round(g1, 5)
    return fault, 1 - g1 / g0


def _candidates(features, predictions, ratios):
    chans = sorted({c for r in ratios for c in r})
    out = [_polarity(features, ratios, c) for c in chans]
    out += [_unit(features, ratios, c) for c in chans]
    out += [_swap(features, ratios, predictions, a, b) for k, a in enumerate(chans)
            for b in chans[k + 1:] if CHANNELS.get(a) == CHANNELS.get(b)]
    return [c for c in out if c is not None]


def find_faults(features, predict, *, only=None):
    """The measurement faults of runs' ``features`` and the corrected features.

    Args:
        features: the usable runs' :class:`~.features.RunFeatures`.
        predict: callable ``features -> predictions`` (the nominal model's phasors per run,
            phases aligned as the fit aligns them; or a fitted physical effect's, for
            :mod:`~.fault_beside`).
        only: a set of channels: faults on those channels only (None: any).

    Returns:
        ``(faults, corrected features)``: the :class:`Fault` list (empty: the features as
        given, unchanged).
    """
    faults = []
    for _ in range(MAX_FAULTS):
        predictions = predict(features)
        cands = _candidates(features, predictions, log_ratios(features, predictions))
        cands = [c for c in cands if not any(set(c[0].channels) & set(f.channels)
                                             for f in faults)
                 and (only is None or set(c[0].channels) <= set(only))]
        if not cands:
            break
        best = max(cands, key=lambda c: c[1])[0]
        faults.append(best)
        features = corrected(features, [best])
    return faults, features


def set_aside(features, quality):
    """The data-quality warnings of :data:`SET_ASIDE` kinds as faults (one per kind and
    channel, with the runs and time spans) and the features without those channels on
    those runs (a run left with no channel is dropped)."""
    found = {}
    for w in quality:
        if w["kind"] in SET_ASIDE and w.get("channel"):
            found.setdefault((w["kind"], w["channel"]), []).append(w)
    faults, drop = [], {}
    for (kind, channel), ws in sorted(found.items()):
        runs = sorted({w["run"] for w in ws})
        for r in runs:
            drop.setdefault(r, set()).add(channel)
        spans = {w["run"]: w.get("span_s") for w in ws}
        details = "; ".join(f"{w['run']}: {w['detail']}" for w in ws[:3])
        evidence = (f"{kind} on {len(runs)} run{'s' * (len(runs) != 1)} ({details}"
                    f"{'; ...' if len(ws) > 3 else ''})")
        faults.append(Fault(kind, [channel], runs, evidence, numbers={"spans_s": spans}))
    out = []
    for f in features:
        gone = drop.get(f.run.name, set())  # a drifting run's parts: both
        if gone:
            f = dc.replace(f, phasors={c: v for c, v in f.phasors.items() if c not in gone},
                           noise={c: v for c, v in f.noise.items() if c not in gone},
                           band={c: v for c, v in f.band.items() if c not in gone})
        if f.phasors:
            out.append(f)
    return faults, out


def find_delay(features, predict):
    """A DAQ delay on every channel (:class:`Fault` ``delay``) or None. Not corrected: a
    sensor's low-pass far above the band lags the phase as a delay does, so a delay is
    named only where no physical effect explains the gap (the diagnosis asks after its
    selection); its ``correction`` says so."""
    found = _delay(features, log_ratios(features, predict(features)))
    return None if found is None else found[0]


def corrected(features, faults):
    """Copies of ``features`` with each fault's correction applied to the measured
    phasors (and their noise): polarity and unit divide by the fault's factor, a swap
    exchanges the two channels, a delay advances order k by ``exp(i 2 pi k f tau)``."""
    out = []
    for f in features:
        phasors = {c: dict(v) for c, v in f.phasors.items()}
        noise = {c: dict(v) for c, v in f.noise.items()}
        band = dict(f.band)
        for fault in faults:
            if fault.fault == "swap":
                a, b = fault.channels
                if a in phasors and b in phasors:
                    phasors[a], phasors[b] = phasors[b], phasors[a]
                    noise[a], noise[b] = noise[b], noise[a]
                    if a in band and b in band:
                        band[a], band[b] = band[b], band[a]
                continue
            for c in fault.channels:
                if c not in phasors:
                    continue
                for k in phasors[c]:
                    g = (np.exp(-2j * math.pi * k * f.wheel_hz * fault.delay_s)
                         if fault.fault == "delay" else fault.factor)
                    phasors[c][k] = phasors[c][k] / g
                    noise[c][k] = noise[c][k] / abs(g)
        out.append(dc.replace(f, phasors=phasors, noise=noise, band=band))
    return out


_WORDS = {"polarity": "looks reversed", "unit": "looks mislabelled", "swap": "look swapped",
          "delay": "lag by a DAQ delay", "dropout": "drops out", "clipping": "clips"}


def fault_text(fault, *, below=False):
    """One line as an engineer would say it, of a fault's JSON (:meth:`Fault.to_dict`), e.g.
    ``tie_rod_force_right looks reversed (180 +- 4 deg off the model on 8 of 8 runs,
    amplitude ratio 1.01): corrected (sign reversed); the diagnosis is on the corrected
    data`` (``below``: "the diagnosis below", as the verdict opens with it)."""
    kind = fault["fault"]
    who = " and ".join(fault["channel"].split("+")) if kind == "swap" else (
        "all channels" if kind == "delay" else fault["channel"])
    what = _WORDS[kind] + (f" ({fault.get('confusion')})" if kind == "unit" else "")
    below = " below" if below else ""
    done = ("not corrected (named only: no effect explains the gap)" if kind == "delay" else
            f"{fault['correction']}: the diagnosis{below} does not use it there" if
            kind in SET_ASIDE else
            f"corrected ({fault['correction']}); the diagnosis{below} is on the corrected data")
    return f"{who} {what} ({fault['evidence']}): {done}"
