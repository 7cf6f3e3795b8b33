"""The sequential co-simulation converges to the monolithic solution as h -> 0."""

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.primitives import LinearSystem

from nibble_drake.diagrams.cosim import Link, Module, SequentialCoSimulation

M1, M2, K1, K12, C12 = 2.0, 1.0, 400.0, 900.0, 2.0


def _modules():
    # A: mass 1 on a ground spring; input: coupling force; output [x1, v1].
    a = LinearSystem(A=[[0, 1], [-K1 / M1, 0]], B=[[0], [1 / M1]], C=np.eye(2),
                     D=np.zeros((2, 1)))
    # B: mass 2 coupled to mass 1 by a spring-damper; input [x1, v1];
    # outputs: [x2, v2, force on mass 1].
    a_b = [[0, 1], [-K12 / M2, -C12 / M2]]
    b_b = [[0, 0], [K12 / M2, C12 / M2]]
    c_b = [[1, 0], [0, 1], [K12, C12]]
    d_b = [[0, 0], [0, 0], [-K12, -C12]]
    b = LinearSystem(A=a_b, B=b_b, C=c_b, D=d_b)
    for s, n in ((a, "mass1"), (b, "mass2")):
        s.set_name(n)
    return a, b


def _monolithic(x0, t_final):
    A = np.array([[0, 1, 0, 0],
                  [-(K1 + K12) / M1, -C12 / M1, K12 / M1, C12 / M1],
                  [0, 0, 0, 1],
                  [K12 / M2, C12 / M2, -K12 / M2, -C12 / M2]])
    sys = LinearSystem(A=A, B=np.zeros((4, 1)), C=np.eye(4), D=np.zeros((4, 1)))
    sim = Simulator(sys)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-10), sim)
    ctx = sim.get_mutable_context()
    sys.get_input_port().FixValue(ctx, [0.0])
    ctx.SetContinuousState(x0)
    sim.AdvanceTo(t_final)
    return ctx.get_continuous_state_vector().CopyToVector()


def _cosim(x0, t_final, rate):
    a, b = _modules()
    # B's port 0 output is a vector of 3; A's input is a 1-vector. Use a
    # selector-free trick: give A the third output through a tiny adapter.
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import MatrixGain
    builder = DiagramBuilder()
    builder.AddSystem(b)
    sel = builder.AddSystem(MatrixGain(np.array([[0.0, 0.0, 1.0]])))
    builder.Connect(b.get_output_port(), sel.get_input_port())
    builder.ExportInput(b.get_input_port(), "x1")
    builder.ExportOutput(b.get_output_port(), "state2")
    builder.ExportOutput(sel.get_output_port(), "force")
    bd = builder.Build()
    ba = DiagramBuilder()
    ba.AddSystem(a)
    ba.ExportInput(a.get_input_port(), "force")
    ba.ExportOutput(a.get_output_port(), "x1")
    ad = ba.Build()
    cs = SequentialCoSimulation(
        modules=[Module("a", ad), Module("b", bd)],
        links=[Link("a", "x1", "b", "x1"), Link("b", "force", "a", "force")],
        exchange_rate_hz=rate,
        simulator_config=SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-9))
    cs.context("a").SetContinuousState(x0[:2])
    cs.context("b").SetContinuousState(x0[2:])
    cs.initialize()
    cs.advance_to(t_final)
    return np.concatenate([cs.output("a", "x1"), cs.output("b", "state2")[:2]]), cs.exchanges


def test_cosim_converges_to_monolithic_first_order():
    x0 = np.array([0.01, 0.0, -0.02, 0.0])
    ref = _monolithic(x0, 0.5)
    errors = []
    for rate in (250.0, 500.0, 1000.0, 2000.0):
        x, n = _cosim(x0, 0.5, rate)
        assert n == pytest.approx(0.5 * rate, abs=1)
        errors.append(np.linalg.norm(x - ref) / np.linalg.norm(ref))
    assert all(e2 < e1 for e1, e2 in zip(errors, errors[1:], strict=False))
    # First-order (zero-order-hold delay) convergence: doubling the rate about halves it.
    ratios = [e1 / e2 for e1, e2 in zip(errors, errors[1:], strict=False)]
    assert all(1.6 < r < 2.6 for r in ratios), ratios
    assert errors[0] / errors[-1] > 5.0


def test_unknown_port_is_named():
    a, b = _modules()
    with pytest.raises(ValueError, match="no output port 'nope'"):
        SequentialCoSimulation(modules=[Module("a", a), Module("b", b)],
                               links=[Link("a", "nope", "b", "u0")], exchange_rate_hz=100)
