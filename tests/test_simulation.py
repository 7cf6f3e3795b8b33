"""Simulation guards: divergence and integrator failures end with a clear error."""

import numpy as np
import pytest
from pydrake.systems.primitives import LinearSystem

from nibble_drake.errors import SimulationError
from nibble_drake.simulation import advance, make_simulator, simulator_config


def _oscillator(k, c=0.0):
    return LinearSystem(A=[[0, 1], [-k, -c]], B=np.zeros((2, 1)), C=np.eye(2),
                        D=np.zeros((2, 1)))


def test_accurate_harmonic_oscillator():
    sys = _oscillator(100.0)
    sim = make_simulator(sys, config=simulator_config(accuracy=1e-8, scheme="runge_kutta5"))
    ctx = sim.get_mutable_context()
    sys.get_input_port().FixValue(ctx, [0.0])
    ctx.SetContinuousState([1.0, 0.0])
    advance(sim, 1.0)
    x = ctx.get_continuous_state_vector().CopyToVector()
    assert x[0] == pytest.approx(np.cos(10.0), abs=1e-6)


def test_divergence_is_caught_with_time():
    sys = _oscillator(-1e4)  # unstable: grows like exp(100 t)
    sim = make_simulator(sys)
    ctx = sim.get_mutable_context()
    sys.get_input_port().FixValue(ctx, [0.0])
    ctx.SetContinuousState([1e-3, 0.0])
    with pytest.raises(SimulationError, match=r"stopped at t = .*divergence"):
        advance(sim, 5.0, label="unstable test")
