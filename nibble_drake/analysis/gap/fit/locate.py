"""Where: per-channel gaps, their significance, and the transfer-path localisation.

Gap of a channel in one run (order 1): the complex log ratio
``e = log(measured / simulated) = ln|m/s| + i (arg m - arg s)`` (its modulus
combines the log-amplitude ratio and the phase difference in rad); order 2 adds
``(m2 - s2) / |m1|`` (the nominal predicts no order-2 content). A channel's gap
is the rms of ``|e|`` over runs; it is *significant* when it exceeds both
:data:`GAP_FLOOR` (model-scatter floor) and three times its noise (the
phasor's standard error from the order fit, relative to the amplitude).

Transfer path (a link is measured/simulated transfer between two channels,
``e_child - e_parent``; the excitation has ``e = 0``, its force is known)::

    hub force -> knuckle yaw -> tie rod -> rack -> pinion -> steering-wheel rate
                                               -> rack housing (chassis)
    hub force -> UCA / LCA accelerations (suspension)
    steering-wheel rate -> steering-wheel acceleration (sensor: a = j w rate)

In a coupled structure a local change is felt up- and downstream, but the
transfer ratio across the changed link departs most; the link of the largest
departure names the subsystem. The hub -> knuckle link is shared by the tire
and the suspension: it is the suspension when the arms' accelerations depart
about as much as the knuckle (a change at the kingpin), the tire otherwise.
Before the path, the sensor layer is tested: if within every sensor kind the
channels share one complex factor per run (a calibration or filter change is
per sensor, not per structure), the gap is in the sensors; if that factor is
common to all channels and not a pure delay, it is in the excitation (tire).
"""

import math

import numpy as np

from nibble_drake.analysis.gap.fit.weights import usable
from nibble_drake.systems.sensors import CHANNEL_SENSORS

__all__ = ["GAP_FLOOR", "LINKS", "channel_gaps", "locate", "log_ratios"]

GAP_FLOOR = 0.08
"""Smallest |log ratio| (about 8 %, or 4.6 deg) called a gap: the nominal model's own
scatter (parameter tolerances) is of this order."""

DEBIAS = True
"""Gaps net of the measurement noise (docs/gap.md "The gap"): each channel's squared log
ratio less the mean square its phasor noise alone gives (``2 n^2`` for a complex error of
component standard error ``n``); the diagnosis's reported gaps use the same."""

LINKS = (
    ("excitation", "knuckle_yaw_rate", "tire"),
    ("knuckle_yaw_rate", "tie_rod_force_left", "suspension"),
    ("tie_rod_force_left", "rack_acceleration", "steering"),
    ("tie_rod_force_right", "rack_acceleration", "steering"),
    ("rack_acceleration", "pinion_angular_rate", "steering"),
    ("pinion_angular_rate", "sw_angular_rate", "steering"),
    ("sw_angular_rate", "sw_angular_acceleration", "sensor"),
    ("rack_acceleration", "rack_housing_acceleration", "chassis"),
    ("excitation", "uca_acceleration_x", "suspension"),
    ("excitation", "lca_acceleration_x", "suspension"),
)
"""(parent, child, subsystem) links of the transfer path."""

_ARMS = ("uca_acceleration_x", "lca_acceleration_x")


def log_ratios(features, predictions):
    """Per run: ``{channel: (e1 complex, noise_rel, e2 complex)}`` for usable channels."""
    out = []
    for feat, pred in zip(features, predictions, strict=True):
        row = {}
        for c, ph in feat.phasors.items():
            if c not in pred:
                continue
            m1, s1 = ph[1], pred[c][1]
            sig = feat.noise[c][1]
            if abs(s1) == 0 or not usable(m1, sig):
                continue
            e1 = complex(np.log(m1 / s1))
            e2 = (ph[2] - pred[c][2]) / abs(m1)
            row[c] = (e1, sig / abs(m1), e2, feat.noise[c][2] / abs(m1))
        out.append(row)
    return out


def squared_gap(entry, orders=(1, 2)):
    """One channel-run's squared gap from its :func:`log_ratios` entry ``(e1, n1, e2, n2)``:
    ``|e_k|^2`` over ``orders``, less ``2 n_k^2`` (what a pure-noise complex error of
    component standard error ``n_k`` adds on average) with :data:`DEBIAS`; can be negative
    (a channel that agrees to within its noise): clip the mean, not the entry."""
    e1, n1, e2, n2 = entry
    k = 2.0 if DEBIAS else 0.0
    return ((abs(e1) ** 2 - k * n1**2 if 1 in orders else 0.0)
            + (abs(e2) ** 2 - k * n2**2 if 2 in orders else 0.0))


def channel_gaps(ratios, *, orders=(1, 2)):
    """``{channel: rms gap over runs}`` and ``{channel: significant?}``.

    The gap is net of the phasor noise (the mean square ``2 n^2`` a pure-noise complex
    error adds is subtracted, clipped at 0), as the diagnosis's reported gaps are."""
    gaps, sig = {}, {}
    chans = sorted({c for r in ratios for c in r})
    for c in chans:
        vals = [r[c] for r in ratios if c in r]
        sq = [squared_gap(v, orders) for v in vals]
        noise = math.sqrt(np.mean([n1**2 + n2**2 for _, n1, _, n2 in vals]))
        g = math.sqrt(max(float(np.mean(sq)), 0.0))
        gaps[c] = g
        sig[c] = bool(g > GAP_FLOOR and g > 3 * noise)
    return gaps, sig


def _link_departures(ratios):
    """``{(parent, child): (rms departure, [per-run departure])}``."""
    out = {}
    for parent, child, _ in LINKS:
        d = []
        for r in ratios:
            if child not in r or (parent != "excitation" and parent not in r):
                d.append(None)
                continue
            ep = 0j if parent == "excitation" else r[parent][0]
            d.append(abs(r[child][0] - ep))
        vals = [x for x in d if x is not None]
        if vals:
            out[(parent, child)] = (math.sqrt(float(np.mean(np.square(vals)))), d)
    return out


def _sensor_layer(ratios, speeds_wheel_hz):
    """'sensor' / 'excitation' / None from the per-kind consistency of the log ratios."""
    spread, common, wheel = [], [], []
    for r, f in zip(ratios, speeds_wheel_hz, strict=True):
        if not r:  # a run with no usable channel says nothing about the sensors
            continue
        by_kind = {}
        for c, (e1, *_rest) in r.items():
            by_kind.setdefault(CHANNEL_SENSORS[c], []).append(e1)
        for vals in by_kind.values():
            if len(vals) >= 2:
                mu = np.mean(vals)
                spread += [abs(v - mu) for v in vals]
        allv = [v[0] for v in r.values()]
        common.append((np.mean(allv), max(abs(v - np.mean(allv)) for v in allv)))
        wheel.append(f)
    if not spread or math.sqrt(float(np.mean(np.square(spread)))) > 0.5 * GAP_FLOOR:
        return None
    if all(dev < 0.5 * GAP_FLOOR for _, dev in common):
        g = np.array([c for c, _ in common])
        f = np.asarray(wheel)
        # a pure delay: no amplitude change, phase = -2 pi f tau through the origin
        tau = -float(np.sum(g.imag * 2 * np.pi * f) / np.sum((2 * np.pi * f) ** 2))
        resid = np.abs(g - (-2j * np.pi * f * tau))
        if np.sqrt(np.mean(resid**2)) > 0.5 * GAP_FLOOR:
            return "excitation"
    return "sensor"


def _drive(f, per_force):
    if per_force:  # modal: per unit shaker force
        ref = f.reference
        return abs(ref.shaker_force) if ref is not None and ref.shaker_force is not None \
            else f.run.shaker.force_amplitude_N
    return sum(i.mass_g for i in f.run.imbalance) * f.wheel_hz**2


def resonance(features, predictions, channel="sw_angular_acceleration", *, per_force=False):
    """Measured and simulated resonance (Hz) from a speed series: the wheel frequency at
    the peak of ``|order 1| / (m R_H Omega^2)`` over the runs (``per_force``: a series of
    modal runs, the shaker frequency at the peak of ``|response| / force``), refined by a
    parabola through the highest interior peak and its neighbours; None without one."""
    rows = [(f.wheel_hz, f.phasors[channel][1], p[channel][1], _drive(f, per_force))
            for f, p in zip(features, predictions, strict=True)
            if channel in f.phasors and channel in p and _drive(f, per_force) > 0]
    if len(rows) < 3:
        return None
    rows.sort(key=lambda r: r[0])
    hz = np.array([r[0] for r in rows])
    out = {"channel": channel}
    for key, k in (("measured_hz", 1), ("simulated_hz", 2)):
        y = np.array([abs(r[k]) / r[3] for r in rows])
        peaks = [j for j in range(1, len(y) - 1) if y[j] >= y[j - 1] and y[j] >= y[j + 1]]
        if not peaks:
            out[key] = None
            continue
        i = max(peaks, key=lambda j: y[j])  # the highest interior peak
        x0, x1, x2 = hz[i - 1:i + 2]
        y0, y1, y2 = y[i - 1:i + 2]
        den = (x0 - x1) * (x0 - x2) * (x1 - x2)
        a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den
        b = (x2**2 * (y0 - y1) + x1**2 * (y2 - y0) + x0**2 * (y1 - y2)) / den
        out[key] = round(float(-b / (2 * a)), 3) if a < 0 else round(float(x1), 3)
    return out


def locate(ratios, features):
    """The location of the gap: a dict ``{"subsystem", "channels", "speeds_mph",
    "band_hz", "links", "significant"}``; ``"subsystem": "none"`` without a gap."""
    gaps1, sig1 = channel_gaps(ratios, orders=(1,))
    gaps2, sig2 = channel_gaps(ratios, orders=(2,))
    speeds = [None if f.run.test == "modal" else f.speed_mph for f in features]
    wheel = [f.wheel_hz for f in features]
    deps = _link_departures(ratios)
    links = {f"{p}->{c}": round(v[0], 4) for (p, c), v in deps.items()}
    base = {"links": links, "channel_gap_order1": {c: round(g, 4) for c, g in gaps1.items()},
            "channel_gap_order2": {c: round(g, 4) for c, g in gaps2.items()}}
    if not any(sig1.values()):
        if any(sig2.values()):
            chans = sorted([c for c, s in sig2.items() if s], key=lambda c: -gaps2[c])
            return {"subsystem": "tire", "channels": chans, "order": 2,
                    "speeds_mph": sorted({s for s in speeds if s is not None}),
                    "band_hz": [2 * min(wheel), 2 * max(wheel)], **base}
        return {"subsystem": "none", "channels": [], "speeds_mph": [], "band_hz": [], **base}
    chans = sorted([c for c, s in sig1.items() if s], key=lambda c: -gaps1[c])
    layer = _sensor_layer(ratios, wheel)
    if layer is not None or not deps:  # (no link has both its channels: a sparse set)
        sub = "unknown" if layer is None else "sensor" if layer == "sensor" else "tire"
        per_run = [max((abs(r[c][0]) for c in chans if c in r), default=0.0) for r in ratios]
        run_sig = [p > GAP_FLOOR for p in per_run]
        link = None
    else:
        (parent, child), (dep, per) = max(deps.items(), key=lambda kv: kv[1][0])
        sub = dict(((p, c), s) for p, c, s in LINKS)[(parent, child)]
        if sub == "tire":
            arms = [deps[("excitation", a)][0] for a in _ARMS if ("excitation", a) in deps]
            if arms and max(arms) > 0.8 * dep:
                sub = "suspension"
        run_sig = [x is not None and x > GAP_FLOOR for x in per]
        link = f"{parent}->{child}"
    sel = [s for s, ok in zip(speeds, run_sig, strict=True) if ok] or speeds
    band = [w for w, ok in zip(wheel, run_sig, strict=True) if ok] or wheel
    out = {"subsystem": sub, "channels": chans, "link": link, "order": 1,
           "speeds_mph": sorted(set(round(s, 2) for s in sel if s is not None)),
           "band_hz": [round(min(band), 3), round(max(band), 3)], **base}
    modal = [w for w, ok, s in zip(wheel, run_sig, speeds, strict=True) if ok and s is None]
    if modal:
        out["modal_band_hz"] = [round(min(modal), 3), round(max(modal), 3)]
    return out
