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


def drake_oscillator_case(*, stiffness_n_m, mass_kg=1.0, damping_n_s_m=20.0, force_n=1.0,
                          frequency_hz=14.0, periods=60, integrator="radau3", accuracy=1e-6,
                          budget_s=None):
    """A Drake simulation as a case: a forced mass-spring-damper, first-harmonic amplitude.

    ``Sine`` force -> ``LinearSystem`` (x'' = (f - c x' - k x) / m), run with
    ``SimulatorConfig`` (``integrator``, ``accuracy``) for ``periods`` forcing periods; the
    displacement amplitude is fitted on the last 20 periods. ``budget_s`` installs
    :func:`~nibble_drake.analysis.studies.sweep.wall_clock_monitor`, so an absurdly stiff system on
    an explicit integrator fails with a clear message in bounded time.

    Returns ``{"x_amplitude_m", "x_analytic_m"}``.
    """
    from pydrake.systems.analysis import (
        ApplySimulatorConfig,
        Simulator,
        SimulatorConfig,
    )
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import LinearSystem, LogVectorOutput, Sine

    from nibble_drake.analysis.studies.sweep import wall_clock_monitor

    w = 2 * math.pi * frequency_hz
    builder = DiagramBuilder()
    a = np.array([[0.0, 1.0], [-stiffness_n_m / mass_kg, -damping_n_s_m / mass_kg]])
    plant = builder.AddSystem(LinearSystem(a, np.array([[0.0], [1.0 / mass_kg]]),
                                           np.eye(2), np.zeros((2, 1))))
    source = builder.AddSystem(Sine([force_n], [w], [0.0]))
    builder.Connect(source.get_output_port(0), plant.get_input_port())
    period = 1.0 / frequency_hz
    logger = LogVectorOutput(plant.get_output_port(), builder, publish_period=period / 40)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme=integrator, accuracy=accuracy,
                                         max_step_size=period / 10), simulator)
    if budget_s is not None:
        simulator.set_monitor(wall_clock_monitor(budget_s))
    simulator.AdvanceTo(periods * period)
    log = logger.FindLog(simulator.get_context())
    t, x = log.sample_times(), log.data()[0]
    tail = t >= (periods - 20) * period - 1e-9
    t, x = t[tail][:800], x[tail][:800]
    amplitude = 2 * abs(np.mean(x * np.exp(-1j * w * t)))
    k_dyn = stiffness_n_m - mass_kg * w**2
    analytic = force_n / math.hypot(k_dyn, damping_n_s_m * w)
    return {"x_amplitude_m": float(amplitude), "x_analytic_m": float(analytic)}


def two_dof_peak(*, tire, imbalance_g, imbalance_phase_rad, speeds_mph, **kw):
    """One tire of a population: the peak of :func:`two_dof_response`'s ``a2_m_s2`` over
    ``speeds_mph``. Returns ``{"peak_a2_m_s2", "speed_of_peak_mph"}``."""
    values = [two_dof_response(speed_mph=float(s), imbalance_g=imbalance_g, **kw)["a2_m_s2"]
              for s in speeds_mph]
    i = int(np.argmax(values))
    return {"peak_a2_m_s2": float(values[i]), "speed_of_peak_mph": float(speeds_mph[i])}


def torsional_response(*, speed_mph, imbalance_g, imbalance_phase_rad=0.0, runout_m=0.0,
                       runout_phase_rad=0.0, tire_radius_m=0.387, imbalance_radius_m=0.23,
                       radial_stiffness_n_m=3.0e5, lever_arm_m=0.09, j1_kg_m2=2.0,
                       j2_kg_m2=0.06, k1_n_m_rad=48900.0, k2_n_m_rad=451.0,
                       c1_n_m_s_rad=60.0, c2_n_m_s_rad=0.5, sleep_s=0.0, vehicle_yaml=None):
    """Stand-in for the vehicle's speed case: a 2-DOF torsional chain, steering wheel last.

    NOT the vehicle model: a knuckle/rack inertia ``j1`` on a stiff steer-axis spring ``k1``
    and a steering-wheel inertia ``j2`` (0.06 kg m^2, the F-150's) on a column spring
    ``k2`` tuned to 13.8 Hz, so the response peaks near 75 mph like the thesis's truck.
    The first-order force on the wheel is the imbalance's m r w^2 plus the run-out's
    ``radial_stiffness * runout`` (phasors at their phases), acting on ``lever_arm_m``.
    ``vehicle_yaml`` is accepted and ignored (the vehicle model's calling shape).

    Returns ``{"wheel_frequency_hz", "sw_accel_deg_s2", "sw_phase_rad"}``: the steering
    wheel's first-order angular acceleration amplitude (deg/s^2) and phase.
    """
    if sleep_s:
        time.sleep(sleep_s)
    omega = speed_mph * MPH / tire_radius_m
    force = (imbalance_g * GRAM * imbalance_radius_m * omega**2 * np.exp(1j * imbalance_phase_rad)
             + radial_stiffness_n_m * runout_m * np.exp(1j * runout_phase_rad))
    m = np.diag([j1_kg_m2, j2_kg_m2])
    k = np.array([[k1_n_m_rad + k2_n_m_rad, -k2_n_m_rad], [-k2_n_m_rad, k2_n_m_rad]])
    c = np.array([[c1_n_m_s_rad + c2_n_m_s_rad, -c2_n_m_s_rad],
                  [-c2_n_m_s_rad, c2_n_m_s_rad]])
    x = np.linalg.solve(k - omega**2 * m + 1j * omega * c,
                        np.array([force * lever_arm_m, 0.0]))
    return {"wheel_frequency_hz": omega / (2 * math.pi),
            "sw_accel_deg_s2": float(omega**2 * abs(x[1]) * 180.0 / math.pi),
            "sw_phase_rad": float(np.angle(x[1]))}


def crashing_case(*, value, crash=False):
    """Returns ``{"value": value}``, or kills its own process (``crash=True``) like a
    segfault in compiled code would."""
    if crash:
        os._exit(3)
    return {"value": float(value)}
