"""Cheap stand-in case functions for the study machinery (tests, demos, benchmarks).

They share the integrated vehicle model's calling shape (keyword parameters in, a dict of
floats out) without its cost, so executors, the result store and resume can be exercised
and timed on their own. Importable by worker processes and Dask workers.
"""

import math
import os
import signal
import time

import numpy as np

from nibble_drake.errors import SimulationError

MPH = 0.44704  # m/s per mph
GRAM = 1e-3  # kg per g


def two_dof_response(*, speed_mph, imbalance_g, tire_radius_m=0.40, imbalance_radius_m=0.23,
                     m1_kg=60.0, m2_kg=20.0, k1_n_m=1.6e5, k2_n_m=1.6e5, c1_n_s_m=150.0,
                     c2_n_s_m=60.0, sleep_s=0.0, counter_file=None):
    """Steady forced response of a 2-DOF chain (ground-k1-m1-k2-m2) to a wheel imbalance.

    The imbalance ``imbalance_g`` (g) at ``imbalance_radius_m`` on a wheel rolling at
    ``speed_mph`` gives a force of amplitude m r w^2 on mass 1 at the wheel frequency
    w = v / tire_radius_m. Mass 2 is the stand-in for the steering system.

    Returns:
        ``{"wheel_frequency_hz", "force_n", "x1_m", "x2_m", "a2_m_s2", "phase2_rad"}``:
        amplitudes of the first harmonic (SI).

    ``sleep_s`` makes the case slow; ``counter_file`` gets one line per evaluation (so
    tests can count which cases ran, across processes).
    """
    if counter_file is not None:
        fd = os.open(counter_file, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, f"{speed_mph!r} {imbalance_g!r}\n".encode())
        finally:
            os.close(fd)
    if sleep_s:
        time.sleep(sleep_s)
    omega = speed_mph * MPH / tire_radius_m
    force = imbalance_g * GRAM * imbalance_radius_m * omega**2
    m = np.diag([m1_kg, m2_kg])
    k = np.array([[k1_n_m + k2_n_m, -k2_n_m], [-k2_n_m, k2_n_m]])
    c = np.array([[c1_n_s_m + c2_n_s_m, -c2_n_s_m], [-c2_n_s_m, c2_n_s_m]])
    x = np.linalg.solve(k - omega**2 * m + 1j * omega * c, np.array([force, 0.0]))
    return {"wheel_frequency_hz": omega / (2 * math.pi), "force_n": force,
            "x1_m": float(abs(x[0])), "x2_m": float(abs(x[1])),
            "a2_m_s2": float(omega**2 * abs(x[1])), "phase2_rad": float(np.angle(x[1]))}


def flaky_response(*, speed_mph, imbalance_g, fail_above_g=30.0, nan_at_mph=None, **kw):
    """:func:`two_dof_response`, but failing: SimulationError above ``fail_above_g``,
    a NaN output at ``speed_mph == nan_at_mph`` (a divergence the store must catch)."""
    if imbalance_g > fail_above_g:
        raise SimulationError(f"stand-in divergence at imbalance {imbalance_g:g} g "
                              f"> {fail_above_g:g} g")
    out = two_dof_response(speed_mph=speed_mph, imbalance_g=imbalance_g, **kw)
    if nan_at_mph is not None and speed_mph == nan_at_mph:
        out["a2_m_s2"] = float("nan")
    return out


def hanging_case(*, seconds, deaf=False):
    """Sleep ``seconds`` (a stuck case). ``deaf=True`` blocks SIGALRM first, like C code that
    never returns to Python, so only killing the worker from outside ends it."""
    if deaf and hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
    time.sleep(seconds)
    return {"slept_s": float(seconds)}


def oscillator_response(*, params, scale=1.0):
    """A 1-DOF oscillator's resonance from a parameter dict ``{"m", "k", "c", "f"}`` (SI).

    Returns ``{"fn_hz", "q", "peak_accel"}`` times ``scale``: natural frequency (Hz),
    resonant magnification and the peak acceleration amplitude f / m * Q (m/s^2). The shape
    of a sensitivity case function (parameters as one dict of vehicle-file names).
    """
    m, k, c = params["m"], params["k"], params["c"]
    wn = math.sqrt(k / m)
    q = math.sqrt(k * m) / c
    return {"fn_hz": scale * wn / (2 * math.pi), "q": scale * q,
            "peak_accel": scale * params["f"] / m * q}
