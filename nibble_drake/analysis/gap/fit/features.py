"""Features of measured runs: order-1/2 (or shaker-frequency) phasors with their noise,
their phase reference, and nibble-band power.

Road/shop runs (any wheel weights: left, right or both):

* the orders are fitted on the settled tail
  (:func:`nibble_drake.analysis.signals.order_amplitudes`) by angle-domain tracking
  on the reference wheel's angle (``wheel_angle_left`` when logged, else
  ``wheel_angle_right``); without a wheel angle at ``speed_mph``'s wheel frequency,
  refined to the record (+-2 %, the frequency that maximises the harmonic power),
  and the absolute phase is then unknown (a common phase is fitted per run);
* the other wheel's weights are referenced to its own angle: with both angles
  logged the offset ``theta_right - theta_left`` (circular mean) is applied; with
  one angle and both wheels weighted it is unknown and fitted per run
  (:class:`~nibble_drake.analysis.gap.model.forward.PhaseReference`).

Drifting runs (issue 29: the two wheels roll at their own rates, e.g. one tire deflated, so
``theta_right - theta_left`` drifts): when both wheel angles are logged, both wheels carry
weights and the relative angle drifts by more than :data:`DRIFT_SPLIT_RAD` over the settled
record, :func:`features_of` tracks every channel against both angles at once
(:func:`~nibble_drake.analysis.gap.fit.two_reference.two_reference_fit`, orders 1 and 2 of
each wheel) and gives two features, one per wheel (``RunFeatures.wheel``, named ``RUN:left`` /
``RUN:right``), each referenced to its own wheel's angle at its own wheel frequency with
:attr:`~nibble_drake.analysis.gap.model.forward.PhaseReference.alone` set: the forward model
predicts that wheel's response alone (superposition, as the drifting axle's fast path), so the
gap is computed wheel by wheel. Runs whose angles do not drift are read as before.

Modal runs: the first harmonic of every channel at the shaker frequency (time
reference of the record), with the ``shaker_force`` channel's phasor as the
force (its gap is zero by construction and it is not compared); without that
channel the metadata amplitude is used and the phase is fitted.

The noise of a fitted phasor is estimated from the fit residual (white residual:
standard error ``residual_rms * sqrt(2 / N)`` per component); it makes the gap
significance noise-aware. Band power: the Welch PSD of each channel integrated
over :data:`NIBBLE_BAND_HZ` (compared in :func:`band_comparison`).
"""

import dataclasses as dc
import math

import numpy as np
from scipy import signal as sps

from nibble_drake.analysis.gap.fit.two_reference import two_reference_fit
from nibble_drake.analysis.gap.model.forward import MODEL_OUTPUTS, PhaseReference
from nibble_drake.analysis.signals import order_amplitudes

__all__ = ["DRIFT_SPLIT_RAD", "NIBBLE_BAND_HZ", "RunFeatures", "angle_drift",
           "band_comparison", "features_of", "run_features", "skip_reason"]

NIBBLE_BAND_HZ = (10.0, 20.0)
"""The band (Hz) of the PSD band-power comparison."""

DRIFT_SPLIT_RAD = math.pi
"""rad: a run whose relative wheel angle ``theta_right - theta_left`` drifts by more than
this over the settled record (peak to peak, unwrapped; half a beat) is decomposed wheel by
wheel (:func:`features_of`). Why half a beat: at it the two first orders' regressors have a
coherence ``|mean e^{i (theta_R - theta_L)}|`` of at most 2/pi (a linear drift), so the
two-reference least squares separates them with a noise inflation of ~1.3; below it the
record is too short to tell the two wheels apart, and the mean offset (today's reading,
warned above 0.5 rad) is the better estimate. A locked axle with the usual rolling-radius
tolerance (0.1 %, beat ~0.013 Hz at 13 Hz) drifts ~0.25 rad over a 3 s record: read as
before."""


@dc.dataclass
class RunFeatures:
    """Phasors of one run: ``phasors[channel][order]`` (complex, SI) and ``noise``
    (the same shape, real: standard error of each phasor's modulus, SI).

    ``wheel_hz`` is the excitation frequency (wheel Hz, or the shaker Hz for a modal
    run); ``reference`` the :class:`~nibble_drake.analysis.gap.model.forward.PhaseReference`;
    ``band`` the measured band power per channel (``{channel: (power, log-rms error)}``);
    ``angle`` the reference angle ``theta(t)`` over ``time`` used for the fit
    (for the band comparison); ``warnings`` what was assumed. ``wheel`` is None for a run
    read as one, else the wheel (``"left"``/``"right"``) whose orders alone this feature
    holds (a drifting run's part, :func:`features_of`); ``other_angle`` then the other
    wheel's angle over ``time`` (rad; the band comparison sums both parts)."""

    run: object
    wheel_hz: float
    phasors: dict
    noise: dict
    reference: PhaseReference = None
    band: dict = dc.field(default_factory=dict)
    time: np.ndarray = None
    angle: np.ndarray = None
    warnings: list = dc.field(default_factory=list)
    wheel: str | None = None
    other_angle: np.ndarray = None

    @property
    def speed_mph(self):
        return self.run.speed_mph

    @property
    def name(self):
        """The run's name; ``RUN:left`` / ``RUN:right`` for a drifting run's parts."""
        return self.run.name if self.wheel is None else f"{self.run.name}:{self.wheel}"

    @property
    def is_modal(self):
        return self.run.test == "modal"

    @property
    def needs_alignment(self):
        """The prediction needs a fitted phase (absolute) or wheel offset."""
        ref = self.reference
        return ref is not None and (ref.free_phase or ref.free_offset(self.run))


def skip_reason(run):
    """Why a run cannot be used (None if it can)."""
    usable = [c for c in MODEL_OUTPUTS if c in run.channels]
    if not usable:
        return "no channel the model predicts"
    if run.test == "modal":
        return None
    if not any(i.mass_g > 0 for i in run.imbalance):
        return "no wheel weight (no known excitation)"
    return None


def _refine_frequency(t, ys, f0, rel=0.02, n=81):
    """The frequency near ``f0`` (within +-rel) maximising the summed normalised power of
    the first harmonic of ``ys`` (a parabola through the best grid point)."""
    fs = f0 * (1 + np.linspace(-rel, rel, n))
    score = np.zeros(n)
    for y in ys:
        y = y - np.mean(y)
        s2 = float(np.mean(y**2)) or 1.0
        w = 2 * np.pi * np.outer(fs, t)
        c, s = np.cos(w) @ y, np.sin(w) @ y
        score += (c**2 + s**2) / s2
    i = int(np.argmax(score))
    if 0 < i < n - 1:
        a, b, c = score[i - 1:i + 2]
        den = a - 2 * b + c
        if den < 0:
            return float(fs[i] + 0.5 * (a - c) / den * (fs[1] - fs[0]))
    return float(fs[i])


def _band_power(t, y, band=NIBBLE_BAND_HZ):
    """(mean band power, its standard error as a log-rms ratio) from a Welch estimate
    (Hann, ~1 s segments, 50 % overlap); the error is the scatter of the per-segment
    band powers over sqrt(segments / 1.5) (overlap), so a band dominated by an order
    line is precise and a noise-dominated one is not. None if the band is above Nyquist."""
    fs = (t.size - 1) / (t[-1] - t[0])
    if band[1] >= fs / 2:
        return None
    nper = int(min(t.size, max(64, round(fs))))
    f, _, sxx = sps.spectrogram(y - np.mean(y), fs=fs, window="hann", nperseg=nper,
                                noverlap=nper // 2, detrend="constant", scaling="density")
    sel = (f >= band[0]) & (f <= band[1])
    if not np.any(sel):
        return None
    seg = np.sum(sxx[sel], axis=0) * (f[1] - f[0])
    mean = float(np.mean(seg))
    k = seg.size
    rel = float(np.std(seg, ddof=1) / mean / math.sqrt(k / 1.5)) if k > 1 and mean > 0 \
        else 1.0
    return mean, 0.5 * max(rel, 1e-3)


def _circular_mean(x):
    return float(np.angle(np.mean(np.exp(1j * x))))


def angle_drift(run, *, settle_s=0.5):
    """rad: peak-to-peak drift of ``theta_right - theta_left`` (unwrapped) over the settled
    record of a road/shop run (the settling as :func:`run_features`), or None when the run
    does not log both wheel angles."""
    if run.test == "modal" or not {"wheel_angle_left", "wheel_angle_right"} <= set(run.channels):
        return None
    t = run.time
    tail = t >= t[0] + min(settle_s, 0.25 * run.duration_s)
    d = (run.channels["wheel_angle_right"] - run.channels["wheel_angle_left"])[tail]
    return float(np.ptp(np.unwrap(d))) if d.size else 0.0


def features_of(run, vehicle, *, settle_s=0.5):
    """The features of a run as the diagnosis uses them: ``[]`` for a run it cannot use,
    ``[RunFeatures]`` for a run read as one (:func:`run_features`), or one per wheel for a
    drifting run (both wheels weighted, both angles logged, drift above
    :data:`DRIFT_SPLIT_RAD`; the module doc)."""
    if skip_reason(run) is not None:
        return []
    drift = angle_drift(run, settle_s=settle_s)
    weighted = {i.wheel for i in run.imbalance if i.mass_g > 0}
    if drift is None or drift <= DRIFT_SPLIT_RAD or weighted != {"left", "right"}:
        f = run_features(run, vehicle, settle_s=settle_s)
        return [] if f is None else [f]
    return _drifting_features(run, drift, settle_s)


def _drifting_features(run, drift, settle_s):
    """One :class:`RunFeatures` per wheel of a drifting run (two-reference tracking)."""
    settle = min(settle_s, 0.25 * run.duration_s)
    t = run.time
    tail = t >= t[0] + settle
    angles = {s: run.channels[f"wheel_angle_{s}"] for s in ("left", "right")}
    fits = {name: two_reference_fit(t, run.channels[name], angles["left"], angles["right"],
                                    orders=(1, 2), settle_s=settle)
            for name in MODEL_OUTPUTS if name in run.channels}
    first = next(iter(fits.values()))
    beat = abs(first.wheel_hz["right"] - first.wheel_hz["left"])
    note = (f"{run.name}: the wheel angles drift apart by {drift:.1f} rad over the record "
            f"(wheels at {first.wheel_hz['left']:.3f} and {first.wheel_hz['right']:.3f} Hz, "
            f"beat {beat:.4f} Hz, coherence {first.coherence:.2f}): each wheel's orders "
            "tracked on its own angle (two-reference), compared wheel by wheel")
    band = {}
    for name in fits:
        bp = _band_power(t[tail], run.channels[name][tail])
        if bp is not None:
            band[name] = bp
    run.wheel_hz_measured = first.wheel_hz["left"]
    out = []
    for side, other in (("left", "right"), ("right", "left")):
        hz = first.wheel_hz[side]
        phasors = {c: dict(fit.side(side)[0]) for c, fit in fits.items()}
        noise = {c: dict(fit.side(side)[1]) for c, fit in fits.items()}
        ref = PhaseReference(frequency_hz=hz, side=side, offset_rad=0.0, alone=True)
        out.append(RunFeatures(run=run, wheel_hz=hz, phasors=phasors, noise=noise,
                               reference=ref, band=band if side == "left" else {},
                               time=t[tail], angle=angles[side][tail],
                               warnings=[note] if side == "left" else [], wheel=side,
                               other_angle=angles[other][tail]))
    return out


def run_features(run, vehicle, *, settle_s=0.5):
    """The :class:`RunFeatures` of a run read as one (None for runs it cannot use, see
    skip_reason); a drifting run's per-wheel features: :func:`features_of`."""
    if skip_reason(run) is not None:
        return None
    if run.test == "modal":
        return _modal_features(run, settle_s)
    settle = min(settle_s, 0.25 * run.duration_s)
    t = run.time
    tail = t >= t[0] + settle
    angles = {s: run.channels[f"wheel_angle_{s}"] for s in ("left", "right")
              if f"wheel_angle_{s}" in run.channels}
    weighted = sorted({i.wheel for i in run.imbalance if i.mass_g > 0})
    warnings = []
    # theta_right - theta_left when both are logged (also on a one-rim run: an excitation
    # of the unweighted tire, e.g. a second-order run-out, is phased by it)
    both = "left" in angles and "right" in angles
    d = (angles["right"] - angles["left"])[tail] if both else None
    free_phase, offset = False, _circular_mean(d) if both else 0.0
    if len(weighted) == 1:
        side = weighted[0]
        track = side if side in angles else next(iter(angles), None)
        free_phase = side not in angles
        if free_phase and track is not None:
            warnings.append(f"{run.name}: weight on the {side} wheel, only wheel_angle_"
                            f"{track} logged: phase fitted, amplitudes compared")
    else:
        if both:
            side, track = "left", "left"
            drift = np.ptp(np.unwrap(d - offset))
            if drift > 0.5:
                warnings.append(f"{run.name}: the wheel-angle offset drifts by {drift:.2f} rad "
                                "over the record (wheels at different speeds); its mean used")
        elif angles:
            side = track = next(iter(angles))
            offset = None
            warnings.append(f"{run.name}: both wheels weighted, only wheel_angle_{side} "
                            "logged: the other wheel's phase is fitted")
        else:
            side, track, offset = "left", None, None
    if track is None:
        free_phase = True
        f0 = run.speed_mps / (2 * math.pi * vehicle.tire.rolling_radius)
        ys = [run.channels[c][tail] for c in MODEL_OUTPUTS if c in run.channels]
        f_w = _refine_frequency(t[tail], ys, f0)
        kw = {"wheel_hz": f_w}
        warnings.append(f"{run.name}: no wheel angle: wheel frequency {f_w:.3f} Hz fitted "
                        "to the record, phase fitted per run")
    else:
        kw = {"wheel_angle": angles[track]}
    phasors, noise, wheel_hz, fit = {}, {}, None, None
    for name in MODEL_OUTPUTS:
        if name not in run.channels:
            continue
        fit = order_amplitudes(t, run.channels[name], orders=(1, 2), settle_s=settle, **kw)
        wheel_hz = fit.wheel_hz
        n = max(int(np.sum(t >= fit.t_start)), 4)
        se = fit.residual_rms * math.sqrt(2.0 / n)
        phasors[name] = {k: fit[k].phasor for k in (1, 2)}
        noise[name] = {k: se for k in (1, 2)}
    run.wheel_hz_measured = wheel_hz
    ref = PhaseReference(frequency_hz=wheel_hz, side=side, offset_rad=offset,
                         free_phase=free_phase)
    angle = angles[track][tail] if track is not None else 2 * np.pi * wheel_hz * t[tail]
    band = {}
    for name in phasors:
        bp = _band_power(t[tail], run.channels[name][tail])
        if bp is not None:
            band[name] = bp
    return RunFeatures(run=run, wheel_hz=wheel_hz, phasors=phasors, noise=noise,
                       reference=ref, band=band, time=t[tail], angle=angle,
                       warnings=warnings)


def _modal_features(run, settle_s):
    settle = min(settle_s, 0.25 * run.duration_s)
    t = run.time
    f = run.shaker.frequency_hz
    tail = t >= t[0] + settle
    warnings = []
    if "shaker_force" in run.channels:
        f = _refine_frequency(t[tail], [run.channels["shaker_force"][tail]], f, rel=0.01)
    phasors, noise = {}, {}
    shaker = None
    for name in (*MODEL_OUTPUTS, "shaker_force"):
        if name not in run.channels:
            continue
        fit = order_amplitudes(t, run.channels[name], orders=(1,), wheel_hz=f,
                               settle_s=settle)
        n = max(int(np.sum(t >= fit.t_start)), 4)
        se = fit.residual_rms * math.sqrt(2.0 / n)
        if name == "shaker_force":
            shaker = fit[1].phasor
            continue
        phasors[name] = {1: fit[1].phasor, 2: 0j}
        noise[name] = {1: se, 2: se}
    if shaker is None:
        warnings.append(f"{run.name}: modal run without shaker_force: the metadata force "
                        "amplitude is used, phase fitted")
    ref = PhaseReference(frequency_hz=f, side=None, offset_rad=None, shaker_force=shaker,
                         free_phase=shaker is None, shaker_logged=shaker is not None)
    run.wheel_hz_measured = None
    return RunFeatures(run=run, wheel_hz=f, phasors=phasors, noise=noise, reference=ref,
                       time=t[tail], angle=2 * np.pi * f * t[tail], warnings=warnings)


def band_comparison(features, predictions, sensors, *, floor, band=NIBBLE_BAND_HZ):
    """Measured vs simulated band power (Welch) of every channel over road/shop runs.

    The simulated signal is the predicted order-1/2 content on the run's own angle
    history (so window leakage is the same as the measurement's) plus the sensor
    model's white noise (rms per sample, ``SensorParams``) in the band. The log rms
    ratio ``0.5 ln(P_meas / P_sim)`` is significant when above ``floor`` and three times
    the measured estimate's standard error (scatter over the Welch segments).

    Returns:
        ``{"band_hz": [lo, hi], "channels": {channel: {"measured_rms", "simulated_rms",
        "log_ratio", "noise", "significant", "runs": [names where significant]}}}``.
    """
    from nibble_drake.systems.sensors import CHANNEL_SENSORS, sensor_model

    per = {}
    partner = {(id(f.run), f.wheel): p for f, p in zip(features, predictions, strict=True)
               if f.wheel is not None}
    for feat, pred in zip(features, predictions, strict=True):
        if feat.is_modal or feat.angle is None:
            continue
        t = feat.time
        fs = (t.size - 1) / (t[-1] - t[0])
        other = None  # a drifting run's other wheel (its band sits on the left part)
        if feat.wheel is not None:
            other = partner.get((id(feat.run), "right" if feat.wheel == "left" else "left"))
            if other is None:
                continue
        for c, (p_meas, err) in feat.band.items():
            if c not in pred:
                continue
            y = sum(np.real(pred[c][k] * np.exp(1j * k * feat.angle)) for k in (1, 2))
            if other is not None:
                if c not in other:
                    continue
                y = y + sum(np.real(other[c][k] * np.exp(1j * k * feat.other_angle))
                            for k in (1, 2))
            sim = _band_power(t, y, band)
            if sim is None:
                continue
            sigma = sensor_model(CHANNEL_SENSORS[c], sensors)[3]
            p_sim = sim[0] + sigma**2 * 2 * (band[1] - band[0]) / fs
            if p_sim <= 0 or p_meas <= 0:
                continue
            per.setdefault(c, []).append((feat.run.name, p_meas, p_sim, err))
    out = {}
    for c, rows in per.items():
        lr = np.array([0.5 * math.log(m / s) for _, m, s, _ in rows])
        nz = np.array([n for *_, n in rows])
        g = float(np.sqrt(np.mean(lr**2)))
        noise = float(np.sqrt(np.mean(nz**2)))
        out[c] = {"measured_rms": round(float(np.sqrt(np.mean([m for _, m, _, _ in rows]))), 6),
                  "simulated_rms": round(float(np.sqrt(np.mean([s for _, _, s, _ in rows]))),
                                         6),
                  "log_ratio": round(g, 4), "noise": round(noise, 4),
                  "significant": bool(g > floor and g > 3 * noise),
                  "runs": [nm for (nm, *_), x, n in zip(rows, lr, nz, strict=True)
                           if abs(x) > floor and abs(x) > 3 * n]}
    return {"band_hz": list(band), "channels": out}
