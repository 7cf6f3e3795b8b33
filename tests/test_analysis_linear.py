"""analysis.linear on systems with known answers (2-DOF chains, Duffing, crossings)."""

import math

import numpy as np
import pytest
import scipy.signal
from analysis_systems import (
    BETA,
    Duffing,
    K,
    M,
    chain_closed_form,
    chain_linear_system,
    chain_matrices,
    chain_multibody,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LinearSystem, Sine

from nibble_drake.analysis.linear import (
    campbell,
    frf,
    linearize,
    mac,
    modes,
    multibody_coordinates,
    plot_campbell,
    state_groups_matching,
    track_modes,
)
from nibble_drake.analysis.periodic import harmonic_fit

GROUPS = {"mass1": [0, 2], "mass2": [1, 3]}


def _chain_lin(beta=BETA, method="autodiff"):
    d = chain_linear_system(beta=beta)
    ctx = d.CreateDefaultContext()
    d.get_input_port(0).FixValue(ctx, [0.0])
    return linearize(d, ctx, input_ports=["shaker_force"], output_ports=["response"],
                     method=method, units={"shaker_force": "N", "response[0]": "m",
                                           "response[2]": "m/s^2"})


def _chain_mbp_lin(method="autodiff"):
    d, plant = chain_multibody()
    ctx = d.CreateDefaultContext()
    d.get_input_port(0).FixValue(ctx, [0.0, 0.0])
    lin = linearize(d, ctx, input_ports=["actuation[1]"], output_ports=["state"],
                    method=method)
    return lin, plant.CalcMassMatrix(plant.GetMyContextFromRoot(ctx))


def _duffing_diagram():
    b = DiagramBuilder()
    du = b.AddSystem(Duffing(2.0, 0.7, 300.0, 5e4, 1.5, 9.0))
    du.set_name("duffing")
    b.ExportInput(du.get_input_port(0), "force")
    b.ExportOutput(du.GetOutputPort("state"), "state")
    b.ExportOutput(du.GetOutputPort("accel"), "accel")
    return b.Build()


# ----------------------------------------------------------------- linearize
def test_autodiff_and_differences_agree_with_analytic_jacobian_off_equilibrium():
    d = _duffing_diagram()
    ctx = d.CreateDefaultContext()
    ctx.SetTime(0.13)
    x, v = 0.04, -0.3
    ctx.SetContinuousState([x, v])
    d.get_input_port(0).FixValue(ctx, [0.2, -0.1])
    kw = dict(input_ports=["force"], output_ports=["accel", "state[1]"])
    lad = linearize(d, ctx, method="autodiff", **kw)
    lfd = linearize(d, ctx, method="differences", **kw)
    m, c, k, k3 = 2.0, 0.7, 300.0, 5e4
    A = np.array([[0, 1], [-(k + 3 * k3 * x * x) / m, -c / m]])
    B = np.array([[0, 0], [1 / m, 0.5 / m]])
    np.testing.assert_allclose(lad.A, A, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(lad.B, B, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(lad.C, np.vstack([A[1], [0, 1]]), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(lad.D, np.vstack([B[1], [0, 0]]), rtol=1e-12, atol=1e-12)
    for a, b in ((lad.A, lfd.A), (lad.B, lfd.B), (lad.C, lfd.C), (lad.D, lfd.D)):
        np.testing.assert_allclose(b, a, rtol=1e-6, atol=1e-6)
    assert lad.input_names == ("force[0]", "force[1]")
    assert lad.output_names == ("accel", "state[1]")
    assert lad.state_names == ("duffing.x0", "duffing.x1")
    assert abs(lad.xdot0[0] - v) < 1e-15  # not an equilibrium: xdot0 kept
    assert lad.time == pytest.approx(0.13)


def test_multibody_linearisation_both_methods_and_state_names():
    lad, _ = _chain_mbp_lin("autodiff")
    lfd, _ = _chain_mbp_lin("differences")
    np.testing.assert_allclose(lfd.A, lad.A, rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(lfd.B, lad.B, rtol=1e-6, atol=1e-8)
    assert lad.state_names == ("plant.slide1_x", "plant.slide2_x", "plant.slide1_v",
                               "plant.slide2_v")
    assert lad.C.shape == (4, 4) and lad.B.shape == (4, 1)


def test_matches_drakes_own_linearize_on_a_multibody_diagram():
    from pydrake.systems.primitives import Linearize

    d, _ = chain_multibody()
    ctx = d.CreateDefaultContext()
    ctx.SetContinuousState([0.01, -0.02, 0.0, 0.0])  # springs stretched: not at rest
    d.get_input_port(0).FixValue(ctx, [0.3, -0.1])
    ours = linearize(d, ctx, input_ports=["actuation"], output_ports=["state"])
    ref = Linearize(d, ctx, input_port_index=d.GetInputPort("actuation").get_index(),
                    output_port_index=d.GetOutputPort("state").get_index(),
                    equilibrium_check_tolerance=np.inf)
    for a, b in ((ours.A, ref.A()), (ours.B, ref.B()), (ours.C, ref.C()), (ours.D, ref.D())):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="not an equilibrium"):
        linearize(d, ctx, equilibrium_check_tolerance=1e-6)


def test_port_selection_errors_name_the_port():
    d = _duffing_diagram()
    ctx = d.CreateDefaultContext()
    with pytest.raises(ValueError, match="force"):  # input not fixed
        linearize(d, ctx, input_ports=["force"])
    d.get_input_port(0).FixValue(ctx, [0.0, 0.0])
    with pytest.raises(ValueError, match="'torque' not found; available: force"):
        linearize(d, ctx, input_ports=["torque"])
    with pytest.raises(ValueError, match="2 components; index 2"):
        linearize(d, ctx, input_ports=["force[2]"])
    with pytest.raises(ValueError, match="method"):
        linearize(d, ctx, method="magic")
    lin = linearize(d, ctx, output_ports=["duffing/accel"])  # internal output port
    assert lin.output_names == ("duffing/accel",)


# ----------------------------------------------------------------- modes
@pytest.mark.parametrize("kind", ["linear_system", "multibody"])
def test_chain_modes_match_closed_form(kind):
    if kind == "linear_system":
        lin, mass = _chain_lin(), chain_matrices()[0]
        res = modes(lin, mass_matrix=mass, state_groups=GROUPS)
    else:
        lin, mass = _chain_mbp_lin()
        res = modes(lin, mass_matrix=mass)
    wn, zeta = chain_closed_form()
    assert len(res.modes) == 2 and not res.real_poles
    got_wn = np.array([m.undamped_frequency_hz for m in res.modes]) * 2 * math.pi
    np.testing.assert_allclose(got_wn, wn, rtol=1e-9)
    np.testing.assert_allclose([m.damping_ratio for m in res.modes], zeta, rtol=1e-8)
    for m, w, z in zip(res.modes, wn, zeta, strict=True):
        assert m.frequency_hz == pytest.approx(w * math.sqrt(1 - z * z) / (2 * math.pi),
                                               rel=1e-9)


def test_energy_fractions_of_chain_modes():
    res = modes(_chain_lin(), mass_matrix=chain_matrices()[0], state_groups=GROUPS)
    wn, _ = chain_closed_form()
    for m, w in zip(res.modes, wn, strict=True):
        r = (2 * K - M * w * w) / K  # x2/x1 in the mode
        share2 = r * r / (1 + r * r)
        assert m.kinetic_fractions["mass2"] == pytest.approx(share2, rel=1e-9)
        # For a classically damped mode K phi = w^2 M phi: strain splits like kinetic.
        assert m.strain_fractions["mass2"] == pytest.approx(share2, rel=1e-9)
        assert m.energy_fractions["mass2"] == pytest.approx(share2, rel=1e-9)
        assert sum(m.energy_fractions.values()) == pytest.approx(1.0, abs=1e-12)
    assert res.modes[0].dominant_group == "mass2"  # in-phase mode: the tip moves most
    assert res.modes[1].dominant_group == "mass1"
    assert res.modes[0].label == "mass2:x1"
    # Without a mass matrix: state-norm fractions (v = lambda q, so the same split).
    res_n = modes(_chain_lin(), state_groups=GROUPS)
    r = (2 * K - M * wn[0] ** 2) / K
    assert res_n.modes[0].energy_fractions["mass2"] == pytest.approx(r * r / (1 + r * r),
                                                                     rel=1e-9)
    assert res_n.modes[0].kinetic_fractions is None


def test_penalty_modes_flagged_by_frequency_and_by_coordinate():
    lin = _chain_lin()
    res = modes(lin, mass_matrix=chain_matrices()[0], state_groups=GROUPS, penalty_hz=5.0)
    assert [m.is_penalty for m in res.modes] == [False, True]
    assert "5 Hz" in res.modes[1].penalty_reason
    assert [m.index for m in res.physical()] == [0]
    res = modes(lin, mass_matrix=chain_matrices()[0], state_groups=GROUPS,
                penalty_coordinates=["mass1"])
    assert [m.is_penalty for m in res.modes] == [False, True]  # 72 % in mass1
    assert res.find("mass2").index == 0


def test_overdamped_poles_reported_as_real():
    wn, z = 10.0, 2.0
    sys = LinearSystem(A=[[0, 1], [-wn * wn, -2 * z * wn]], B=np.zeros((2, 1)),
                       C=np.eye(2), D=np.zeros((2, 1)))
    ctx = sys.CreateDefaultContext()
    sys.get_input_port().FixValue(ctx, [0.0])
    res = modes(linearize(sys, ctx))
    assert not res.modes
    expected = sorted([-wn * (z - math.sqrt(z * z - 1)), -wn * (z + math.sqrt(z * z - 1))],
                      reverse=True)
    np.testing.assert_allclose([p.eigenvalue for p in res.real_poles], expected, rtol=1e-12)
    assert res.real_poles[0].time_constant_s == pytest.approx(-1 / expected[0])


# ----------------------------------------------------------------- MAC and tracking
@settings(max_examples=40, deadline=None)
@given(st.lists(st.complex_numbers(max_magnitude=1e3, allow_nan=False, allow_infinity=False),
                min_size=3, max_size=3),
       st.lists(st.complex_numbers(max_magnitude=1e3, allow_nan=False, allow_infinity=False),
                min_size=3, max_size=3),
       st.complex_numbers(min_magnitude=1e-3, max_magnitude=1e3, allow_nan=False,
                          allow_infinity=False))
def test_mac_properties(a, b, c):
    a, b = np.array(a), np.array(b)
    if np.linalg.norm(a) < 1e-6 or np.linalg.norm(b) < 1e-6:
        return
    assert mac(a, c * a) == pytest.approx(1.0, abs=1e-9)
    v = mac(a, b)
    assert -1e-12 <= v <= 1 + 1e-12
    assert v == pytest.approx(mac(b, a), abs=1e-12)


def test_mac_of_orthogonal_chain_modes_is_zero():
    res = modes(_chain_lin(), mass_matrix=chain_matrices()[0], state_groups=GROUPS)
    shapes = np.column_stack([m.shape[:2] for m in res.modes])  # q-parts, M = m I
    mm = mac(shapes, shapes)
    np.testing.assert_allclose(np.diag(mm), 1.0, atol=1e-12)
    assert mm[0, 1] < 1e-12
    assert mac(np.array([1.0, 0.0]), np.array([0.0, 2.0])) == 0.0


def _two_oscillators(fa, fb, coupling=0.0):
    wa, wb = 2 * math.pi * fa, 2 * math.pi * fb
    Kk = np.array([[wa * wa + coupling, -coupling], [-coupling, wb * wb + coupling]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Kk, -0.02 * np.eye(2)]])
    sys = LinearSystem(A=A, B=np.zeros((4, 1)), C=np.eye(4), D=np.zeros((4, 1)))
    ctx = sys.CreateDefaultContext()
    sys.get_input_port().FixValue(ctx, [0.0])
    return modes(linearize(sys, ctx), state_groups={"a": [0, 2], "b": [1, 3]})


def test_track_modes_follows_a_mode_through_a_frequency_crossing():
    sets = [_two_oscillators(5.0, fb, coupling=1.0) for fb in np.arange(3.1, 7.0, 0.4)]
    track = track_modes(sets, "a")
    np.testing.assert_allclose(track.frequencies_hz, 5.0, rtol=2e-3)
    assert all(label.startswith("a:") for label in track.labels)
    assert track.min_mac > 0.99
    # Following the sorted index instead swaps modes at the crossing.
    by_index = [s.modes[track.indices[0]].frequency_hz for s in sets]
    assert abs(by_index[-1] - 5.0) > 1.0


# ----------------------------------------------------------------- FRF
def _analytic_chain_frf(freqs, beta=BETA):
    Mm, Kk, Cc = chain_matrices(beta=beta)
    out = []
    for f in freqs:
        w = 2 * math.pi * f
        X = np.linalg.solve(Kk - w * w * Mm + 1j * w * Cc, np.array([0.0, 1.0]))
        out.append(X)
    return np.array(out)


@pytest.mark.filterwarnings("ignore::scipy.signal.BadCoefficients")
def test_frf_matches_analytic_and_scipy():
    lin = _chain_lin()
    freqs = np.arange(0.5, 20.0, 0.05)
    x = _analytic_chain_frf(freqs)
    h1 = frf(lin, "shaker_force", "response[0]", freqs)
    np.testing.assert_allclose(h1.response, x[:, 0], rtol=1e-9)
    a1 = frf(lin, "shaker_force", "response[2]", freqs)
    np.testing.assert_allclose(a1.response, -(2 * math.pi * freqs) ** 2 * x[:, 0], rtol=1e-9)
    _, h_sc = scipy.signal.StateSpace(lin.A, lin.B, lin.C[[1]], lin.D[[1]]).freqresp(
        w=2 * math.pi * freqs)
    np.testing.assert_allclose(frf(lin, 0, 1, freqs).response, h_sc, rtol=1e-9)
    assert a1.units == "m/s^2 / N"
    fine = np.arange(0.5, 20.0, 0.002)  # resolves the 0.04 Hz half-power bands
    phase = frf(lin, "shaker_force", "response[0]", fine).phase_deg
    assert phase[0] == pytest.approx(0.0, abs=1.0)  # quasi-static
    # Two modes passed: the unwrapped phase is the principal value less a full turn.
    end = np.degrees(np.angle(_analytic_chain_frf([fine[-1]])[0, 0]))
    assert phase[-1] == pytest.approx(end - 360.0, abs=1e-6)
    d = h1.to_dict()
    assert set(d) >= {"frequencies_hz", "magnitude", "phase_deg", "units"}


def test_frf_matches_time_domain_steady_state():
    beta = 4e-3  # zeta 5-13 %, so the transient is gone after a few seconds
    lin = _chain_lin(beta=beta)
    for f in (2.0, 3.9, 7.0, 12.0):
        builder = DiagramBuilder()
        chain = builder.AddSystem(chain_linear_system(beta=beta))
        sine = builder.AddSystem(Sine(np.array([1.0]), np.array([2 * math.pi * f]),
                                      np.array([0.0])))
        builder.Connect(sine.get_output_port(0), chain.get_input_port(0))
        d = builder.Build()
        sim = Simulator(d)
        ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5",
                                             accuracy=1e-9, max_step_size=0.01), sim)
        ctx = sim.get_mutable_context()
        sim.AdvanceTo(12.0)
        n_per = 64
        times = 12.0 + np.arange(4 * n_per) / (n_per * f)
        y = []
        for t in times:
            sim.AdvanceTo(t)
            y.append(chain.get_output_port(0).Eval(chain.GetMyContextFromRoot(ctx))[2])
        amp, phase, _ = harmonic_fit(times, y, frequency_hz=f)
        h = frf(lin, "shaker_force", "response[2]", [f])
        # The Sine source is sin(wt) = cos(wt - 90 deg).
        assert amp == pytest.approx(h.magnitude[0], rel=0.01)
        dphi = (phase + 90.0 - np.degrees(np.angle(h.response[0])) + 180) % 360 - 180
        assert abs(dphi) < 1.0


# ----------------------------------------------------------------- Campbell
def test_campbell_crossings_of_known_lines(tmp_path):
    radius = 0.38
    speeds = np.arange(0.0, 45.0, 2.0)  # m/s; crossings fall between grid points

    def wheel_hz(v):
        return v / (2 * math.pi * radius)

    f_const = np.full(speeds.shape, 14.0)
    f_lin = 10.0 + 0.05 * speeds
    f_none = np.full(speeds.shape, 60.0)
    f_nan = f_const.copy()
    f_nan[:] = np.nan
    cr = campbell({"steer": f_const, "bounce": f_lin, "high": f_none, "gap": f_nan},
                  speeds, wheel_hz, orders=(1, 2))
    got = {(c.mode, c.order): c for c in cr}
    assert set(got) == {("steer", 1), ("steer", 2), ("bounce", 1), ("bounce", 2)}
    c0 = 2 * math.pi * radius
    assert got["steer", 1].speed == pytest.approx(14.0 * c0, rel=1e-12)
    assert got["steer", 2].speed == pytest.approx(7.0 * c0, rel=1e-12)
    assert got["steer", 1].frequency_hz == pytest.approx(14.0)
    v_b = 10.0 / (1 / c0 - 0.05)
    assert got["bounce", 1].speed == pytest.approx(v_b, rel=1e-12)
    assert got["bounce", 1].frequency_hz == pytest.approx(10 + 0.05 * v_b, rel=1e-12)
    out = plot_campbell(tmp_path / "campbell.png", speeds=speeds,
                        mode_frequencies_vs_speed={"steer": f_const}, wheel_hz_of_speed=wheel_hz,
                        crossings=cr)
    assert out.stat().st_size > 1000
    with pytest.raises(ValueError, match="increasing"):
        campbell({"steer": [1, 2]}, [1.0, 1.0], wheel_hz)


# ----------------------------------------------------------------- animation
def test_mode_animation_writes_standalone_html(tmp_path):
    from nibble_drake.analysis.linear.mode_animation import animate_mode_html

    try:
        from pydrake.geometry import Meshcat

        meshcat = Meshcat()
    except Exception as exc:  # noqa: BLE001 - no sockets in this environment
        pytest.skip(f"Meshcat cannot start here: {exc}")
    d, plant = chain_multibody(with_visualizer_meshcat=meshcat)
    ctx = d.CreateDefaultContext()
    d.get_input_port(0).FixValue(ctx, [0.0, 0.0])
    lin = linearize(d, ctx, output_ports=["state"])
    res = modes(lin, mass_matrix=plant.CalcMassMatrix(plant.GetMyContextFromRoot(ctx)))
    path = animate_mode_html(diagram=d, context=ctx, plant=plant, meshcat=meshcat,
                             mode_shape=res.modes[0].shape,
                             position_indices=lin.state_layout["plant"][:2],
                             path=tmp_path / "mode.html", cycles=1, frames_per_cycle=8)
    text = path.read_text()
    assert text.lstrip().lower().startswith("<!doctype html") or "<html" in text[:2000]
    assert "set_animation" in text
    with pytest.raises(ValueError, match="position entries"):
        animate_mode_html(diagram=d, context=ctx, plant=plant, meshcat=meshcat,
                          mode_shape=res.modes[0].shape, path=tmp_path / "x.html")


def test_nested_diagram_state_names_and_multibody_helpers():
    inner, plant = chain_multibody()
    inner.set_name("corner")
    b = DiagramBuilder()
    b.AddSystem(inner)
    lag = b.AddSystem(LinearSystem(A=[[-5.0]], B=np.zeros((1, 1)), C=[[1.0]], D=[[0.0]]))
    lag.set_name("lag")
    b.ExportInput(inner.GetInputPort("actuation"), "actuation")
    b.ExportInput(lag.get_input_port(), "lag_in")
    b.ExportOutput(inner.GetOutputPort("state"), "state")
    d = b.Build()
    ctx = d.CreateDefaultContext()
    d.GetInputPort("actuation").FixValue(ctx, [0.0, 0.0])
    d.GetInputPort("lag_in").FixValue(ctx, [0.0])
    lin = linearize(d, ctx, output_ports=["corner/plant/state[1]"])
    assert lin.state_names == ("corner/plant.slide1_x", "corner/plant.slide2_x",
                               "corner/plant.slide1_v", "corner/plant.slide2_v", "lag.x0")
    P, V = multibody_coordinates(lin, plant, path="corner/plant")
    assert (P, V) == ([0, 1], [2, 3])
    groups = state_groups_matching(lin.state_names, {"base": ["slide1"], "tip": ["slide2"],
                                                     "filter": ["lag"]})
    assert groups == {"base": [0, 2], "tip": [1, 3], "filter": [4]}
    mass = plant.CalcMassMatrix(plant.GetMyContextFromRoot(ctx))
    res = modes(lin, mass_matrix=mass, position_indices=P, velocity_indices=V,
                state_groups=groups)
    wn, _ = chain_closed_form()
    np.testing.assert_allclose([m.undamped_frequency_hz * 2 * math.pi for m in res.modes],
                               wn, rtol=1e-9)
    assert res.real_poles[0].eigenvalue == pytest.approx(-5.0)
    assert res.real_poles[0].dominant_coordinate == "lag.x0"
    # Joint coordinates: q2 is the stretch of the tip spring, so the strain split
    # differs from the absolute-coordinate one, but both shares still sum to one.
    for m in res.modes:
        assert sum(m.energy_fractions.values()) == pytest.approx(1.0, abs=1e-12)
        assert m.energy_fractions["filter"] == 0.0
    with pytest.raises(ValueError, match="no subsystem"):
        multibody_coordinates(lin, plant)
