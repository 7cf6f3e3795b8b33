"""Signal processing for simulated and measured runs: order tracking, harmonic fits, PSDs.

Everything here works on sampled signals ``(t, y)`` with ``t`` in seconds and ``y``
in any (SI) unit; results carry the unit of ``y``.

Phase convention (used throughout the toolkit)
----------------------------------------------
A harmonic is reported as amplitude ``A`` >= 0 and phase ``phi`` (rad, in
(-pi, pi]) of a **cosine**::

    y(t) ~ offset + A cos(2 pi f t + phi)           (harmonic_fit, reference t = 0)
    y(t) ~ offset + sum_k A_k cos(k theta(t) + phi_k)   (order_amplitudes)

where ``theta`` is the wheel angle (rad): either ``2 pi wheel_hz t`` (known
constant wheel frequency, wheel angle 0 at t = 0) or the measured unwrapped
wheel-angle signal (angle-domain order tracking, phase relative to wheel angle
0 of that signal). A signal ``A sin(k theta)`` therefore has phase ``-pi/2``.

Only the settled tail is analysed: samples with ``t >= t[0] + settle_s``.
Harmonic and order fits use an integer number of periods (wheel revolutions),
the last ones of the record, so that components at other orders do not leak.
"""

import dataclasses as dc
import math

import numpy as np
from scipy import signal as sps
from scipy.interpolate import CubicSpline

from nibble_drake.errors import InputError

__all__ = [
    "Beat",
    "Harmonic",
    "HarmonicFit",
    "OrderFit",
    "TwoReferenceOrders",
    "band_rms",
    "beat",
    "dominant_frequency",
    "envelope",
    "harmonic_fit",
    "order_amplitudes",
    "psd",
    "settled",
    "two_reference_orders",
]


@dc.dataclass(frozen=True)
class Harmonic:
    """One sinusoidal component ``amplitude * cos(2 pi frequency_hz t + phase_rad)``.

    ``amplitude`` is in the unit of the signal (zero-to-peak), ``phase_rad`` in rad.
    """

    frequency_hz: float
    amplitude: float
    phase_rad: float

    @property
    def phasor(self):
        """The complex amplitude ``amplitude * exp(1j * phase_rad)``."""
        return self.amplitude * complex(math.cos(self.phase_rad), math.sin(self.phase_rad))

    def to_dict(self):
        """Plain-dict form (for JSON)."""
        return {"frequency_hz": self.frequency_hz, "amplitude": self.amplitude,
                "phase_rad": self.phase_rad, "phase_deg": math.degrees(self.phase_rad)}


@dc.dataclass(frozen=True)
class HarmonicFit:
    """Result of :func:`harmonic_fit`: the harmonic, the offset and the fit window."""

    harmonic: Harmonic
    offset: float  # unit of y, fitted constant
    residual_rms: float  # unit of y, rms of y - fit over the window
    periods: int  # whole periods in the window (0 if not whole-period)
    t_start: float  # s
    t_end: float  # s

    @property
    def amplitude(self):
        """Zero-to-peak amplitude (unit of y)."""
        return self.harmonic.amplitude

    @property
    def phase_rad(self):
        """Cosine phase (rad) relative to t = 0."""
        return self.harmonic.phase_rad

    def to_dict(self):
        """Plain-dict form (for JSON)."""
        return {**self.harmonic.to_dict(), "offset": self.offset,
                "residual_rms": self.residual_rms, "periods": self.periods,
                "t_start_s": self.t_start, "t_end_s": self.t_end}


@dc.dataclass(frozen=True)
class OrderFit:
    """Result of :func:`order_amplitudes`.

    ``orders`` maps each wheel order k to its :class:`Harmonic` (frequency
    ``k * wheel_hz``, cosine phase relative to wheel angle 0).
    """

    orders: dict  # int -> Harmonic
    wheel_hz: float  # Hz, mean wheel rotation frequency over the window
    revolutions: int  # whole wheel revolutions analysed
    offset: float  # unit of y
    residual_rms: float  # unit of y
    method: str  # "time" (known wheel_hz) or "angle" (angle-domain tracking)
    t_start: float  # s
    t_end: float  # s

    def __getitem__(self, order):
        return self.orders[order]

    def to_dict(self):
        """Plain-dict form (for JSON); orders keyed ``"order1"``, ``"order2"``..."""
        return {"wheel_hz": self.wheel_hz, "revolutions": self.revolutions,
                "offset": self.offset, "residual_rms": self.residual_rms,
                "method": self.method, "t_start_s": self.t_start, "t_end_s": self.t_end,
                **{f"order{k}": h.to_dict() for k, h in self.orders.items()}}


# ----------------------------------------------------------------- checks
def _as_signal(t, y, name="y"):
    """Validate a sampled signal; return float arrays (t strictly increasing, finite)."""
    try:
        t = np.asarray(t, dtype=float).ravel()
        y = np.asarray(y, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected arrays of numbers") from None
    if t.size != y.size:
        raise InputError(f"{name}: time has {t.size} samples but the signal has {y.size}")
    if t.size < 4:
        raise InputError(f"{name}: expected at least 4 samples, got {t.size}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise InputError(f"{name}: time and signal must be finite (NaN or inf found)")
    if np.any(np.diff(t) <= 0):
        raise InputError(f"{name}: time must be strictly increasing")
    return t, y


def _settle_mask(t, settle_s, name):
    try:
        settle_s = float(settle_s)
    except (TypeError, ValueError):
        raise InputError(f"settle_s: expected a number of seconds, got {settle_s!r}") from None
    if not math.isfinite(settle_s) or settle_s < 0:
        raise InputError(f"settle_s: expected a finite value >= 0, got {settle_s}")
    mask = t >= t[0] + settle_s - 1e-12
    if np.count_nonzero(mask) < 4:
        raise InputError(f"settle_s: {settle_s:g} s leaves fewer than 4 samples of {name} "
                         f"(record is {t[-1] - t[0]:g} s long)")
    return mask


def settled(t, y, settle_s=0.0, *, name="y"):
    """The settled tail ``(t, y)`` with ``t >= t[0] + settle_s`` (validated arrays)."""
    t, y = _as_signal(t, y, name)
    mask = _settle_mask(t, settle_s, name)
    return t[mask], y[mask]


def _phase(c, s):
    """Amplitude and cosine phase of ``c cos(x) + s sin(x)`` = A cos(x + phi)."""
    return math.hypot(c, s), math.atan2(-s, c)


def _lstsq_harmonics(x, y, multipliers):
    """Fit y ~ c0 + sum_k (a_k cos(m_k x) + b_k sin(m_k x)); return (c0, [(a,b)], resid)."""
    columns = [np.ones_like(x)]
    for m in multipliers:
        columns += [np.cos(m * x), np.sin(m * x)]
    basis = np.column_stack(columns)
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    resid = y - basis @ coef
    pairs = [(coef[1 + 2 * i], coef[2 + 2 * i]) for i in range(len(multipliers))]
    return float(coef[0]), pairs, float(np.sqrt(np.mean(resid ** 2)))


def _check_positive(value, option):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{option}: expected a number, got {value!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{option}: expected a finite value > 0, got {value}")
    return value


def _check_orders(orders):
    try:
        orders = tuple(int(k) for k in orders)
    except (TypeError, ValueError):
        raise InputError(f"orders: expected positive integers, got {orders!r}") from None
    if not orders or any(k < 1 for k in orders) or len(set(orders)) != len(orders):
        raise InputError(f"orders: expected distinct positive integers, got {orders!r}")
    return orders


# ------------------------------------------------------------ harmonic fit
def harmonic_fit(t, y, freq_hz, *, settle_s=0.0, whole_periods=True, harmonics=1):
    """First-harmonic least-squares fit at a known frequency (steady-state sine tests).

    Fits ``y ~ offset + A cos(2 pi freq_hz t + phi)`` on the settled tail; with
    ``whole_periods`` the window is the last whole number of periods of the tail
    (so other harmonics of ``freq_hz`` hardly bias the fit: the window is whole
    to within one sample). ``harmonics = n`` fits harmonics 1..n jointly, which
    removes that residual leakage when the response is distorted; only the
    first is returned.

    Args:
        t: sample times, s (strictly increasing).
        y: signal, any unit.
        freq_hz: the known excitation frequency, Hz.
        settle_s: seconds from the start of the record to discard.
        whole_periods: restrict the window to an integer number of periods.
        harmonics: number of harmonics fitted jointly (>= 1).

    Returns:
        :class:`HarmonicFit` (amplitude in the unit of y; phase in rad, cosine
        reference at t = 0).
    """
    freq_hz = _check_positive(freq_hz, "freq_hz")
    if isinstance(harmonics, bool) or not isinstance(harmonics, int | np.integer) \
            or harmonics < 1:
        raise InputError(f"harmonics: expected an integer >= 1, got {harmonics!r}")
    n_harm = tuple(range(1, int(harmonics) + 1))
    t, y = settled(t, y, settle_s)
    periods = 0
    if whole_periods:
        periods = int(math.floor((t[-1] - t[0]) * freq_hz + 1e-9))
        if periods < 1:
            raise InputError(f"freq_hz: the settled window ({t[-1] - t[0]:g} s) is shorter "
                             f"than one period of {freq_hz:g} Hz")
        keep = t >= t[-1] - periods / freq_hz - 1e-12
        t, y = t[keep], y[keep]
    offset, pairs, resid = _lstsq_harmonics(2 * math.pi * freq_hz * t, y,
                                            [float(k) for k in n_harm])
    a, b = pairs[0]
    amp, phase = _phase(a, b)
    return HarmonicFit(Harmonic(freq_hz, amp, phase), offset, resid, periods,
                       float(t[0]), float(t[-1]))


# ---------------------------------------------------------- order tracking
def order_amplitudes(t, y, *, wheel_hz=None, wheel_angle=None, orders=(1, 2), settle_s=0.0,
                     samples_per_rev=None):
    """Amplitude and phase of wheel orders on the settled tail of a run.

    Two methods:

    * ``wheel_hz`` given (constant, known wheel rotation frequency, Hz): least-
      squares fit of cos/sin at ``k * wheel_hz`` (plus a constant) over the last
      whole number of wheel revolutions of the tail. Wheel angle is
      ``2 pi wheel_hz t`` (0 at t = 0).
    * ``wheel_angle`` given (unwrapped wheel angle, rad, sampled at ``t``;
      increasing or decreasing): angle-domain order tracking. The tail is cut to
      a whole number of revolutions, ``y`` is resampled to a uniform wheel-angle
      grid by cubic-spline interpolation in angle, and cos/sin of ``k theta`` are
      fitted there, so slow speed variation (jitter) does not smear the orders.
      Phase is relative to wheel angle 0 of the given signal; the wheel
      frequency reported is the mean over the window.

    Args:
        t: sample times, s.
        y: response signal (any unit).
        wheel_hz: known wheel frequency, Hz (exclusive with ``wheel_angle``).
        wheel_angle: unwrapped wheel angle, rad (exclusive with ``wheel_hz``).
        orders: wheel orders to extract (positive integers).
        settle_s: seconds from the start of the record to discard.
        samples_per_rev: angle-grid resolution for tracking (default: at least
            the time-domain density, at least 64 and 8 x the highest order).

    Returns:
        :class:`OrderFit`; ``fit[1].amplitude`` is the first-order amplitude.
    """
    orders = _check_orders(orders)
    if (wheel_hz is None) == (wheel_angle is None):
        raise InputError("order_amplitudes: give exactly one of wheel_hz or wheel_angle")
    t, y = _as_signal(t, y)
    mask = _settle_mask(t, settle_s, "y")
    if wheel_hz is not None:
        wheel_hz = _check_positive(wheel_hz, "wheel_hz")
        t, y = t[mask], y[mask]
        revs = int(math.floor((t[-1] - t[0]) * wheel_hz + 1e-9))
        if revs < 1:
            raise InputError(f"wheel_hz: the settled window ({t[-1] - t[0]:g} s) is shorter "
                             f"than one wheel revolution at {wheel_hz:g} Hz")
        keep = t >= t[-1] - revs / wheel_hz - 1e-12
        t, y = t[keep], y[keep]
        offset, pairs, resid = _lstsq_harmonics(2 * math.pi * wheel_hz * t, y,
                                                [float(k) for k in orders])
        method = "time"
    else:
        _, theta = _as_signal(t, wheel_angle, "wheel_angle")
        theta, t, y = theta[mask], t[mask], y[mask]
        step = np.diff(theta)
        sign = 1.0 if theta[-1] >= theta[0] else -1.0
        if np.any(sign * step <= 0):
            raise InputError("wheel_angle: expected a strictly monotonic unwrapped angle (rad) "
                             "over the settled window")
        phi = sign * theta  # increasing
        revs = int(math.floor((phi[-1] - phi[0]) / (2 * math.pi) + 1e-9))
        if revs < 1:
            raise InputError("wheel_angle: the settled window covers less than one wheel "
                             "revolution")
        if samples_per_rev is None:
            density = t.size / ((phi[-1] - phi[0]) / (2 * math.pi))
            samples_per_rev = max(64, 8 * max(orders), int(math.ceil(density)))
        samples_per_rev = int(samples_per_rev)
        if samples_per_rev < 2 * max(orders) + 2:
            raise InputError(f"samples_per_rev: expected > 2 x the highest order, got "
                             f"{samples_per_rev}")
        phi_end = phi[-1]
        n = revs * samples_per_rev
        grid = phi_end - 2 * math.pi * revs + (2 * math.pi / samples_per_rev) * np.arange(n)
        y_grid = CubicSpline(phi, y)(grid)
        # Fit in the signal's own angle: theta = sign * phi.
        offset, pairs, resid = _lstsq_harmonics(sign * grid, y_grid,
                                                [float(k) for k in orders])
        t_of = np.interp([grid[0], phi_end], phi, t)
        wheel_hz = revs / (t_of[1] - t_of[0])
        keep = t >= t_of[0] - 1e-12
        t = t[keep]
        method = "angle"
    result = {}
    for k, (a, b) in zip(orders, pairs, strict=True):
        amp, phase = _phase(a, b)
        result[k] = Harmonic(float(k * wheel_hz), amp, phase)
    return OrderFit(result, float(wheel_hz), revs, offset, resid, method,
                    float(t[0]), float(t[-1]))


# -------------------------------------------------------------------- PSD
DEFAULT_RESOLUTION_HZ = 0.25
"""Default PSD frequency resolution (Hz): Welch segments of ``fs / 0.25`` samples."""


def _uniform(t, y):
    """Sample rate and samples on a uniform grid (cubic-spline resampling if jittery)."""
    dt = np.diff(t)
    mean = (t[-1] - t[0]) / (t.size - 1)
    if np.max(np.abs(dt - mean)) > 1e-6 * mean:
        grid = t[0] + mean * np.arange(t.size)
        grid[-1] = min(grid[-1], t[-1])
        y = CubicSpline(t, y)(grid)
    return 1.0 / mean, y


def psd(t, y, *, resolution_hz=DEFAULT_RESOLUTION_HZ, settle_s=0.0, overlap=0.5):
    """One-sided power spectral density of the settled tail (Welch, Hann window).

    Segments of ``nperseg = round(fs / resolution_hz)`` samples (fewer if the
    tail is shorter: then the resolution is ``fs / len(tail)``), 50% overlap,
    constant detrend, ``scaling="density"``: the integral of the PSD over
    frequency equals the variance of the signal (Parseval).

    Jittery time stamps are accepted: the samples are then resampled (cubic
    spline) to a uniform grid at the mean rate.

    Args:
        t: sample times, s.
        y: signal, unit U.
        resolution_hz: bin spacing (Hz) of the estimate; the Hann main lobe is
            4 bins wide (+-2 bins), the -3 dB bandwidth 1.5 bins.
        settle_s: seconds from the start of the record to discard.
        overlap: segment overlap fraction in [0, 1).

    Returns:
        ``(f_hz, pxx)``: frequencies (Hz) and PSD (U^2/Hz).
    """
    t, y = settled(t, y, settle_s)
    fs, y = _uniform(t, y)
    resolution_hz = _check_positive(resolution_hz, "resolution_hz")
    if not 0.0 <= float(overlap) < 1.0:
        raise InputError(f"overlap: expected 0 <= overlap < 1, got {overlap}")
    nperseg = int(min(t.size, max(8, round(fs / resolution_hz))))
    noverlap = int(math.floor(overlap * nperseg))
    f, pxx = sps.welch(y, fs=fs, window="hann", nperseg=nperseg, noverlap=noverlap,
                       detrend="constant", scaling="density", return_onesided=True)
    return f, pxx


def _band_mask(f, low_hz, high_hz):
    low = 0.0 if low_hz is None else float(low_hz)
    high = math.inf if high_hz is None else float(high_hz)
    if not (math.isfinite(low) and low >= 0 and high > low):
        raise InputError(f"band: expected 0 <= low_hz < high_hz, got {low_hz}, {high_hz}")
    mask = (f >= low) & (f <= high)
    if not np.any(mask):
        raise InputError(f"band: no PSD bin between {low:g} and {high:g} Hz")
    return mask


def band_rms(t, y, *, low_hz=None, high_hz=None, **psd_options):
    """RMS of the settled signal within a frequency band (from :func:`psd`).

    ``sqrt(sum PSD df)`` over the bins with ``low_hz <= f <= high_hz`` (None:
    open end). A sine of amplitude A inside the band (at least 2 bins from
    its edges) gives ``A / sqrt(2)``. Unit of y.
    """
    f, pxx = psd(t, y, **psd_options)
    mask = _band_mask(f, low_hz, high_hz)
    df = f[1] - f[0]
    return float(math.sqrt(np.sum(pxx[mask]) * df))


def dominant_frequency(t, y, *, low_hz=None, high_hz=None, **psd_options):
    """Frequency (Hz) of the largest PSD peak in a band, refined between bins.

    The peak bin and its neighbours are interpolated by a parabola in log PSD
    (exact for a Gaussian-shaped lobe; for the Hann window the error is below
    about 5% of the resolution for a clean tone).
    """
    f, pxx = psd(t, y, **psd_options)
    mask = _band_mask(f, low_hz, high_hz)
    idx = np.flatnonzero(mask)
    i = int(idx[np.argmax(pxx[idx])])
    if 0 < i < f.size - 1 and np.all(pxx[i - 1:i + 2] > 0):
        a, b, c = np.log(pxx[i - 1:i + 2])
        denom = a - 2 * b + c
        shift = 0.5 * (a - c) / denom if denom < 0 else 0.0
        return float(f[i] + np.clip(shift, -0.5, 0.5) * (f[1] - f[0]))
    return float(f[i])


# ------------------------------------------------------------------ beats
@dc.dataclass(frozen=True)
class Beat:
    """The beat of a signal made of two close tones (two wheels rolling at their own rates).

    Attributes:
        frequency_hz: Hz, the envelope's frequency |f_1 - f_2|, fitted to the squared
            envelope (for two tones exactly ``c0 + c1 cos(2 pi f_beat t + phase)``).
        maximum, minimum: the envelope's extremes over the analysed window (unit of the
            signal, zero-to-peak; :func:`envelope`).
        fit_maximum, fit_minimum: the same from the fit, sqrt(c0 +- |c1|).
        time: s, the analysed window's samples; envelope: the envelope there.
        band_hz: (low, high) of the band the envelope is taken of, Hz.
    """

    frequency_hz: float
    maximum: float
    minimum: float
    fit_maximum: float
    fit_minimum: float
    time: np.ndarray
    envelope: np.ndarray
    band_hz: tuple

    @property
    def periods(self):
        """Beat periods the analysed window covers."""
        return float((self.time[-1] - self.time[0]) * self.frequency_hz)


def envelope(t, y, *, low_hz, high_hz, settle_s=0.0, edge_s=1.0):
    """(time s, envelope) of the part of ``y`` in [low_hz, high_hz]: complex demodulation at
    the band's centre and a zero-phase 4th-order Butterworth low pass at its half width
    (the analytic signal of the band, without the FFT Hilbert transform's end ringing),
    envelope = 2 |low-passed|, in the unit of ``y``, on the settled samples with ``edge_s``
    trimmed at both ends (filter transients). Uniformly sampled signals only."""
    t, y = settled(t, y, settle_s)
    _check_positive(low_hz, "low_hz")
    fs = 1.0 / float(np.median(np.diff(t)))
    if not low_hz < high_hz < 0.5 * fs:
        raise InputError(f"envelope: expected low_hz < high_hz < Nyquist ({0.5 * fs:g} Hz), "
                         f"got {low_hz:g}, {high_hz:g}")
    if np.max(np.abs(np.diff(t) - 1.0 / fs)) > 1e-6 / fs:
        raise InputError("envelope: expected uniformly sampled times")
    centre, half = 0.5 * (low_hz + high_hz), 0.5 * (high_hz - low_hz)
    sos = sps.butter(4, half, btype="lowpass", fs=fs, output="sos")
    base = (y - np.mean(y)) * np.exp(-2j * np.pi * centre * (t - t[0]))
    pad = min(base.size - 1, int(round(3.0 * fs / half)))  # even extension: no step in the mean

    def low_pass(x):
        return sps.sosfiltfilt(sos, x, padtype="even", padlen=pad)

    env = 2.0 * np.abs(low_pass(base.real) + 1j * low_pass(base.imag))
    keep = (t >= t[0] + edge_s) & (t <= t[-1] - edge_s)
    if np.count_nonzero(keep) < 16:
        raise InputError(f"envelope: the record ({t[-1] - t[0]:g} s after settling) is too "
                         f"short for {edge_s:g} s trimmed at each end")
    return t[keep], env[keep]


def beat(t, y, *, center_hz, half_band_hz=2.0, settle_s=0.0, edge_s=1.0, min_hz=None):
    """The beat of ``y`` around ``center_hz`` (:class:`Beat`): the envelope (:func:`envelope`
    of the band center +- half_band_hz) and the frequency that fits its square best,
    ``E^2 ~ c0 + c1 cos(2 pi f t) + s1 sin(2 pi f t)`` (least squares in c0, c1, s1 at each
    f; f searched between ``min_hz`` (default half a period over the window) and the
    half band, then refined). A window of at least one beat period is expected."""
    from scipy.optimize import minimize_scalar

    te, env = envelope(t, y, low_hz=center_hz - half_band_hz, high_hz=center_hz + half_band_hz,
                       settle_s=settle_s, edge_s=edge_s)
    span = te[-1] - te[0]
    e2 = env * env
    x = te - te[0]
    lo = 0.5 / span if min_hz is None else float(min_hz)

    def fit(f):
        a = np.column_stack([np.ones_like(x), np.cos(2 * np.pi * f * x),
                             np.sin(2 * np.pi * f * x)])
        coef, *_ = np.linalg.lstsq(a, e2, rcond=None)
        return float(np.sum((a @ coef - e2) ** 2)), coef

    grid = np.geomspace(lo, half_band_hz, 400)
    res = [fit(f)[0] for f in grid]
    k = int(np.argmin(res))
    best = minimize_scalar(lambda f: fit(f)[0], bounds=(grid[max(k - 1, 0)],
                                                        grid[min(k + 1, grid.size - 1)]),
                           method="bounded", options={"xatol": 1e-9})
    f_beat = float(best.x)
    _, (c0, c1, s1) = fit(f_beat)
    r = math.hypot(c1, s1)
    return Beat(frequency_hz=f_beat, maximum=float(np.max(env)), minimum=float(np.min(env)),
                fit_maximum=math.sqrt(max(c0 + r, 0.0)), fit_minimum=math.sqrt(max(c0 - r, 0.0)),
                time=te, envelope=env, band_hz=(center_hz - half_band_hz,
                                                center_hz + half_band_hz))


@dc.dataclass(frozen=True)
class TwoReferenceOrders:
    """Each wheel's order on one channel, window by window (two-reference order tracking).

    Attributes:
        order: the wheel order fitted. time_s: window centres, s.
        left, right: complex phasors per window, ``A e^{i phi}`` of ``A cos(order theta_side
            + phi)`` (unit of the signal; theta each wheel's own angle, rad).
        condition: per window, the condition number of the least-squares problem (large
            when the window is short against the beat period: the two orders then cannot be
            told apart).
    """

    order: int
    time_s: np.ndarray
    left: np.ndarray
    right: np.ndarray
    condition: np.ndarray


def wheel_angles(t, wheel_angle_left, wheel_angle_right):
    """The two wheels' measured angles (rad) as arrays, checked against the samples ``t``."""
    out = [np.asarray(a, dtype=float) for a in (wheel_angle_left, wheel_angle_right)]
    for name, a in zip(("wheel_angle_left", "wheel_angle_right"), out, strict=True):
        if a.shape != np.shape(t) or not np.all(np.isfinite(a)):
            raise InputError(f"{name}: expected finite samples, one per time sample")
    return out


def two_reference_design(angles, orders):
    """Two-reference columns: a constant, then per wheel angle and order k cos, sin(k theta)."""
    return np.column_stack([np.ones(np.size(angles[0]))] + [
        f(k * a) for a in angles for k in orders for f in (np.cos, np.sin)])


def two_reference_orders(t, y, wheel_angle_left, wheel_angle_right, *, window_s, order=1,
                         settle_s=0.0, step_s=None):
    """Two-reference order tracking of one channel: per window (``window_s`` long, every
    ``step_s``, default half a window), least squares of ``y ~ c + sum_side (a cos(order
    theta_side) + b sin(order theta_side))`` with each wheel's own measured angle (rad), so
    that two wheels at their own rates are separated (their orders beat on one channel).
    The window should cover a good part of a beat period (1 / |f_L - f_R|): the fit's
    ``condition`` says how well the two are told apart. Returns :class:`TwoReferenceOrders`.
    """
    t, y = _as_signal(t, y)
    angles = wheel_angles(t, wheel_angle_left, wheel_angle_right)
    _check_positive(window_s, "window_s")
    if int(order) != order or order < 1:
        raise InputError(f"order: expected a positive integer, got {order!r}")
    step = 0.5 * window_s if step_s is None else float(step_s)
    _check_positive(step, "step_s")
    keep = _settle_mask(t, settle_s, "y")
    t, y = t[keep], y[keep]
    angles = [a[keep] for a in angles]
    if t[-1] - t[0] < window_s:
        raise InputError(f"window_s: {window_s:g} s is longer than the settled record "
                         f"({t[-1] - t[0]:g} s)")
    centres, left, right, cond = [], [], [], []
    start = t[0]
    while start + window_s <= t[-1] + 1e-12:
        m = (t >= start) & (t <= start + window_s)
        A = two_reference_design([a[m] for a in angles], (int(order),))
        coef, *_ = np.linalg.lstsq(A, y[m], rcond=None)
        # a cos + b sin = A cos(theta + phi) with A e^{i phi} = a - i b
        left.append(complex(coef[1], -coef[2]))
        right.append(complex(coef[3], -coef[4]))
        cond.append(float(np.linalg.cond(A)))
        centres.append(start + 0.5 * window_s)
        start += step
    return TwoReferenceOrders(order=int(order), time_s=np.array(centres), left=np.array(left),
                              right=np.array(right), condition=np.array(cond))

