"""Sensor models of the thesis's instrumentation (Appendix D, after Ayglon).

"The in-house custom-built sensors had a bandwidth of 0 to 50 Hz and cut-off
with second order low pass filters for the accelerometers and third order low
pass filtering for the rate gyros." The filter family is not stated; we assume
**Butterworth** (maximally flat, -3 dB at the bandwidth, the usual choice for
anti-aliasing sensor electronics). The tie-rod strain gauges are assumed to be
filtered like the accelerometers and carry a calibration gain.

A sensor maps the true physical quantity (the *measurand*, SI) to the logged
*measurement* (SI)::

    measurement = gain * H_lp(s) [measurand] + offset + noise

with ``H_lp`` the Butterworth low pass of the kind's order (DC gain 1). Three
views of the same model:

* :func:`AddSensor`: a Drake Diagram (an ``AffineSystem`` built from the filter's
  state-space, wrapped so its ports are named ``measurand`` and
  ``measurement``); scalar-convertible to AutoDiffXd and Expression. The Drake
  model is deterministic (no noise; add noise offline with :func:`apply_sensor`).
* :func:`apply_sensor`: the same filter, gain, offset and optional white noise
  applied to a uniformly sampled array (the continuous filter solved exactly for
  the cubic-spline interpolant of the samples, so the result matches the Drake
  system to O((omega h)^4)).
* :func:`frequency_response`: the complex response ``gain * H_lp(j 2 pi f)``,
  to correct or compare amplitudes and phases.

Sensor kinds (``SENSOR_KINDS``) and which :class:`~nibble_drake.params.SensorParams`
fields they use:

==================  ===============================  ============  ==================
kind                filter order                     gain          noise rms
==================  ===============================  ============  ==================
accelerometer       accelerometer_filter_order       1             accel_noise_rms
sw_accelerometer    accelerometer_filter_order       1             sw_accel_noise_rms
rate_gyro           gyro_filter_order                1             gyro_noise_rms
strain_gauge        strain_gauge_filter_order        strain_gauge  force_noise_rms
                                                     _gain
load_cell           0 (wide band, shaker load cell)  1             force_noise_rms
encoder             0 (wheel phase sensor)           1             0
==================  ===============================  ============  ==================

``CHANNEL_SENSORS`` maps each measured-run channel name (docs/measured-data.md)
to its kind.
"""

import math

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import AffineSystem
from scipy import signal as sps
from scipy.interpolate import CubicSpline
from scipy.linalg import expm

from nibble_drake.errors import InputError
from nibble_drake.params import SensorParams

__all__ = [
    "CHANNEL_SENSORS",
    "SENSOR_KINDS",
    "AddSensor",
    "apply_sensor",
    "butterworth_state_space",
    "correct_harmonic",
    "frequency_response",
    "sensor_model",
]

SENSOR_KINDS = ("accelerometer", "sw_accelerometer", "rate_gyro", "strain_gauge",
                "load_cell", "encoder")

CHANNEL_SENSORS = {
    # The steering-wheel "tangential acceleration" (App. D) is an accelerometer
    # on the rim, reported as angular acceleration.
    "sw_angular_acceleration": "sw_accelerometer",
    "sw_angular_rate": "rate_gyro",
    "pinion_angular_rate": "rate_gyro",
    "tie_rod_force_left": "strain_gauge",
    "tie_rod_force_right": "strain_gauge",
    "rack_acceleration": "accelerometer",
    "rack_housing_acceleration": "accelerometer",
    "uca_acceleration_x": "accelerometer",
    "uca_acceleration_y": "accelerometer",
    "lca_acceleration_x": "accelerometer",
    "lca_acceleration_y": "accelerometer",
    "knuckle_yaw_rate": "rate_gyro",
    "wheel_angle_left": "encoder",
    "wheel_angle_right": "encoder",
    "shaker_force": "load_cell",
}


def sensor_model(kind, params=None):
    """``(order, cutoff_hz, gain, noise_rms)`` of a sensor kind under ``params``.

    Args:
        kind: one of :data:`SENSOR_KINDS`.
        params: :class:`SensorParams` (default: the built-in F-150 instrumentation).
    """
    p = SensorParams() if params is None else params
    table = {
        "accelerometer": (p.accelerometer_filter_order, 1.0, p.accel_noise_rms),
        "sw_accelerometer": (p.accelerometer_filter_order, 1.0, p.sw_accel_noise_rms),
        "rate_gyro": (p.gyro_filter_order, 1.0, p.gyro_noise_rms),
        "strain_gauge": (p.strain_gauge_filter_order, p.strain_gauge_gain, p.force_noise_rms),
        "load_cell": (0, 1.0, p.force_noise_rms),
        "encoder": (0, 1.0, 0.0),
    }
    if kind not in table:
        raise InputError(f"sensor kind: expected one of {', '.join(SENSOR_KINDS)}, "
                         f"got {kind!r}")
    order, gain, noise = table[kind]
    return int(order), float(p.bandwidth_hz), float(gain), float(noise)


def butterworth_state_space(order, cutoff_hz):
    """A well-scaled state-space ``(A, B, C, D)`` of an analog Butterworth low pass.

    DC gain 1, -3 dB at ``cutoff_hz``. Built as a cascade of sections (a first-
    order section if the order is odd, then second-order sections with damping
    ratios ``sin((2k - 1) pi / (2 order))``); each second-order section's states
    are its output and its output rate divided by the cut-off angular frequency,
    so every state has the unit of the input. Order 0 is a unit gain (no state).
    """
    order = int(order)
    wc = 2 * math.pi * float(cutoff_hz)
    if order < 0 or not wc > 0:
        raise InputError(f"filter: expected order >= 0 and cutoff > 0, got {order}, "
                         f"{cutoff_hz}")
    if order == 0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1))
    blocks = []  # (A_i, B_i, C_i) of each section, SISO
    if order % 2:
        blocks.append((np.array([[-wc]]), np.array([[wc]]), np.array([[1.0]])))
    for k in range(1, order // 2 + 1):
        zeta = math.sin((2 * k - 1) * math.pi / (2 * order))
        blocks.append((np.array([[0.0, wc], [-wc, -2 * zeta * wc]]),
                       np.array([[0.0], [wc]]), np.array([[1.0, 0.0]])))
    n = sum(b[0].shape[0] for b in blocks)
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    C_prev = None
    i = 0
    for Ai, Bi, Ci in blocks:
        m = Ai.shape[0]
        A[i:i + m, i:i + m] = Ai
        if C_prev is None:
            B[i:i + m] = Bi
        else:  # this section's input is the previous section's output
            A[i:i + m, :i] = Bi @ C_prev
        C_prev = np.zeros((1, i + m))
        C_prev[:, i:i + m] = Ci
        i += m
    C = C_prev
    return A, B, C, np.zeros((1, 1))


def _sensor_ss(kind, params):
    order, cutoff, gain, _ = sensor_model(kind, params)
    A, B, C, D = butterworth_state_space(order, cutoff)
    return A, B, gain * C, gain * D


def frequency_response(kind, params=None, freq_hz=None):
    """Complex response ``measurement / measurand`` of a sensor at ``freq_hz`` (Hz).

    Includes the kind's gain; offset and noise do not enter. Returns a complex
    numpy array shaped like ``freq_hz``.
    """
    A, B, C, D = _sensor_ss(kind, params)
    f = np.asarray(freq_hz, dtype=float)
    if not np.all(np.isfinite(f)) or np.any(f < 0):
        raise InputError("freq_hz: expected finite frequencies >= 0")
    out = np.empty(f.shape, dtype=complex)
    eye = np.eye(A.shape[0])
    for idx, fi in np.ndenumerate(f):
        s = 2j * math.pi * fi
        h = D[0, 0]
        if A.shape[0]:
            h = h + (C @ np.linalg.solve(s * eye - A, B))[0, 0]
        out[idx] = h
    return out


def correct_harmonic(harmonic, kind, params=None):
    """The measurand's harmonic from a measured one: divide by the sensor response.

    Args:
        harmonic: a :class:`nibble_drake.analysis.signals.Harmonic` of the
            measurement (amplitude SI, cosine phase rad).
        kind: the sensor kind that measured it.
        params: :class:`SensorParams` (default: built-in).

    Returns:
        A new ``Harmonic`` with amplitude ``/ |H|`` and phase ``- arg H`` at the
        harmonic's frequency.
    """
    from nibble_drake.analysis.signals import Harmonic

    h = complex(frequency_response(kind, params, [harmonic.frequency_hz])[0])
    if abs(h) == 0:
        raise InputError(f"sensor {kind}: zero response at {harmonic.frequency_hz:g} Hz")
    phase = math.atan2(math.sin(harmonic.phase_rad - np.angle(h)),
                       math.cos(harmonic.phase_rad - np.angle(h)))
    return Harmonic(harmonic.frequency_hz, harmonic.amplitude / abs(h), phase)


def AddSensor(builder, kind, params=None, name=None, *, offset=0.0):
    """Add a sensor (a small Diagram) to ``builder`` and return it.

    Ports: input ``measurand`` (size 1, the true quantity, SI) and output
    ``measurement`` (size 1, SI: filtered, times the gain, plus ``offset``).
    The output depends on the input only through the filter state (no direct
    feedthrough) when the filter order is >= 1. The initial filter state is
    zero (set it in the context for another start).

    Args:
        builder: a ``DiagramBuilder``.
        kind: one of :data:`SENSOR_KINDS`.
        params: :class:`SensorParams` (default: built-in).
        name: system name in the builder (default: the kind).
        offset: constant offset of the measurement, SI unit of the measurand.
    """
    A, B, C, D = _sensor_ss(kind, params)
    n = A.shape[0]
    inner = DiagramBuilder()
    filt = inner.AddNamedSystem(f"{kind}_filter",
                                AffineSystem(A, B, np.zeros(n), C, D, np.array([float(offset)])))
    inner.ExportInput(filt.get_input_port(), "measurand")
    inner.ExportOutput(filt.get_output_port(), "measurement")
    diagram = inner.Build()
    diagram.set_name(name or kind)
    return builder.AddSystem(diagram)


def _propagate_spline_input(A, B, C, D, t, y, x0):
    """Solve x' = A x + B u exactly for u = the cubic spline through the samples.

    On each (uniform) interval the spline is a cubic, so with its value and
    first three derivatives at the interval start, v_k, the state advances as
    x_{k+1} = Phi x_k + Gamma v_k (Phi, Gamma from one matrix exponential of
    the system augmented by the polynomial's shift matrix). The recursion is
    run in the eigenbasis of Phi (distinct Butterworth poles) with lfilter.
    """
    n = A.shape[0]
    h = (t[-1] - t[0]) / (t.size - 1)
    spline = CubicSpline(t - t[0], y)
    c = spline.c  # (4, N-1): c[3 - i] multiplies tau^i
    v = np.stack([c[3], c[2], 2.0 * c[1], 6.0 * c[0]], axis=1)  # (N-1, 4)
    aug = np.zeros((n + 4, n + 4))
    aug[:n, :n] = A
    aug[:n, n] = B[:, 0]
    aug[n:n + 3, n + 1:n + 4] = np.eye(3)
    big = expm(aug * h)
    phi, gamma = big[:n, :n], big[:n, n:]
    lam, vec = np.linalg.eig(phi)
    forcing = np.linalg.solve(vec, (v @ gamma.T).T)  # (n, N-1), eigen-coordinates
    z0 = np.linalg.solve(vec, x0.astype(complex))
    z = np.empty((n, t.size), dtype=complex)
    z[:, 0] = z0
    for i in range(n):
        z[i, 1:], _ = sps.lfilter([1.0], [1.0, -lam[i]], forcing[i], zi=[lam[i] * z0[i]])
    x = (vec @ z).real
    return (C @ x)[0] + D[0, 0] * y


def apply_sensor(t, y, kind, params=None, rng=None, *, offset=0.0, initial="steady"):
    """Apply a sensor model to a uniformly sampled true signal.

    Args:
        t: sample times, s (uniform to 1e-6 relative).
        y: the measurand at ``t`` (SI).
        kind: one of :data:`SENSOR_KINDS`.
        params: :class:`SensorParams` (default: built-in).
        rng: a ``numpy.random.Generator`` for white Gaussian noise of the kind's
            rms (added after the filter); None: no noise.
        offset: constant offset added to the measurement (SI).
        initial: ``"steady"`` (filter starts at rest at ``y[0]``, no start-up
            transient) or ``"zero"`` (zero state, like the Drake system).

    Returns:
        The measurement at ``t`` (numpy array, SI).
    """
    t = np.asarray(t, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if t.size != y.size or t.size < 2:
        raise InputError(f"apply_sensor: time ({t.size}) and signal ({y.size}) must have the "
                         "same length >= 2")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise InputError("apply_sensor: time and signal must be finite")
    dt = np.diff(t)
    if np.any(dt <= 0) or np.ptp(dt) > 1e-6 * np.mean(dt):
        raise InputError("apply_sensor: time must be uniformly sampled and increasing")
    if initial not in ("steady", "zero"):
        raise InputError(f"initial: expected 'steady' or 'zero', got {initial!r}")
    A, B, C, D = _sensor_ss(kind, params)
    _, _, _, noise_rms = sensor_model(kind, params)
    if A.shape[0] == 0:
        out = D[0, 0] * y
    else:
        x0 = np.zeros(A.shape[0])
        if initial == "steady":
            x0 = -np.linalg.solve(A, B[:, 0] * y[0])
        out = _propagate_spline_input(A, B, C, D, t, y, x0)
    out = out + float(offset)
    if rng is not None and noise_rms > 0:
        out = out + rng.normal(0.0, noise_rms, size=out.size)
    return out
