"""The nonuniform rigid-ring tire: analytic limits, energy, the HSU rig, AutoDiff."""

import dataclasses as dc
import math

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import (
    DiagramBuilder,
    InputPortSelection,
    OutputPortSelection,
)
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Linearize,
    LinearSystem,
    LogVectorOutput,
)

from nibble_drake.diagrams.hsu_rig import build_hsu_rig, fit_harmonics, simulate_hsu
from nibble_drake.errors import InputError
from nibble_drake.params import Nonuniformity, SidewallElement, TireParams
from nibble_drake.systems.tire import (
    SOURCES,
    NonuniformTire,
    model1_steady_state,
    set_periodic_initial_state,
)

TIRE = TireParams()
LOAD = 6960.0  # N
V75 = 75 * 0.44704  # m/s


def omega(speed, tire=TIRE):
    return speed / tire.rolling_radius


def run(diagram, t_end, *, scheme="runge_kutta3", accuracy=1e-6, periodic=True,
        context_setup=None):
    sim = Simulator(diagram)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme=scheme, accuracy=accuracy,
                                         max_step_size=5e-3, use_error_control=True), sim)
    if periodic:
        set_periodic_initial_state(diagram.GetSubsystemByName("tire"), sim.get_mutable_context())
    if context_setup is not None:
        context_setup(sim.get_mutable_context())
    sim.Initialize()
    sim.AdvanceTo(t_end)
    return sim


def tail_log(diagram, sim, name, t0):
    log = diagram.loggers[name].FindLog(sim.get_context())
    t, y = log.sample_times(), log.data()
    keep = t >= t0 - 1e-9
    return t[keep], y[:, keep]


# ------------------------------------------------------------ analytic limits
@pytest.mark.parametrize("mph,angle", [(40.0, 0.0), (75.0, 0.5)])
def test_rim_weight_on_hsu_rig_is_m_rh_omega_squared(mph, angle):
    v = mph * 0.44704
    m = 0.028
    r = simulate_hsu(tire=TIRE, nonuniformity=Nonuniformity(rim_mass=m, rim_angle=angle),
                     speed=v, static_load=LOAD)
    expected = m * TIRE.rim_radius * omega(v) ** 2
    assert r.t1h == pytest.approx(expected, rel=1e-2)
    assert r.r1h == pytest.approx(expected, rel=1e-2)
    assert r.mean_fz == pytest.approx(LOAD, rel=1e-6)  # the spindle carries the load
    # Weight at angle a sits at Omega t + a from the contact point (straight down):
    # Fz = -F cos(Omega t + a) = F cos(Omega t - (pi - a)).
    assert math.remainder(r.r1h_phase - (math.pi - angle), 2 * math.pi) == \
        pytest.approx(0.0, abs=1e-3)


def test_model1_matches_its_closed_form_steady_state():
    # Drake time-domain integration of the general (absolute-coordinate) equations with
    # the time-variant terms dropped, from rest, against the closed form.
    v, m, a = 20.0, 0.05, 0.7
    closed = model1_steady_state(TIRE, speed=v, tread_mass=m, tread_angle=a)
    r = simulate_hsu(tire=TIRE, nonuniformity=Nonuniformity(tread_mass=m, tread_angle=a),
                     speed=v, static_load=0.0, model="model1", time_variant=False,
                     periodic_start=False, settle=0.4, integration_scheme="radau3",
                     accuracy=1e-7)
    assert r.t1h == pytest.approx(closed["t1h"], rel=1e-2)
    assert r.r1h == pytest.approx(closed["r1h"], rel=1e-2)
    assert math.remainder(r.t1h_phase - closed["t1h_phase"], 2 * math.pi) == \
        pytest.approx(0.0, abs=1e-2)
    assert math.remainder(r.r1h_phase - closed["r1h_phase"], 2 * math.pi) == \
        pytest.approx(0.0, abs=1e-2)
    # Stutts et al.: tangential exceeds radial (contact damping holds the ring radially).
    assert closed["t1h"] > closed["r1h"]


def _undamped(tire):
    big = 1e14  # Maxwell dampers so stiff the branches are pure springs

    def elem(e):
        return SidewallElement(k=e.k, c_v=0.0, k1=e.k1, c1=big, k2=e.k2, c2=big)

    return dc.replace(tire, tangential=elem(tire.tangential), radial=elem(tire.radial),
                      torsional=elem(tire.torsional), contact_damping=0.0)


@pytest.mark.parametrize("condition", ["road", "shop"])
def test_energy_conserved_without_damping_or_excitation(condition):
    tire = _undamped(TIRE)
    builder = DiagramBuilder()
    t = builder.AddNamedSystem("tire", NonuniformTire(
        tire=tire, nonuniformity=Nonuniformity(), speed=V75, condition=condition,
        hub_spin="free", static_load=LOAD))
    hub = builder.AddSystem(ConstantVectorSource(np.zeros(4)))
    builder.Connect(hub.get_output_port(), t.GetInputPort("hub_state"))
    diagram = builder.Build()
    n = t.model.n
    x0 = np.zeros(t.model.block_size)
    x0[:n] = 1e-3 * np.arange(1, n + 1)  # displaced ring and hub
    x0[n:2 * n] = 0.05 * np.arange(n, 0, -1)  # and moving
    x0[2 * n:] = [30.0, -20.0, 15.0, 10.0, 2.0, -1.0]  # pre-stretched Maxwell springs

    def energy(acc):
        sim = Simulator(diagram)
        ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", accuracy=acc,
                                             max_step_size=1e-3), sim)
        ctx = sim.get_mutable_context()
        t.GetMyMutableContextFromRoot(ctx).SetContinuousState(x0)
        e0 = sum(t.GetOutputPort("energy").Eval(t.GetMyContextFromRoot(ctx)))
        drift = 0.0
        for te in np.linspace(0.01, 0.15, 8):
            sim.AdvanceTo(te)
            e = sum(t.GetOutputPort("energy").Eval(t.GetMyContextFromRoot(sim.get_context())))
            drift = max(drift, abs(e - e0) / e0)
        return e0, drift

    e0, tight = energy(1e-9)
    print(f"energy {e0:.4f} J, relative drift {tight:.2e}")
    assert e0 > 0.1  # a real amount of energy sloshing between ring, hub and springs
    assert tight < 1e-6
    # With the tire's own damping the same start loses most of its energy.
    builder = DiagramBuilder()
    td = builder.AddNamedSystem("tire", NonuniformTire(
        tire=TIRE, nonuniformity=Nonuniformity(), speed=V75, condition=condition,
        hub_spin="free", static_load=LOAD))
    builder.Connect(builder.AddSystem(ConstantVectorSource(np.zeros(4))).get_output_port(),
                    td.GetInputPort("hub_state"))
    dd = builder.Build()
    sim = Simulator(dd)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="radau3", accuracy=1e-6), sim)
    td.GetMyMutableContextFromRoot(sim.get_mutable_context()).SetContinuousState(x0)
    sim.AdvanceTo(0.3)
    e = sum(td.GetOutputPort("energy").Eval(td.GetMyContextFromRoot(sim.get_context())))
    assert e < 0.5 * e0


def test_each_maxwell_branch_dissipates_positive_energy_per_cycle():
    nu = Nonuniformity(tread_mass=0.03, runout_amplitude=1e-3, runout_angle=1.0)
    diagram = build_hsu_rig(tire=TIRE, nonuniformity=nu, speed=V75, static_load=LOAD,
                            log_period=2 * math.pi / omega(V75) / 128, logged=["sidewall"])
    period = 2 * math.pi / omega(V75)
    t0 = 2 * period
    sim = run(diagram, t0 + 2 * period, accuracy=1e-6)
    t, y = tail_log(diagram, sim, "sidewall", t0)
    t, y = t[:2 * 128], y[:, :2 * 128]
    rates = y[3:6]
    forces = y[6:12]
    dampers = [TIRE.tangential.c1, TIRE.tangential.c2, TIRE.radial.c1, TIRE.radial.c2,
               TIRE.torsional.c1, TIRE.torsional.c2]
    span = 2 * period
    for i in range(6):
        # Work done on branch i by the sidewall deflection, per cycle (periodic samples:
        # the rectangle rule is the exact Fourier quadrature).
        work = np.mean(forces[i] * rates[i // 2]) * span / 2
        dissipated = np.mean(forces[i] ** 2 / dampers[i]) * span / 2
        assert work > 0
        # Energy balance of the branch: its spring's energy is periodic, so all the work
        # goes into its damper.
        assert work == pytest.approx(dissipated, rel=1e-2)


def test_tread_mass_gives_more_tangential_than_radial_force():
    r = simulate_hsu(tire=TIRE, nonuniformity=Nonuniformity(tread_mass=0.028),
                     speed=V75, static_load=LOAD)
    assert r.t1h > 1.05 * r.r1h
    # The ring's centrifugal force m R Omega^2 splits: radially the contact patch takes
    # part of it to the ground; tangentially the no-slip ring pushes it all into the hub.
    f = 0.028 * TIRE.rolling_radius * omega(V75) ** 2
    assert r.r1h < f < r.t1h


def test_runout_at_low_speed_is_contact_in_series_with_sidewall():
    a_r = 1e-3
    v = 1.0 * 0.44704
    w = omega(v)
    r = simulate_hsu(tire=TIRE, nonuniformity=Nonuniformity(runout_amplitude=a_r),
                     speed=v, static_load=LOAD, periods=1)
    rd = TIRE.radial
    # Sidewall complex stiffness at the wheel frequency (elastic + viscous + Maxwell)
    # in series with the contact patch; the ring's inertia is negligible at 1 mph.
    k_sw = rd.k + 1j * w * rd.c_v + sum(k * 1j * w * c / k / (1 + 1j * w * c / k)
                                        for k, c in ((rd.k1, rd.c1), (rd.k2, rd.c2)))
    k_c = TIRE.contact_stiffness + 1j * w * TIRE.contact_damping
    assert r.r1h == pytest.approx(abs(k_sw * k_c / (k_sw + k_c)) * a_r, rel=1e-2)
    elastic = rd.k * TIRE.contact_stiffness / (rd.k + TIRE.contact_stiffness) * a_r
    assert r.r1h == pytest.approx(elastic, rel=0.06)
    # Under load the eccentric ring rolls on a varying radius: T1H = W A_R / R.
    assert r.t1h == pytest.approx(LOAD * a_r / TIRE.rolling_radius, rel=2e-2)
    # And run-out dominates R1H at low speed (20 mph) over a 28 g tread or rim mass.
    v20 = 20 * 0.44704
    ro = simulate_hsu(tire=TIRE, nonuniformity=Nonuniformity(runout_amplitude=a_r),
                      speed=v20, static_load=LOAD)
    mass = simulate_hsu(tire=TIRE, nonuniformity=Nonuniformity(tread_mass=0.028,
                                                                 rim_mass=0.028),
                        speed=v20, static_load=LOAD)
    assert ro.r1h > 10 * mass.r1h


def test_stiffness_variation_acts_on_the_static_deflection():
    # A contact stiffness k_T (1 + s cos(2 psi)) at fixed hub: R2H ~ s W below resonance.
    s2 = 0.02
    r = simulate_hsu(tire=TIRE, nonuniformity=Nonuniformity(stiffness_variation_2h=s2),
                     speed=40 * 0.44704, static_load=LOAD)
    assert r.r2h == pytest.approx(s2 * LOAD, rel=0.1)
    assert r.r1h < 1e-3 * r.r2h


def test_shop_condition_tread_mass_whirl_matches_single_dof_closed_form():
    # In the air (no contact) with the hub driven, the ring's fore-aft translation is a
    # single DOF on the tangential sidewall: (m_T+m) x'' + k*(w) x = m R W^2 (-sin psi).
    m = 0.03
    v = V75
    w = omega(v)
    builder = DiagramBuilder()
    t = builder.AddNamedSystem("tire", NonuniformTire(
        tire=TIRE, nonuniformity=Nonuniformity(tread_mass=m), speed=v, condition="shop",
        time_variant=False))
    builder.Connect(builder.AddSystem(ConstantVectorSource(np.zeros(4))).get_output_port(),
                    t.GetInputPort("hub_state"))
    period = 2 * math.pi / w
    logger = LogVectorOutput(t.GetOutputPort("hub_force"), builder, period / 64)
    diagram = builder.Build()
    diagram.loggers = {"hub_force": logger}
    # Started on the frequency-domain periodic state, the integration must stay on it.
    sim = run(diagram, 3 * period, accuracy=1e-7)
    tt, f = tail_log(diagram, sim, "hub_force", 1 * period)
    _, hx = fit_harmonics(tt[:128], f[0, :128], w)
    _, hz = fit_harmonics(tt[:128], f[1, :128], w)
    for e, amp in ((TIRE.tangential, hx[1][0]), (TIRE.radial, hz[1][0])):
        k = e.k + 1j * w * e.c_v + sum(kk * 1j * w * cc / kk / (1 + 1j * w * cc / kk)
                                       for kk, cc in ((e.k1, e.c1), (e.k2, e.c2)))
        expected = abs(k / (k - (TIRE.ring_mass + m) * w * w)) * m * TIRE.rolling_radius * w * w
        assert amp == pytest.approx(expected, rel=1e-2)
    assert diagram.GetSubsystemByName("tire").model.static_load == 0.0  # no contact


def test_split_contributions_sum_to_the_total_hub_force():
    nu = Nonuniformity(rim_mass=0.01, tread_mass=0.028, runout_amplitude=5e-4,
                       stiffness_variation_2h=0.01, rim_angle=1.0, runout_angle=2.0)
    period = 2 * math.pi / omega(V75)
    names = ["hub_force", "hub_force_rim_mass"] + [f"hub_force_{s}" for s in SOURCES]
    diagram = build_hsu_rig(tire=TIRE, nonuniformity=nu, speed=V75, static_load=LOAD,
                            split_contributions=True, log_period=period / 32, logged=names)
    sim = run(diagram, 3 * period, accuracy=1e-5)
    total = tail_log(diagram, sim, "hub_force", 1 * period)[1]
    parts = sum(tail_log(diagram, sim, n, 1 * period)[1] for n in names[1:])
    total = total - np.array([[0.0], [LOAD]])
    scale = np.max(np.abs(total), axis=1)
    assert np.all(scale > 10.0)
    assert np.max(np.abs(parts - total), axis=1) == pytest.approx([0, 0], abs=0.01 * scale.min())
    # The hub is held: the hub-motion copy stays at rest.
    motion = tail_log(diagram, sim, "hub_force_hub_motion", 1 * period)[1]
    assert np.max(np.abs(motion)) < 1e-9


# ------------------------------------------------------- Drake conventions
def test_tire_converts_to_autodiff_and_has_no_false_feedthrough():
    for condition in ("road", "shop"):
        t = NonuniformTire(tire=TIRE, nonuniformity=Nonuniformity(tread_mass=0.02,
                                                                  runout_amplitude=1e-3),
                           speed=V75, condition=condition, static_load=LOAD,
                           split_contributions=True)
        ad = t.ToAutoDiffXd()
        ctx = ad.CreateDefaultContext()
        ad.GetInputPort("hub_state").FixValue(ctx, np.zeros(4))
        ad.EvalTimeDerivatives(ctx)
        ad.GetOutputPort("hub_force").Eval(ctx)
        hub = t.GetInputPort("hub_state").get_index()
        assert not t.HasDirectFeedthrough(hub, t.GetOutputPort("ring_state").get_index())
        assert t.HasDirectFeedthrough(hub, t.GetOutputPort("hub_force").get_index())


def test_hsu_rig_linearises_and_matches_a_numerical_jacobian():
    diagram = build_hsu_rig(tire=TIRE, nonuniformity=Nonuniformity(), speed=V75,
                            static_load=LOAD)
    ctx = diagram.CreateDefaultContext()
    lin = Linearize(diagram, ctx, input_port_index=InputPortSelection.kNoInput,
                    output_port_index=diagram.GetOutputPort("hub_force").get_index())
    A = lin.A()
    x0 = ctx.get_continuous_state_vector().CopyToVector()
    h = 1e-6
    J = np.zeros_like(A)
    for j in range(len(x0)):
        for sgn in (1, -1):
            c = ctx.Clone()
            x = x0.copy()
            x[j] += sgn * h
            c.SetContinuousState(x)
            J[:, j] += sgn * diagram.EvalTimeDerivatives(c).CopyToVector() / (2 * h)
    assert np.allclose(A, J, rtol=1e-5, atol=1e-6 * np.abs(A).max())
    eig = np.linalg.eigvals(A)
    assert np.all(eig.real < 0)  # a rolling uniform tire on a held hub is stable
    # With nonuniformity the orbit is not an equilibrium; a snapshot still linearises.
    diagram = build_hsu_rig(tire=TIRE, nonuniformity=Nonuniformity(tread_mass=0.03),
                            speed=V75, static_load=LOAD)
    ctx = diagram.CreateDefaultContext()
    lin = Linearize(diagram, ctx, input_port_index=InputPortSelection.kNoInput,
                    output_port_index=OutputPortSelection.kNoOutput,
                    equilibrium_check_tolerance=np.inf)
    assert lin.A().shape == A.shape


def test_tire_closes_a_loop_with_a_hub_on_a_suspension_spring():
    # A hub mass on a fore-aft and a vertical spring, driven by the tire: no algebraic
    # loop, and the compliant hub lowers T1H of a tread mass (thesis ch. 6).
    # Hub modes at 5.6 Hz (fore-aft) and 5 Hz (vertical), below the 14 Hz wheel order.
    mh, kx, kz, c = 40.0, 5e4, 4e4, 3000.0
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-kx / mh, 0, -c / mh, 0],
                  [0, -kz / mh, 0, -c / mh]])
    B = np.array([[0, 0], [0, 0], [1 / mh, 0], [0, 1 / mh]])
    builder = DiagramBuilder()
    t = builder.AddNamedSystem("tire", NonuniformTire(
        tire=TIRE, nonuniformity=Nonuniformity(tread_mass=0.028), speed=V75,
        static_load=0.0))
    hub = builder.AddNamedSystem("hub", LinearSystem(A, B, np.eye(4), np.zeros((4, 2))))
    builder.Connect(hub.get_output_port(), t.GetInputPort("hub_state"))
    builder.Connect(t.GetOutputPort("hub_force"), hub.get_input_port())
    period = 2 * math.pi / omega(V75)
    logger = LogVectorOutput(t.GetOutputPort("hub_force"), builder, period / 32)
    diagram = builder.Build()
    diagram.loggers = {"hub_force": logger}
    sim = run(diagram, 10 * period, accuracy=1e-5)
    tt, f = tail_log(diagram, sim, "hub_force", 6 * period)
    _, hx = fit_harmonics(tt[:128], f[0, :128], omega(V75))
    fixed = simulate_hsu(tire=TIRE, nonuniformity=Nonuniformity(tread_mass=0.028),
                         speed=V75, static_load=0.0)
    assert 0.3 * fixed.t1h < hx[1][0] < fixed.t1h


def test_make_tire_uses_the_operating_point():
    from nibble_drake.params import Vehicle
    from nibble_drake.systems.tire import make_tire

    v = Vehicle()
    t = make_tire(v, "left")
    assert t.model.nu.rim_mass == pytest.approx(0.028)  # the 28 g test weight
    assert t.model.omega == pytest.approx(v.operating.speed / v.tire.rolling_radius)
    assert t.model.static_load == v.suspension.corner_load
    shop = make_tire(v, "right", condition="shop")
    assert shop.model.static_load == 0.0 and shop.model.hub_spin == "driven"
    assert shop.model.n == 3  # x_T, z_T, phi_T
    with pytest.raises(InputError, match="side"):
        make_tire(v, "middle")


@pytest.mark.slow
def test_periodic_start_and_accuracy_refinement_converge():
    # The 0.3 s settle from the frequency-domain periodic start against a start from rest
    # settled for eight Maxwell relaxation times, and a 100x tighter accuracy.
    nu = Nonuniformity(tread_mass=0.028, runout_amplitude=5e-4, stiffness_variation_2h=0.02)
    fast = simulate_hsu(tire=TIRE, nonuniformity=nu, speed=V75, static_load=LOAD)
    rest = simulate_hsu(tire=TIRE, nonuniformity=nu, speed=V75, static_load=LOAD,
                        periodic_start=False)
    tight = simulate_hsu(tire=TIRE, nonuniformity=nu, speed=V75, static_load=LOAD,
                         accuracy=1e-7)
    for other in (rest, tight):
        for key in ("t1h", "r1h", "t2h", "r2h"):
            assert getattr(fast, key) == pytest.approx(getattr(other, key), rel=1e-4)
