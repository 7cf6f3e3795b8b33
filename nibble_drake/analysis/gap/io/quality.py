"""Model-free data-quality checks of a measured run (docs/measured-data.md, section 9).

A test engineer's first gaps between model and data are data mistakes: a range set too
small (clipping), a loose connector (zeros) or a stuck value (dropout), glitches
(spikes), a logger dropping samples (time stamps), a wheel-angle channel that is not an
unwrapped angle, and a channel that does not see the wheel at all. :func:`data_quality`
looks for each in one :class:`~nibble_drake.analysis.gap.io.runs.Run` without any model
and returns a list of warnings, one dict per kind and channel (per side for clipping)::

    {"kind": "clipping", "run": "run03", "channel": "sw_angular_acceleration",
     "span_s": [0.42, 1.73], "spans_s": [[0.42, 0.45], ...], "count": 37,
     "detail": "flat at 812.3 deg/s^2 on 14 % of samples, 37 flat tops", ...}

``kind`` is one of :data:`KINDS`; ``span_s`` the first to the last affected time stamp
(s, the record's own time) or None; ``spans_s`` the affected stretches (at most
:data:`MAX_SPANS`), ``count`` how many there are. Numbers in the dict are SI (``unit``
names the SI unit); ``detail`` (and :func:`format_warning`) speak the run's declared
unit (``run.units``), the edge a person reads. The rules and their thresholds are the
module constants below; each was chosen so that clean runs (the synthetic runs of
``synth-measured``, sensor noise included, and noise-free test signals) give no warning.

NaN: the readers refuse NaN and inf in a file (``load_run``: "cut the record"), so a
loaded run has none and a NaN gap that was cut shows as a gap in the time column (kind
``time``). A run built in memory may still hold NaN: it is reported as a ``dropout``
("NaN or inf") and the other checks see the channel linearly interpolated across it.

Anchors: seismic station quality control (IRIS MUSTANG metrics ``num_gaps``,
``num_spikes``: a MAD spike detector, threshold 10; ``dead_channel_*``; ObsPy's gap
listing), EEG bad-channel detection (PyPREP ``NoisyChannels.find_bad_by_nan_flat``,
``find_bad_by_deviation``, dropouts) and SaQC's flag functions (``flagConstants``,
``flagRange``, ``flagIsolated``, ``flagMissing``). Each rule here is a few lines of numpy,
so none of them is a dependency, not even an optional one: ObsPy and PyPREP bring their
own data model (``Stream``/``Trace``, MNE ``Raw``) for a few thresholds, SaQC a
pandas-based flagging framework; none knows wheel orders or the run format, and
converting a run for them would be more code than the checks.

The ``io`` room imports the foundation modules only; the order-content check therefore
does its own angle-domain periodogram (the same angle-domain idea as
:func:`nibble_drake.analysis.signals.order_amplitudes`) instead of importing it.
"""

import math

import numpy as np

from nibble_drake.analysis.gap.io.channels import CHANNELS, SI_UNITS, unit_factor
from nibble_drake.params import TireParams
from nibble_drake.units import wheel_frequency_hz

__all__ = [
    "CLIP_MIN_EPISODES",
    "CLIP_MIN_RUN",
    "CLIP_PILEUP",
    "CLIP_TOL",
    "DROPOUT_MIN_S",
    "DROPOUT_MIN_SAMPLES",
    "FLAT_TOL",
    "KINDS",
    "MAX_SPANS",
    "ORDER_GUARD_BINS",
    "ORDER_CHANNELS",
    "ORDER_MIN_REVS",
    "ORDER_SNR_MIN",
    "ORDER_SNR_SEEN",
    "SPIKE_K",
    "SPIKE_MAX_WIDTH",
    "SPIKE_QUIET",
    "SPIKE_RETURN",
    "TIME_GAP_FACTOR",
    "TIME_JITTER_TOL",
    "WHEEL_HZ_SEARCH",
    "data_quality",
    "format_warning",
]

KINDS = ("clipping", "dropout", "spike", "time", "wheel_angle", "no_order_content")
"""The kinds of data-quality warning."""

# ------------------------------------------------------------------ thresholds
CLIP_TOL = 1e-6
"""Clipping: a sample is *at* the channel's maximum (minimum) when within this fraction
of the channel's range of it. A clipped sample sits exactly on the rail (up to the unit
conversion's rounding, ~1e-16); 1e-6 of the range is far below any sensor noise, and a
noise-free sine spends less than a sample within it of its peak down to 2 Hz at 1 kHz."""
CLIP_MIN_RUN = 3
"""Clipping: consecutive samples at the extreme that make a flat top (a peak of a noisy
or sampled signal is one sample; three equal extreme samples in a row are not chance)."""
CLIP_MIN_EPISODES = 2
"""Clipping: flat tops needed ("repeatedly"); one long flat stretch is a dropout."""
CLIP_PILEUP = 3.0
"""Clipping: the samples at the extreme must outnumber the most frequent other exact value
by this factor. A coarsely quantised signal repeats every level, its top one included,
about as often as its neighbours; a clipped one piles up on the rail."""

FLAT_TOL = 1e-3
"""Dropout: a stretch is flat while consecutive samples differ by at most this fraction
of the channel's robust spread (1.4826 x the median absolute deviation, a standard
deviation for Gaussian data). Covers a zero or stuck value with a count of ADC noise
(1 LSB of a 12-bit range is ~1e-3 of a signal using a quarter of it); a moving signal
changes more than this every sample."""
DROPOUT_MIN_S = 0.1
"""Dropout: the shortest flat stretch reported, s: about one wheel revolution at 50 mph
(a nibble signal of 10-20 Hz can never be flat that long)."""
DROPOUT_MIN_SAMPLES = 5
"""Dropout: and at least this many samples (for low logging rates)."""

SPIKE_K = 8.0
"""Spike: a step between samples is an outlier when it departs from the median step by
more than this many robust spreads (1.4826 x MAD) of the steps (the first difference, as
station QC does). Gaussian noise exceeds 8 sigma once in 1e15 samples; a smooth signal's
steps stay within 1.5 spreads."""
SPIKE_MAX_WIDTH = 2
"""Spike: the longest excursion (samples) that counts as an isolated spike."""
SPIKE_RETURN = 0.5
"""Spike: the samples before and after the excursion agree within this fraction of its
height (a spike comes back; a step in level does not)."""
SPIKE_QUIET = 0.5
"""Spike: the steps just before and after the excursion stay below ``SPIKE_QUIET x
SPIKE_K`` spreads (isolated: a burst of ringing is signal, not a spike)."""

TIME_GAP_FACTOR = 1.5
"""Time: a step of the time column longer than this many median steps is a gap (one
missing sample doubles the step)."""
TIME_JITTER_TOL = 0.1
"""Time: a step off the median step by more than this fraction (and not a gap) is jitter.
Time stamps rounded to 0.1 ms at 1 kHz stay within 5 %; beyond 10 % the stamps (or the
sampling) are not what the logger claims."""

ORDER_SNR_MIN = 10.0
"""No order content: the power of the first-wheel-order line (the largest periodogram bin
within one bin of order 1) must exceed this many times the median power of the
neighbouring bins (orders 0.5-1.5, the line's own lobe excluded). Noise alone exceeds it
with probability ~3e-3 (exponential bins). Amplitude ratio: sqrt(10) = 3.2."""
ORDER_SNR_SEEN = 1e4
"""No order content: a channel is judged only when another channel of the run shows the
line this clearly (amplitude 100 x its noise: the weight is felt, the reference angle is
right). A weak line is then no small excitation: on the synthetic runs (10-28 g, 20-80
mph) every channel of :data:`ORDER_CHANNELS` has at least 1/200 of the strongest
channel's power ratio (1e4 / 200 = 50, five times :data:`ORDER_SNR_MIN`); below this
(slow runs, light weights) nothing is said."""
ORDER_CHANNELS = {
    "any": ("sw_angular_acceleration", "sw_angular_rate", "pinion_angular_rate"),
    "left": ("tie_rod_force_left", "knuckle_yaw_rate"),
    "right": ("tie_rod_force_right",),
}
"""No order content: the channels expected to carry the first order, by the weighted wheel
(``"any"``: a weight on either wheel): the steering column always (the nibble path), the
tie rod of a weighted wheel and, for the left wheel, its knuckle gyro (the instrumented
corner, section 3). Not judged: the arm and rack accelerometers (their order-1 line is
near the accelerometer noise at low speed: the weight's force grows with speed squared),
the rack-housing accelerometer (~0 on a stiff housing), the unweighted side's tie rod
(only what crosses the rack reaches it) and ``shaker_force``."""
ORDER_MIN_REVS = 12
"""No order content: the fewest whole wheel revolutions in the record to judge (the
noise estimate needs at least 8 neighbouring bins)."""
ORDER_GUARD_BINS = 2
"""No order content: bins on each side of order 1 left out of the noise estimate (the Hann
window's main lobe, and the smear of a slow speed wander)."""
WHEEL_HZ_SEARCH = 0.05
"""No order content without a wheel angle: the wheel frequency from ``speed_mph`` and the
rolling radius is refined within +-5 % (the record's own order-1 line: speed error, and
the default tire's radius when no vehicle is given)."""

MAX_SPANS = 20
"""The most stretches listed in a warning's ``spans_s`` (``count`` has them all)."""

_MAD = 1.4826  # MAD -> standard deviation for Gaussian data


# ---------------------------------------------------------------------- helpers
def _runs_of(mask):
    """``[(first, last)]`` index pairs (inclusive) of the True runs of a boolean array."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return list(zip(edges[::2].tolist(), (edges[1::2] - 1).tolist(), strict=True))


def _robust_scale(y):
    """1.4826 x MAD of ``y`` (its standard deviation, then its range, if that is 0)."""
    mad = _MAD * float(np.median(np.abs(y - np.median(y))))
    return mad or float(np.std(y)) or float(np.ptp(y))


def _seconds(t):
    return f"{t:.3f}"  # ms: the sampling interval at 1 kHz


def _percent(f):
    p = 100.0 * f
    return f"{p:.0f}" if p >= 9.5 else f"{p:.2g}"


def _times(n):
    return "once" if n == 1 else f"{n} times"


def _display(run, channel, value):
    """A SI value in the run's declared unit of ``channel``, e.g. ``812.3 deg/s^2``."""
    dim = CHANNELS.get(channel)
    unit = (run.units or {}).get(channel) or SI_UNITS.get(dim, "")
    factor = unit_factor(unit, dim) if dim else None
    if not factor:
        unit, factor = SI_UNITS.get(dim, ""), 1.0
    return f"{value / factor:.4g} {unit}".strip()


def _warning(kind, run, channel, t, spans, detail, **extra):
    """A warning dict; ``spans`` are ``(first, last)`` sample indices (or None)."""
    spans_s = [[float(t[a]), float(t[b])] for a, b in spans] if spans else []
    return {"kind": kind, "run": run.name, "channel": channel,
            "span_s": [spans_s[0][0], spans_s[-1][1]] if spans_s else None,
            "spans_s": spans_s[:MAX_SPANS], "count": len(spans_s), "detail": detail, **extra}


def format_warning(warning, *, with_run=False):
    """One line of text: ``clipping in [RUN ]CHANNEL 0.420-1.730 s (detail)``."""
    span = warning.get("span_s")
    where = ""
    if span:
        where = f" at {_seconds(span[0])} s" if span[0] == span[1] else \
            f" {_seconds(span[0])}-{_seconds(span[1])} s"
    run = f"{warning['run']} " if with_run else ""
    return f"{warning['kind']} in {run}{warning['channel']}{where} ({warning['detail']})"


# ----------------------------------------------------------------------- checks
def _time_checks(run, t):
    """Gaps (missing samples) and jitter of the time column."""
    out = []
    dt = np.diff(t)
    dt0 = float(np.median(dt))
    gap = dt > TIME_GAP_FACTOR * dt0
    if np.any(gap):
        idx = np.flatnonzero(gap)
        longest = float(np.max(dt[idx]))
        missing = int(np.sum(np.round(dt[idx] / dt0) - 1))
        out.append(_warning(
            "time", run, "time_s", t, [(i, i + 1) for i in idx],
            f"{idx.size} gap{'s' if idx.size > 1 else ''} in the time stamps, the longest "
            f"{longest * 1e3:.4g} ms at a step of {dt0 * 1e3:.4g} ms (about {missing} samples "
            "missing)", problem="gap", step_s=dt0, longest_s=longest))
    jitter = ~gap & (np.abs(dt - dt0) > TIME_JITTER_TOL * dt0)
    if np.any(jitter):
        worst = float(np.max(np.abs(dt[jitter] - dt0)) / dt0)
        spans = [(a, b + 1) for a, b in _runs_of(jitter)]
        out.append(_warning(
            "time", run, "time_s", t, spans,
            f"non-uniform sampling: {int(np.sum(jitter))} steps off the median "
            f"{dt0 * 1e3:.4g} ms by more than {_percent(TIME_JITTER_TOL)} % (up to "
            f"{_percent(worst)} %)", problem="jitter", step_s=dt0, jitter_max=worst))
    return out


def _wheel_angle_check(run, name, t, theta):
    """A wheel angle that is not strictly monotonic (order tracking refuses it)."""
    step = np.diff(theta)
    sign = 1.0 if theta[-1] >= theta[0] else -1.0
    bad = sign * step <= 0
    if not np.any(bad):
        return []
    back = sign * step < 0
    parts = []
    if np.any(back):
        parts.append(f"steps backwards {_times(int(np.sum(back)))} (by up to "
                     f"{_display(run, name, float(np.max(-sign * step[back])))})")
    if np.any(bad & ~back):
        parts.append(f"stands still {_times(int(np.sum(bad & ~back)))}")
    spans = [(a, b + 1) for a, b in _runs_of(bad)]
    return [_warning("wheel_angle", run, name, t, spans,
                     " and ".join(parts) + ": expected a strictly monotonic unwrapped angle",
                     backward_steps=int(np.sum(back)), still_steps=int(np.sum(bad & ~back)))]


def _clipping(run, name, t, y):
    """Flat tops at the channel's maximum or minimum, repeatedly; also the clip levels
    ``[(level, tolerance)]`` (their flat stretches are not dropouts)."""
    lo, hi = float(np.min(y)), float(np.max(y))
    if hi <= lo:
        return [], []
    tol = max(CLIP_TOL * (hi - lo), 8 * np.finfo(float).eps * max(abs(lo), abs(hi)))
    at_hi, at_lo = y >= hi - tol, y <= lo + tol
    values, counts = np.unique(y[~(at_hi | at_lo)], return_counts=True)
    other = int(np.max(counts)) if values.size else 0
    out, levels = [], []
    for side, level, at in (("high", hi, at_hi), ("low", lo, at_lo)):
        tops = [(a, b) for a, b in _runs_of(at) if b - a + 1 >= CLIP_MIN_RUN]
        n_at = int(np.sum(at))
        if len(tops) < CLIP_MIN_EPISODES or n_at < CLIP_PILEUP * other:
            continue
        fraction = n_at / y.size
        levels.append((level, tol))
        out.append(_warning(
            "clipping", run, name, t, tops,
            f"flat at {_display(run, name, level)} on {_percent(fraction)} % of samples, "
            f"{len(tops)} flat tops", side=side, level=level,
            unit=SI_UNITS.get(CHANNELS.get(name), ""), fraction=fraction))
    return out, levels


def _dropout(run, name, t, y, clip_levels):
    """Flat (zero or stuck) stretches of at least DROPOUT_MIN_S, not at a clip level."""
    scale = _robust_scale(y)
    unit = SI_UNITS.get(CHANNELS.get(name), "")
    dt = float(np.median(np.diff(t)))

    def duration(a, b):  # samples a..b cover (b - a + 1) sampling intervals
        return float(t[b] - t[a]) + dt

    if scale == 0:
        return [_warning("dropout", run, name, t, [(0, y.size - 1)],
                         f"constant at {_display(run, name, float(y[0]))} over the whole "
                         "record (a dead channel)", level=float(y[0]), unit=unit,
                         duration_s=duration(0, y.size - 1))]
    tol = FLAT_TOL * scale
    found = []
    for a, b in _runs_of(np.abs(np.diff(y)) <= tol):
        first, last = a, b + 1  # samples
        if last - first + 1 < DROPOUT_MIN_SAMPLES or duration(first, last) < DROPOUT_MIN_S:
            continue
        level = float(np.median(y[first:last + 1]))
        if any(abs(level - c) <= ct for c, ct in clip_levels):
            continue
        found.append((first, last, level))
    if not found:
        return []
    total = sum(duration(a, b) for a, b, _ in found)
    zero = all(abs(v) <= tol for _, _, v in found)
    what = "zero" if zero else ("stuck at " + _display(run, name, found[0][2])
                                if len(found) == 1 else "flat (zero or stuck)")
    if len(found) == 1:
        a, b, _ = found[0]
        detail = f"{what} for {total:.3g} s ({b - a + 1} samples)"
    else:
        longest = max(duration(a, b) for a, b, _ in found)
        detail = f"{what} for {total:.3g} s in {len(found)} stretches, the longest {longest:.3g} s"
    return [_warning("dropout", run, name, t, [(a, b) for a, b, _ in found], detail,
                     level=found[0][2], unit=unit, duration_s=total)]


def _spikes(run, name, t, y):
    """Isolated excursions of 1..SPIKE_MAX_WIDTH samples, robust z of the first difference."""
    d = np.diff(y)
    if d.size < 4:
        return []
    med = float(np.median(d))
    spread = _MAD * float(np.median(np.abs(d - med)))
    if spread <= 0:
        return []
    z = (d - med) / spread
    big = np.abs(z) > SPIKE_K
    quiet = np.concatenate([[True], np.abs(z) <= SPIKE_QUIET * SPIKE_K, [True]])  # z[-1], z[n]
    found = []
    for w in range(1, SPIKE_MAX_WIDTH + 1):
        i = np.arange(1, y.size - w)  # first sample of the excursion
        e, x = i - 1, i + w - 1  # the steps into and out of it
        amp = np.minimum(np.abs(d[e]), np.abs(d[x]))
        ok = big[e] & big[x] & (np.sign(z[e]) != np.sign(z[x]))
        ok &= np.abs(y[i + w] - y[i - 1]) <= SPIKE_RETURN * amp
        ok &= quiet[e] & quiet[x + 2]  # the steps before e and after x
        for k in range(1, w):
            ok &= np.abs(d[e + k]) <= SPIKE_RETURN * amp
        for s in i[ok]:
            base = 0.5 * (y[s - 1] + y[s + w])
            found.append((int(s), int(s + w - 1), float(np.max(np.abs(y[s:s + w] - base))),
                          float(max(abs(z[s - 1]), abs(z[s + w - 1])))))
    if not found:
        return []
    found.sort()
    height = max(h for *_, h, _ in found)
    zmax = max(zz for *_, zz in found)
    n = len(found)
    return [_warning(
        "spike", run, name, t, [(a, b) for a, b, _, _ in found],
        f"{n} isolated spike{'s' if n > 1 else ''}, up to {_display(run, name, height)} off "
        f"the neighbouring samples ({zmax:.0f} x the robust spread of the sample-to-sample "
        "change)", height=height, unit=SI_UNITS.get(CHANNELS.get(name), ""), z=zmax)]


def _reference_angle(run, t, signals, rolling_radius):
    """``(theta(t), how)``: a strictly monotonic logged wheel angle, else the wheel
    frequency from the speed refined to the record; None without either."""
    for name in ("wheel_angle_left", "wheel_angle_right"):
        theta = signals.get(name)
        if theta is not None and (np.all(np.diff(theta) > 0) or np.all(np.diff(theta) < 0)):
            return theta, f"tracked on {name}"
    if not run.speed_mph or run.speed_mph <= 0:
        return None
    f0 = wheel_frequency_hz(run.speed_mps, rolling_radius or TireParams().rolling_radius)
    ys = [y for n, y in signals.items() if not n.startswith("wheel_angle")]
    if not ys:
        return None
    fs = f0 * (1 + np.linspace(-WHEEL_HZ_SEARCH, WHEEL_HZ_SEARCH, 161))
    tt = t - t[0]
    ys = np.array([(y - np.mean(y)) / (float(np.std(y)) or 1.0) for y in ys]).T
    score = np.zeros(fs.size)
    for j in range(0, fs.size, 16):  # 16 frequencies at a time: bounded memory
        w = 2 * np.pi * np.outer(fs[j:j + 16], tt)
        score[j:j + 16] = np.sum((np.cos(w) @ ys) ** 2 + (np.sin(w) @ ys) ** 2, axis=1)
    f = float(fs[int(np.argmax(score))])
    return 2 * np.pi * f * tt, "from speed_mph, refined to the record"


def _order_ratios(theta, t, signals):
    """``(wheel Hz, {channel: order-1 line power / median neighbouring-bin power})`` on the
    last whole revolutions of ``theta`` (angle-domain Hann periodogram); None if fewer
    than :data:`ORDER_MIN_REVS`."""
    phi = theta if theta[-1] >= theta[0] else -theta
    revs = int(math.floor((phi[-1] - phi[0]) / (2 * math.pi) + 1e-9))
    if revs < ORDER_MIN_REVS:
        return None
    keep = phi >= phi[-1] - 2 * math.pi * revs - 1e-9
    spr = max(16, int(math.ceil(np.sum(keep) / revs)))
    grid = phi[-1] - 2 * math.pi * revs + (2 * math.pi / spr) * np.arange(revs * spr)
    window = np.hanning(grid.size)
    k = np.arange(grid.size // 2 + 1)
    noise_bins = (np.abs(k - revs) > ORDER_GUARD_BINS) & (k >= 0.5 * revs) & \
        (k <= 1.5 * revs) & (k >= 2)
    ratios = {}
    for name, y in signals.items():
        if name.startswith("wheel_angle") or np.ptp(y) == 0:
            continue  # a constant channel is a dropout
        yg = np.interp(grid, phi[keep], y[keep])
        p = np.abs(np.fft.rfft((yg - np.mean(yg)) * window)) ** 2
        noise = float(np.median(p[noise_bins]))
        peak = float(np.max(p[revs - 1:revs + 2]))
        ratios[name] = peak / noise if noise > 0 else math.inf
    return revs / float(t[keep][-1] - t[keep][0]), ratios


def _order_content(run, t, signals, rolling_radius):
    """Expected channels (:data:`ORDER_CHANNELS`) of a rolling run with a wheel weight
    whose first-order line does not stand out of the neighbouring orders' noise, when
    another channel shows it clearly (:data:`ORDER_SNR_SEEN`)."""
    sides = {i.wheel for i in run.imbalance if i.mass_g > 0}
    if run.test not in ("road", "shop") or not sides:
        return []
    ref = _reference_angle(run, t, signals, rolling_radius)
    found = None if ref is None else _order_ratios(ref[0], t, signals)
    if not found:
        return []
    wheel_hz, ratios = found
    expected = [c for key in ("any", *sorted(sides)) for c in ORDER_CHANNELS[key]]
    out = []
    for name, ratio in ratios.items():
        seen = max((r for c, r in ratios.items() if c != name), default=0.0)
        if name in expected and ratio < ORDER_SNR_MIN and seen >= ORDER_SNR_SEEN:
            out.append(_warning(
                "no_order_content", run, name, t, None,
                f"no first-wheel-order content above the noise: order 1 ({wheel_hz:.3g} Hz, "
                f"{ref[1]}) at {math.sqrt(ratio):.2g} x the neighbouring orders' noise "
                f"(expected at least {math.sqrt(ORDER_SNR_MIN):.2g} x, as other channels show)",
                snr_power=ratio, wheel_hz=wheel_hz))
    return out


def data_quality(run, *, rolling_radius=None):
    """The model-free data-quality warnings of one run (empty for a clean run).

    Args:
        run: a :class:`~nibble_drake.analysis.gap.io.runs.Run` (SI channels).
        rolling_radius: the tire's rolling radius, m, for the wheel frequency of a rolling
            run without a wheel angle (default: the built-in tire's; the frequency is
            refined to the record within :data:`WHEEL_HZ_SEARCH`).

    Returns:
        list of warning dicts (module docstring), in channel order.
    """
    t = np.asarray(run.time, dtype=float).ravel()
    if t.size < 3 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        return [_warning("time", run, "time_s", t, None, "the time column is not 3 or more "
                         "finite, strictly increasing samples: no other check was made",
                         problem="order")]
    out = _time_checks(run, t)
    signals = {}
    for name, values in run.channels.items():
        y = np.asarray(values, dtype=float).ravel()
        if y.size != t.size:
            continue
        finite = np.isfinite(y)
        if not np.all(finite):
            spans = _runs_of(~finite)
            out.append(_warning("dropout", run, name, t, spans,
                                f"NaN or inf on {int(np.sum(~finite))} samples",
                                nonfinite=int(np.sum(~finite))))
            if not np.any(finite):
                continue
            idx = np.arange(y.size)
            y = np.interp(idx, idx[finite], y[finite])
        signals[name] = y
        if name.startswith("wheel_angle"):
            out += _wheel_angle_check(run, name, t, y)
            continue
        clipped, levels = _clipping(run, name, t, y)
        out += clipped + _dropout(run, name, t, y, levels) + _spikes(run, name, t, y)
    out += _order_content(run, t, signals, rolling_radius)
    return out
