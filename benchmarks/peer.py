"""Peer benchmark: the Drake steering rig against the independent scipy Radau oracle."""

import math
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from nibble_drake.diagrams.steering_rig import build_steering_rig
from nibble_drake.systems.plant_compiled import compile_plant_diagram


def rig_sine_response(vehicle, *, amplitude_n, frequency_hz, duration_s, sample_hz=1000.0,
                      accuracy=1e-9, scheme="radau3", friction_model="linear",
                      leaf="compiled"):
    """Drive the Drake steering rig from rest with F_a sin(2 pi f t) (N) on the tie rod.

    Returns:
        dict: "t" (s), "x" rack (m), "y" housing (m), "theta_sw" (rad),
        "sw_angular_acceleration" (rad/s^2) sampled at ``sample_hz``; "wall_s", "cpu_s",
        "steps", "derivative_evaluations". ``leaf``: "compiled" (the rig's equations
        traced into C++, :func:`~nibble_drake.systems.plant_compiled.compile_plant_diagram`)
        or "python".
    """
    b = DiagramBuilder()
    rig = build_steering_rig(vehicle, friction_model=friction_model,
                             force_amplitude_n=amplitude_n, frequency_hz=frequency_hz,
                             with_projector=False)
    diagram = rig.diagram
    if leaf == "compiled":
        diagram = compile_plant_diagram(diagram)
    d = b.AddSystem(diagram)
    period = 1.0 / sample_hz
    logs = {name: LogVectorOutput(d.GetOutputPort(name), b, period)
            for name in ("rack_state", "housing_state", "steering_wheel_state",
                         "sw_angular_acceleration")}
    root = b.Build()
    sim = Simulator(root)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme=scheme, accuracy=accuracy,
                                         max_step_size=period, use_error_control=True), sim)
    sim.Initialize()
    start, c0 = time.perf_counter(), time.process_time()
    sim.AdvanceTo(duration_s)
    wall, cpu = time.perf_counter() - start, time.process_time() - c0
    ctx = sim.get_context()
    data = {k: lg.FindLog(ctx) for k, lg in logs.items()}
    t = data["rack_state"].sample_times()
    integ = sim.get_integrator()
    return {"t": t, "x": data["rack_state"].data()[0], "y": data["housing_state"].data()[0],
            "theta_sw": data["steering_wheel_state"].data()[0],
            "sw_angular_acceleration": data["sw_angular_acceleration"].data()[0],
            "wall_s": wall, "cpu_s": cpu, "steps": int(integ.get_num_steps_taken()),
            "derivative_evaluations": int(integ.get_num_derivative_evaluations())}


def relative_error(a, ref):
    """max |a - ref| / max |ref| (dimensionless)."""
    a, ref = np.asarray(a), np.asarray(ref)
    return float(np.max(np.abs(a - ref)) / max(np.max(np.abs(ref)), 1e-300))


def first_harmonic(t, y, frequency_hz, *, periods):
    """Amplitude of the first harmonic of y over the last ``periods`` whole periods."""
    t, y = np.asarray(t), np.asarray(y)
    mask = t >= t[-1] - periods / frequency_hz - 1e-12
    w = 2 * math.pi * frequency_hz
    tt, yy = t[mask], y[mask]
    m = np.column_stack([np.sin(w * tt), np.cos(w * tt), np.ones_like(tt)])
    c = np.linalg.lstsq(m, yy, rcond=None)[0]
    return float(math.hypot(c[0], c[1]))
