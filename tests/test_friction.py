"""Friction elements: discretisation, element law, describing functions, thesis stiffness."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Sine, VectorLogSink

from nibble_drake.params import IwanFrictionParams, ThesisFrictionParams
from nibble_drake.systems.friction import (
    JenkinsBank,
    ThesisMeshFriction,
    bank_complex_stiffness,
    iwan_bank,
    iwan_elements,
    jenkins_describing_function,
    smoothed_jenkins_describing_function,
    thesis_mesh_stiffness,
)
from nibble_drake.units import LBF_TO_N


@pytest.mark.parametrize("chi,beta", [(-0.5, 0.0), (0.0, 0.3), (0.6, 1.0)])
def test_iwan_discretisation_keeps_stiffness_and_breakaway(chi, beta):
    p = IwanFrictionParams(stiffness=900.0, breakaway=0.45, chi=chi, beta=beta, n_elements=15)
    k, f = iwan_elements(p)
    assert k.sum() == pytest.approx(900.0, rel=1e-12)
    assert f.sum() == pytest.approx(0.45, rel=1e-12)  # all elements slipping = macroslip
    assert np.all(np.diff((f / k)[:15]) > 0)  # slip displacements increase


def test_jenkins_describing_function_limits():
    # Stuck below the slip displacement; above, stiffness falls and loss appears.
    g = jenkins_describing_function([0.5, 1.0, 2.0, 100.0])
    assert g[0] == pytest.approx(1.0) and g[1] == pytest.approx(1.0)
    assert g[2].real == pytest.approx(0.5)  # theta = pi/2 at a = 2
    assert g[2].imag == pytest.approx(4 * 1 / (math.pi * 4))
    # Gross slip: the quadrature term is the Coulomb one, 4 f / (pi A k).
    assert g[3].imag == pytest.approx(4 / (math.pi * 100) * 0.99, rel=1e-2)


def test_smoothed_element_approaches_jenkins():
    # Bouc-Wen n = 8 vs the exact element: a few percent at the knee, exact far from it.
    a = np.array([0.3, 3.0, 30.0])
    gs = smoothed_jenkins_describing_function(a, 8.0)
    ge = jenkins_describing_function(a)
    assert abs(gs[0] - 1.0) < 0.02
    assert np.all(np.abs(gs[1:] - ge[1:]) / np.abs(ge[1:]) < 0.06)


def _drive(system, amplitude, freq_hz, periods=6.0, velocity_port="velocity"):
    """Impose x = A sin(w t) across an element (v = A w cos(w t)); log force and dissipation."""
    b = DiagramBuilder()
    w = 2 * math.pi * freq_hz
    el = b.AddSystem(system)
    src = b.AddSystem(Sine(amplitude * w, w, math.pi / 2, 1))  # A w cos(w t)
    b.Connect(src.get_output_port(0), el.GetInputPort(velocity_port))
    log_f = b.AddSystem(VectorLogSink(1))
    b.Connect(el.GetOutputPort("force"), log_f.get_input_port())
    d = b.Build()
    sim = Simulator(d)
    ctx = sim.get_mutable_context()
    sim.get_mutable_integrator().set_target_accuracy(1e-6)
    sim.AdvanceTo(periods / freq_hz)
    log = log_f.FindLog(ctx)
    return log.sample_times(), log.data()[0]


def test_bank_loop_matches_describing_function():
    # Independent paths: the element integrated by Drake under imposed motion vs the
    # tabulated describing function (complex stiffness) of the same bank.
    p = IwanFrictionParams(stiffness=900.0, breakaway=0.45, chi=0.0, n_elements=8,
                           residual_stiffness=200.0)
    k, f = iwan_bank(p)
    amp, freq = 6e-4, 15.0
    t, force = _drive(JenkinsBank(stiffness=k, slip_force=f, smoothing_exponent=8.0), amp, freq)
    w = 2 * math.pi * freq
    tail = t >= 3.0 / freq  # three settled periods
    tt, ff = t[tail], force[tail]
    # Fourier projection on the settled tail (trapezoid on the logged steps).
    in_phase = 2 * np.trapezoid(ff * np.sin(w * tt), tt) / (tt[-1] - tt[0])
    quad = 2 * np.trapezoid(ff * np.cos(w * tt), tt) / (tt[-1] - tt[0])
    ke = bank_complex_stiffness(amp, k, f, n=8.0)
    # measured in-phase -0.25 %, quadrature +1.26 % (projection on the logged steps);
    # tolerances 0.75 % (3x) and 2.5 % (2x)
    assert in_phase / amp == pytest.approx(ke.real, rel=0.0075)
    assert quad / amp == pytest.approx(ke.imag, rel=0.025)
    assert ke.imag > 0  # energy lost per cycle pi Im(k) A^2 > 0


def test_bank_force_saturates_at_breakaway():
    p = IwanFrictionParams(stiffness=900.0, breakaway=0.45, chi=0.0, n_elements=8)
    k, f = iwan_elements(p)
    _, force = _drive(JenkinsBank(stiffness=k, slip_force=f, smoothing_exponent=8.0),
                      0.05, 10.0, periods=2.0)
    # measured +1.3e-4 above the breakaway 0.45 N; tolerance 5e-4 (4x)
    assert np.max(np.abs(force)) == pytest.approx(0.45, rel=5e-4)


def test_thesis_mesh_stiffness_eq_5_7():
    p = ThesisFrictionParams()
    f_n = 21.286 * math.exp(-0.0281 * 15.0)  # eq. 5.6, Hz
    assert thesis_mesh_stiffness(15 * LBF_TO_N, p, 0.06) == pytest.approx(
        (2 * math.pi * f_n) ** 2 * 0.06, rel=1e-12)


def test_thesis_amplitude_estimator_tracks_a_sinusoid_with_preload():
    p = ThesisFrictionParams(amplitude_source="estimator", estimator_time_constant=0.1)
    el = ThesisMeshFriction(params=p, sw_inertia=0.06)
    b = DiagramBuilder()
    e = b.AddSystem(el)
    zero = b.AddSystem(ConstantVectorSource([0.0]))
    b.Connect(zero.get_output_port(), e.GetInputPort("velocity"))
    amp = 15 * LBF_TO_N
    w = 2 * math.pi * 14.0
    from pydrake.systems.primitives import Adder

    sine = b.AddSystem(Sine(amp, w, 0.0, 1))
    pre = b.AddSystem(ConstantVectorSource([300.0]))  # a static tie-rod preload, N
    add = b.AddSystem(Adder(2, 1))
    b.Connect(sine.get_output_port(0), add.get_input_port(0))
    b.Connect(pre.get_output_port(), add.get_input_port(1))
    b.Connect(add.get_output_port(), e.GetInputPort("tie_rod_force"))
    d = b.Build()
    sim = Simulator(d)
    ctx = sim.get_mutable_context()
    e.GetMyMutableContextFromRoot(ctx).get_mutable_continuous_state_vector().SetAtIndex(1, 300.0)
    sim.AdvanceTo(1.5)
    est = e.GetOutputPort("tie_rod_force_amplitude").Eval(e.GetMyContextFromRoot(ctx))[0]
    assert est == pytest.approx(amp, rel=0.03)
