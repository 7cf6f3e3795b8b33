"""analysis.periodic: shooting on forced oscillators, Floquet multipliers, describing functions."""

import math
import time

import numpy as np
import pytest
import scipy.linalg
from analysis_systems import Duffing
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LinearSystem, Sine

from nibble_drake.analysis.linear import linearize
from nibble_drake.analysis.periodic import (
    cubic_spring_describing_function,
    dahl_describing_function,
    dahl_force_law,
    describing_function,
    harmonic_balance,
    harmonic_fit,
    jenkins_describing_function,
    jenkins_force_law,
    orbit_harmonic,
    periodic_steady_state,
)

WN, ZETA, F0, FREQ = 2 * math.pi * 2.5, 0.002, 3.0, 3.1  # rad/s, -, N, Hz


def _forced_linear(filter_gain=None):
    """Sine(F0, 2 pi FREQ) -> unit-mass oscillator; optionally -> a high-gain lag
    ``y' = -20 y + G x`` (a state 1e9 times larger than the oscillator's)."""
    b = DiagramBuilder()
    A = np.array([[0.0, 1.0], [-WN * WN, -2 * ZETA * WN]])
    osc = b.AddSystem(LinearSystem(A=A, B=[[0.0], [1.0]], C=np.eye(2), D=np.zeros((2, 1))))
    osc.set_name("oscillator")
    sine = b.AddSystem(Sine(np.array([F0]), np.array([2 * math.pi * FREQ]), np.array([0.0])))
    b.Connect(sine.get_output_port(0), osc.get_input_port())
    b.ExportOutput(osc.get_output_port(), "state")
    if filter_gain is not None:
        lag = b.AddSystem(LinearSystem(A=[[-20.0]], B=[[filter_gain, 0.0]], C=[[1.0]],
                                       D=[[0.0, 0.0]]))
        lag.set_name("lag")
        b.Connect(osc.get_output_port(), lag.get_input_port())
    return b.Build(), A


def _analytic_linear_x0():
    w = 2 * math.pi * FREQ
    H = 1.0 / (WN * WN - w * w + 2j * ZETA * WN * w)
    # Forcing F0 sin(wt) = Im(F0 e^{jwt}):  x = Im(H F0 e^{jwt}).
    return np.array([F0 * H.imag, F0 * (1j * w * H).imag]), abs(H) * F0


@pytest.mark.parametrize("method", ["autodiff", "differences"])
def test_shooting_forced_linear_oscillator_matches_analytic(method):
    d, A = _forced_linear()
    ctx = d.CreateDefaultContext()
    T = 1.0 / FREQ
    orbit = periodic_steady_state(d, ctx, period=T, method=method)
    x0, amp = _analytic_linear_x0()
    assert orbit.converged
    np.testing.assert_allclose(orbit.x0, x0, rtol=1e-6, atol=1e-9 * abs(x0).max())
    # Lightly damped: plain simulation would decay by only |mu| = 0.99 per period.
    mu_exact = np.linalg.eigvals(scipy.linalg.expm(A * T))
    np.testing.assert_allclose(np.sort_complex(orbit.floquet_multipliers),
                               np.sort_complex(mu_exact), rtol=1e-5, atol=1e-6)
    assert 0.98 < orbit.spectral_radius < 1.0 and orbit.stable
    assert orbit.iterations <= 2  # linear flow map: one Newton step (+1 for FD noise)
    h = orbit_harmonic(d, ctx, orbit, "state[0]")
    assert h.amplitude == pytest.approx(amp, rel=1e-6)
    assert set(orbit.to_dict()) >= {"converged", "floquet_multipliers", "spectral_radius"}


def test_difference_monodromy_handles_states_of_very_different_scale():
    d, _ = _forced_linear(filter_gain=1e9)
    ctx = d.CreateDefaultContext()
    ad = periodic_steady_state(d, ctx, period=1.0 / FREQ, method="autodiff")
    fd = periodic_steady_state(d, ctx, period=1.0 / FREQ, method="differences")
    assert ad.converged and fd.converged
    assert abs(ad.x0).max() / abs(ad.x0).min() > 1e6  # scales really differ
    np.testing.assert_allclose(fd.x0, ad.x0, rtol=1e-6)
    np.testing.assert_allclose(np.sort(np.abs(fd.floquet_multipliers)),
                               np.sort(np.abs(ad.floquet_multipliers)), rtol=1e-4)
    assert np.min(np.abs(ad.floquet_multipliers)) == pytest.approx(
        math.exp(-20.0 / FREQ), rel=1e-5)


DUFF_M, DUFF_C, DUFF_K = 1.0, 0.4, (2 * math.pi * 2.5) ** 2


def _duffing(k3=2e5, freq_hz=3.0):
    w = 2 * math.pi * freq_hz
    b = DiagramBuilder()
    du = b.AddSystem(Duffing(DUFF_M, DUFF_C, DUFF_K, k3, 10.0, w))
    du.set_name("duffing")
    b.ExportInput(du.get_input_port(0), "force")
    b.ExportOutput(du.GetOutputPort("state"), "state")
    b.ExportOutput(du.GetOutputPort("accel"), "accel")
    d = b.Build()
    ctx = d.CreateDefaultContext()
    d.get_input_port(0).FixValue(ctx, [0.0, 0.0])
    return d, ctx, 2 * math.pi / w


def test_shooting_duffing_matches_long_simulation(capsys):
    d, ctx, T = _duffing()
    t_start = time.perf_counter()
    orbit = periodic_steady_state(d, ctx, period=T, method="autodiff")
    h = orbit_harmonic(d, ctx, orbit, "state[0]")
    t_shoot = time.perf_counter() - t_start
    assert orbit.converged and orbit.iterations > 1  # nonlinear: several Newton steps
    assert orbit.stable and np.all(np.abs(orbit.floquet_multipliers) < 1.0)
    # Reference: plain simulation from rest until the transient (|mu|^n) is ~1e-4.
    t_start = time.perf_counter()
    sim = Simulator(d, ctx.Clone())
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-9,
                                         max_step_size=T / 16), sim)
    n_settle = 140
    sim.AdvanceTo(n_settle * T)
    times = n_settle * T + T * np.arange(4 * 64) / 64
    x = []
    for t in times:
        sim.AdvanceTo(t)
        x.append(sim.get_context().get_continuous_state_vector().GetAtIndex(0))
    amp, phase, _ = harmonic_fit(times, x, frequency_hz=1 / T)
    t_time = time.perf_counter() - t_start
    assert h.amplitude == pytest.approx(amp, rel=0.005)
    dphi = (h.phase_deg - phase + 180) % 360 - 180
    assert abs(dphi) < 0.5
    fd = periodic_steady_state(d, ctx, period=T, method="differences")
    np.testing.assert_allclose(fd.x0, orbit.x0, rtol=1e-5)
    t_start = time.perf_counter()
    br = periodic_steady_state(d, ctx, period=T, method="autodiff", update="broyden")
    t_broyden = time.perf_counter() - t_start
    assert br.converged and br.autodiff_simulations == 2
    np.testing.assert_allclose(br.x0, orbit.x0, rtol=1e-6)
    np.testing.assert_allclose(br.floquet_multipliers, orbit.floquet_multipliers, rtol=1e-6)
    with capsys.disabled():
        print(f"\n[periodic] Duffing: shooting {t_shoot * 1e3:.0f} ms "
              f"({orbit.autodiff_simulations} AutoDiff periods, {orbit.iterations} Newton "
              f"steps) vs "
              f"time domain {t_time * 1e3:.0f} ms ({n_settle + 4} periods): "
              f"speed-up x{t_time / t_shoot:.1f}; Broyden {t_broyden * 1e3:.0f} ms "
              f"({br.simulations} + {br.autodiff_simulations} AutoDiff periods, "
              f"x{t_time / t_broyden:.1f}); rho = {orbit.spectral_radius:.4f}")


def test_shooting_rejects_bad_arguments():
    d, ctx, T = _duffing()
    with pytest.raises(ValueError, match="method"):
        periodic_steady_state(d, ctx, period=T, method="guess")
    with pytest.raises(ValueError, match="period"):
        periodic_steady_state(d, ctx, period=0.0)
    with pytest.raises(ValueError, match="update"):
        periodic_steady_state(d, ctx, period=T, update="secant")
    with pytest.raises(ValueError, match="state_scales"):
        periodic_steady_state(d, ctx, period=T, state_scales=[1.0])


# ----------------------------------------------------------------- describing functions
@pytest.mark.parametrize("ratio", [0.5, 1.0, 1.3, 2.0, 5.0, 40.0])
def test_jenkins_describing_function_numeric_matches_closed_form(ratio):
    k, f = 1073.0, 0.46
    delta = f / k
    A = ratio * delta
    num = describing_function(jenkins_force_law(k, f), A, n_samples=8192)
    cf = jenkins_describing_function(A, k, f)
    assert num.stiffness == pytest.approx(cf.stiffness, rel=2e-3)
    assert num.quadrature_force == pytest.approx(cf.quadrature_force, rel=2e-3, abs=1e-6 * f)
    if ratio <= 1.0:
        assert cf.stiffness == k and cf.quadrature_force == 0.0
    if ratio == 2.0:  # cos(theta) = 0: k_eq = k/2, d = 2 f / pi
        assert cf.stiffness == pytest.approx(k / 2, rel=1e-12)
        assert cf.quadrature_force == pytest.approx(2 * f / math.pi, rel=1e-12)
    # Dissipation per cycle is the area of the hysteresis loop: 4 f (A - delta).
    assert cf.dissipation_per_cycle == pytest.approx(4 * f * max(A - delta, 0.0), rel=1e-12)
    assert cf.damping(2 * math.pi * 14) == pytest.approx(
        cf.quadrature_force / (2 * math.pi * 14 * A))


@pytest.mark.parametrize("s", [0.5, 1.0, 2.0, 5.0, 20.0])
def test_dahl_describing_function_numeric_matches_closed_form(s):
    sigma, fc = 726.0, 0.38  # N m/rad, N m (the notes' Dahl fit)
    A = s * fc / sigma
    num = describing_function(dahl_force_law(sigma, fc), A, warmup_cycles=4)
    cf = dahl_describing_function(A, sigma, fc)
    assert num.stiffness == pytest.approx(cf.stiffness, rel=1e-3)
    assert num.quadrature_force == pytest.approx(cf.quadrature_force, rel=1e-3)


def test_describing_function_of_a_linear_spring_is_the_spring():
    df = describing_function(lambda x: 250.0 * x, 0.01)
    assert df.stiffness == pytest.approx(250.0, rel=1e-12)
    assert abs(df.quadrature_force) < 1e-12


def test_harmonic_fit_recovers_a_known_signal():
    t = np.linspace(0.0, 2.0, 400, endpoint=False)
    y = 0.3 + 1.7 * np.cos(2 * math.pi * 5.0 * t + 0.4) + 0.2 * np.cos(2 * math.pi * 10 * t)
    amp, phase, mean = harmonic_fit(t, y, frequency_hz=5.0)
    assert amp == pytest.approx(1.7, rel=1e-12)
    assert phase == pytest.approx(math.degrees(0.4), rel=1e-12)
    assert mean == pytest.approx(0.3, rel=1e-12)


# ----------------------------------------------------------------- harmonic balance
def _duffing_linear_part():
    """The Duffing's linear part with two force inputs (excitation, element) and x out."""
    sys = LinearSystem(A=[[0, 1], [-DUFF_K / DUFF_M, -DUFF_C / DUFF_M]],
                       B=[[0, 0], [1 / DUFF_M, 1 / DUFF_M]], C=[[1, 0]], D=[[0, 0]])
    ctx = sys.CreateDefaultContext()
    sys.get_input_port().FixValue(ctx, [0.0, 0.0])
    return linearize(sys, ctx, input_ports=["u0"], output_ports=["y0"])


def _hb(k3, freq_hz):
    # The element's force -k3 x^3 enters like the excitation, so the element input
    # carries -F_element: harmonic_balance's sign convention.
    return harmonic_balance(
        _duffing_linear_part(), excitation_input="u0[0]", element_input="u0[1]",
        element_output="y0", response_output="y0", frequency_hz=freq_hz,
        excitation_amplitude=10.0,
        element_describing_function=lambda a: cubic_spring_describing_function(a, k3))


def test_harmonic_balance_of_a_mild_duffing_matches_shooting():
    k3, f = 2e3, 2.0
    sols = _hb(k3, f)
    assert len(sols) == 1 and sols[0].stable_branch
    d, ctx, T = _duffing(k3, f)
    orbit = periodic_steady_state(d, ctx, period=T)
    amp = orbit_harmonic(d, ctx, orbit, "state[0]").amplitude
    assert sols[0].response_amplitude == pytest.approx(amp, rel=0.002)
    # With no nonlinearity, harmonic balance is the linear FRF exactly ...
    lin_sol = _hb(0.0, f)[0]
    w = 2 * math.pi * f
    h = 10.0 / (DUFF_K - DUFF_M * w * w + 1j * DUFF_C * w)
    assert lin_sol.response_amplitude == pytest.approx(abs(h), rel=1e-9)
    # ... and the cubic term matters here (> 10 % change), so the match above is a test.
    assert abs(amp / abs(h) - 1) > 0.10


def test_harmonic_balance_finds_all_three_duffing_branches():
    k3, f = 1e3, 3.0
    sols = _hb(k3, f)
    assert [s.stable_branch for s in sols] == [True, False, True]
    d, ctx, T = _duffing(k3, f)
    orbit = periodic_steady_state(d, ctx, period=T)  # from rest: the small branch
    amp = orbit_harmonic(d, ctx, orbit, "state[0]").amplitude
    assert sols[0].response_amplitude == pytest.approx(amp, rel=0.002)


def test_cubic_describing_function_numeric_matches_closed_form():
    df = describing_function(lambda x: 3e4 * x ** 3, 0.02)
    assert df.stiffness == pytest.approx(cubic_spring_describing_function(0.02, 3e4).stiffness,
                                         rel=1e-9)


def test_shooting_from_rest_reaches_the_resonant_branch_of_a_hardening_duffing():
    # Above the linear resonance the first periods from rest mislead Newton (it
    # stalls near a local minimum of the residual); the fallback to plain periods
    # must still reach the large-amplitude stable orbit.
    k3, f = 2e4, 3.3
    d, ctx, T = _duffing(k3, f)
    orbit = periodic_steady_state(d, ctx, period=T)
    assert orbit.converged and orbit.stable and orbit.fallback_periods > 0
    amp = orbit_harmonic(d, ctx, orbit, "state[0]").amplitude
    hb = [s for s in _hb(k3, f) if s.stable_branch]
    assert amp == pytest.approx(hb[-1].response_amplitude, rel=0.02)  # HB: 1st harmonic only
    # The same orbit from a guess on it (x = A cos(phase), v = -w A sin(phase)).
    y = hb[-1].response
    guess = [y.real, -2 * math.pi * f * y.imag]
    again = periodic_steady_state(d, ctx, period=T, x_guess=guess)
    assert again.converged and again.fallback_periods == 0
    np.testing.assert_allclose(again.x0, orbit.x0, rtol=1e-6)


def test_continuation_step_reuses_the_previous_orbit_and_monodromy(capsys):
    d1, ctx1, T1 = _duffing(2e5, 3.0)
    first = periodic_steady_state(d1, ctx1, period=T1)
    d2, ctx2, T2 = _duffing(2e5, 3.1)
    t_start = time.perf_counter()
    step = periodic_steady_state(d2, ctx2, period=T2, x_guess=first.x0,
                                 initial_monodromy=first.monodromy, update="broyden",
                                 compute_floquet=False)
    t_step = time.perf_counter() - t_start
    t_start = time.perf_counter()
    full = periodic_steady_state(d2, ctx2, period=T2)
    t_full = time.perf_counter() - t_start
    assert step.converged and step.autodiff_simulations == 0 and not step.monodromy_exact
    assert full.monodromy_exact
    np.testing.assert_allclose(step.x0, full.x0, rtol=1e-6)
    # The Broyden estimate of the multipliers is rough but in the right place.
    assert step.spectral_radius == pytest.approx(full.spectral_radius, rel=0.1)
    with capsys.disabled():
        print(f"\n[periodic] continuation step {t_step * 1e3:.0f} ms "
              f"({step.simulations} double periods) vs cold start {t_full * 1e3:.0f} ms")
