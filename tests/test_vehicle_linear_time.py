"""The vehicle's linear FRF against small-amplitude time-domain steady state."""

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, MatrixGain, Sine

from nibble_drake import units
from nibble_drake.analysis.linear import vehicle as vl
from nibble_drake.analysis.periodic import harmonic_fit
from nibble_drake.diagrams.corner import build_vehicle_model
from nibble_drake.params import Nonuniformity
from nibble_drake.simulation import advance, make_simulator, simulator_config
from nibble_drake.vehicle import load_vehicle

SPEED = units.mph_to_mps(75.0)
# Multiples of 2 Hz (one 0.5 s window holds whole periods of all), kept below the
# lightly damped stuck steering-wheel mode (23.7 Hz, zeta 0.024), whose start-up ringing
# decays to ~3 % in the 1 s before the window.
FREQS = np.array([6.0, 10.0, 14.0, 16.0, 20.0])
AMPLITUDE_N = 20.0


def _time_domain(vehicle, *, duration, window):
    vm = build_vehicle_model(vehicle, sides=("left",), speed=SPEED, friction="linear",
                             nonuniformity={"left": Nonuniformity()}, leaf="compiled")
    b = DiagramBuilder()
    inner = b.AddSystem(vm.diagram)
    sine = b.AddSystem(Sine(amplitudes=np.full(FREQS.size, AMPLITUDE_N),
                            frequencies=2 * np.pi * FREQS, phases=np.zeros(FREQS.size)))
    total = b.AddSystem(MatrixGain(np.ones((1, FREQS.size))))
    b.Connect(sine.get_output_port(0), total.get_input_port())
    b.Connect(total.get_output_port(), inner.GetInputPort("rack_force_input"))
    zero = b.AddSystem(ConstantVectorSource(np.zeros(2)))
    b.Connect(zero.get_output_port(), inner.GetInputPort("hub_force_input_left"))
    logs = {n: LogVectorOutput(inner.GetOutputPort(n), b, 1e-3)
            for n in ("sw_angular_acceleration", "tie_rod_force_left")}
    root = b.Build()
    sim = make_simulator(root, config=simulator_config(accuracy=1e-6, max_step_size=1e-3))
    ctx = sim.get_mutable_context()
    vm.set_initial_state(ctx)
    sim.Initialize()
    advance(sim, duration)
    out = {}
    for n, lg in logs.items():
        log = lg.FindLog(ctx)
        t, y = log.sample_times(), log.data()[0]
        keep = t >= duration - window - 1e-9
        out[n] = (t[keep][:-1], y[keep][:-1])  # exactly one window of samples
    return out


def test_frf_matches_time_domain_steady_state():
    """Five sines at once on the rack, linear friction: each harmonic within 3 %.

    The time domain runs the compiled leaf systems; the FRF comes from linearising the
    Python ones (two independent paths and both forms)."""
    vehicle = load_vehicle()
    td = _time_domain(vehicle, duration=1.5, window=0.5)
    vlm = vl.linearize_vehicle(vehicle, model="corner", speed=SPEED, friction_model="linear")
    for name, out in (("sw_angular_acceleration", "sw_accel"),
                      ("tie_rod_force_left", "tie_rod_force")):
        t, y = td[name]
        H = vlm.frf("tie_rod_force", out, FREQS).response
        for f, h in zip(FREQS, H, strict=True):
            amp, _, _ = harmonic_fit(t, y, frequency_hz=f)
            assert amp == pytest.approx(AMPLITUDE_N * abs(h), rel=0.03), (name, f)
