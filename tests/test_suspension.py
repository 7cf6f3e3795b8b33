"""The double-wishbone corner: curb geometry, loop closure, modes, linearisation, mirroring."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Sine, VectorLogSink
from scipy.optimize import brentq

from nibble_drake.diagrams.suspension_rig import (
    OUT,
    build_suspension_rig,
    corner_modes,
    frequency_response,
    linearize_rig,
    solve_static,
    wheel_travel_study,
)
from nibble_drake.systems.suspension import add_suspension, corner_report
from nibble_drake.vehicle import with_parameter


@pytest.fixture(scope="module")
def rig(vehicle):
    return build_suspension_rig(vehicle)


@pytest.fixture(scope="module")
def curb(rig):
    return solve_static(rig)


@pytest.fixture(scope="module")
def lin(rig, curb):
    return linearize_rig(rig, curb)


def _hand_geometry(vehicle, lca_angle=None):
    """Table 4.1 by hand: rigid arms, lower arm at the curb angle, toe 0."""
    s = vehicle.suspension
    g = s.geometry
    lca_angle = s.curb_lca_angle if lca_angle is None else lca_angle

    def rx(p, a):
        return np.array([p[0], p[1] * math.cos(a) - p[2] * math.sin(a),
                         p[1] * math.sin(a) + p[2] * math.cos(a)])

    lbj = rx(g.lca_ball_joint, lca_angle)
    span = g.knuckle_upper_joint[2]
    au = brentq(lambda a: np.linalg.norm(np.array(g.ua_origin) + rx(g.uca_ball_joint, a)
                                         - lbj) - span, -0.3, 0.3)
    ubj = np.array(g.ua_origin) + rx(g.uca_ball_joint, au)
    k = (ubj - lbj) / span
    phi = math.asin(k[0])
    theta = math.atan2(-k[1], k[2])
    # SP frame: rotation theta about x, then phi about the new y (App. C)
    Rx = np.array([[1, 0, 0], [0, math.cos(theta), -math.sin(theta)],
                   [0, math.sin(theta), math.cos(theta)]])
    Ry = np.array([[math.cos(phi), 0, math.sin(phi)], [0, 1, 0],
                   [-math.sin(phi), 0, math.cos(phi)]])
    wc = lbj + Rx @ Ry @ np.array(g.wheel_centre)
    contact = wc - np.array([0, 0, vehicle.tire.rolling_radius])
    ground = lbj + k * (contact[2] - lbj[2]) / k[2]
    tr_outer = lbj + Rx @ Ry @ np.array(g.knuckle_tie_rod_joint)
    return {
        "caster_deg": math.degrees(math.atan(-k[0] / k[2])),
        "kpi_deg": math.degrees(math.atan(-k[1] / k[2])),
        "scrub_mm": 1e3 * (contact[1] - ground[1]),
        "trail_mm": 1e3 * (ground[0] - contact[0]),
        "tie_rod_distance": float(np.linalg.norm(tr_outer - np.array(g.tie_rod_inner_joint))),
        "theta": theta,
        "kingpin": k, "lower_joint": lbj, "tie_rod_outer": tr_outer,
    }


def test_curb_alignment_matches_hand_calculation(rig, curb, vehicle):
    hand = _hand_geometry(vehicle)
    al = corner_report(curb, rig.model, "left")["alignment"]
    # The static solution carries bushing and tie-rod compliance under the
    # curb load, so agree to a few hundredths of a degree / a fraction of a mm.
    # measured +0.064 deg, +0.027 deg, -0.19 mm, +0.21 mm; tolerances 1.4-1.8x that
    assert math.degrees(al["caster"]) == pytest.approx(hand["caster_deg"], abs=0.1)
    assert math.degrees(al["kpi"]) == pytest.approx(hand["kpi_deg"], abs=0.05)
    assert 1e3 * al["scrub"] == pytest.approx(hand["scrub_mm"], abs=0.3)
    assert 1e3 * al["trail"] == pytest.approx(hand["trail_mm"], abs=0.3)
    # Spin axis = corner y at the rigid curb configuration: camber and toe are
    # only what compliance adds (small), toe from the tie rod's static stretch.
    assert abs(math.degrees(al["camber"])) < 0.1
    # Signs (systems/suspension/loads.py): tie-rod force tension positive, toe > 0 toe-in. The
    # outer tie-rod joint is ahead of the kingpin (knuckle x = +0.131 m), so a compressed
    # (shortened) rod pulls the front of the wheel inboard: toe-in. toe = G * stretch with
    # G = d(toe)/d(rod length) < 0 for a rigid turn about the kingpin (a convention of
    # opposite signs, not a bug; measured G = -7.40 /m, about -1/lever, lever 0.141 m).
    stretch = corner_report(curb, rig.model, "left")["tie_rod_force"] \
        / vehicle.suspension.tie_rod_stiffness
    k, lbj, outer = hand["kingpin"], hand["lower_joint"], hand["tie_rod_outer"]
    rod = outer - np.asarray(vehicle.suspension.geometry.tie_rod_inner_joint)
    G = np.cross(k, [0.0, 1.0, 0.0])[0] / (np.cross(k, outer - lbj) @ rod / np.linalg.norm(rod))
    assert stretch < 0 and al["toe"] > 0  # measured -0.385 mm, +3.42e-3 rad
    # The rest of the toe is the arms' and joints' compliance: what remains with a 30x
    # stiffer rod (the stiff rod's own small stretch taken off), measured +0.67e-3 rad.
    stiff = with_parameter(vehicle, "suspension.tie_rod_stiffness",
                           30 * vehicle.suspension.tie_rod_stiffness)
    stiff_rig = build_suspension_rig(stiff)
    rep = corner_report(solve_static(stiff_rig), stiff_rig.model, "left")
    rest = rep["alignment"]["toe"] - G * rep["tie_rod_force"] / stiff.suspension.tie_rod_stiffness
    # measured 3.416e-3 against 2.849e-3 (rod) + 0.667e-3 (rest) = 3.517e-3: -2.9 %;
    # tolerance 6 % (a wrong sign of the rod's share gives -2.2e-3)
    assert al["toe"] == pytest.approx(G * stretch + rest, rel=0.06)
    # Sanity of the hand numbers themselves (Table 4.1 read as documented).
    assert 5.0 < hand["caster_deg"] < 8.0 and 12.0 < hand["kpi_deg"] < 17.0


def test_curb_height_rule_matches_tie_rod_free_length(vehicle):
    # decisions.md: the curb lower-arm angle is where the zero-toe tie-rod
    # joint distance equals the Table 4.2 free length.
    hand = _hand_geometry(vehicle)
    assert hand["tie_rod_distance"] == pytest.approx(
        vehicle.suspension.tie_rod_free_length, abs=5e-5)


def test_curb_is_static_equilibrium_with_documented_load(rig, curb, vehicle):
    plant = rig.model.plant
    pctx = plant.GetMyContextFromRoot(curb)
    vdot = plant.EvalTimeDerivatives(pctx).get_vector().CopyToVector()[plant.num_positions():]
    assert np.max(np.abs(vdot)) < 1e-3
    # Vertical balance: road load = weights + ... only through the arms; the
    # strut force times its lever reacts it. Check the global balance instead:
    # the chassis reactions are not needed; the curb wheel centre is where it is.
    rep = corner_report(curb, rig.model, "left")
    assert rep["strut_force"] > vehicle.suspension.corner_load  # lever ratio > 1
    assert rep["upper_joint_gap"] < 1e-4  # m: at most 0.1 mm at curb


def test_upper_joint_gap_small_over_wheel_travel(vehicle):
    travel = wheel_travel_study(vehicle, travel_m=0.05, n=5)
    assert min(travel["travel_mm"]) <= -50.0 and max(travel["travel_mm"]) >= 50.0
    assert max(travel["upper_joint_gap_mm"]) <= 0.1
    # camber and toe change smoothly with travel (kinematic curves, no jumps)
    assert np.all(np.abs(np.diff(travel["camber_deg"])) < 1.0)
    assert np.all(np.abs(np.diff(travel["toe_deg"])) < 0.5)


def test_penalty_modes_above_150_hz_and_labelled(rig, lin, vehicle):
    modes = corner_modes(rig, lin)
    penalty = [m for m in modes if m["label"] == "loop closure (penalty)"]
    physical = [m for m in modes if m["label"] not in ("loop closure (penalty)",
                                                       "bushing radial")]
    assert len(penalty) >= 2
    assert min(m["frequency_hz"] for m in penalty) > 150.0
    assert max(m["frequency_hz"] for m in physical) < 150.0
    # Independent check of the labels: quadrupling the penalty stiffness
    # doubles the penalty frequencies and leaves the physical modes alone.
    stiff = with_parameter(vehicle, "suspension.ball_joint_stiffness",
                           4 * vehicle.suspension.ball_joint_stiffness)
    rig4 = build_suspension_rig(stiff)
    modes4 = corner_modes(rig4, linearize_rig(rig4, solve_static(rig4)))
    phys4 = [m for m in modes4 if m["label"] not in ("loop closure (penalty)",
                                                     "bushing radial")]
    for m in (m for m in physical if not m["overdamped"]):
        m4 = min(phys4, key=lambda x: abs(x["frequency_hz"] - m["frequency_hz"]))
        assert m4["frequency_hz"] == pytest.approx(m["frequency_hz"], rel=0.02)
    lowest4 = min(m["frequency_hz"] for m in modes4 if m["label"] == "loop closure (penalty)")
    assert lowest4 > 1.6 * min(m["frequency_hz"] for m in penalty)


def test_corner_modes_in_band_are_named(rig, lin):
    modes = [m for m in corner_modes(rig, lin) if not m["overdamped"]]
    labels = {m["label"]: m for m in modes if m["frequency_hz"] < 150}
    assert {"wheel hop (vertical)", "fore-aft", "toe about kingpin"} <= set(labels)
    # hand estimate of the toe mode (issue 5): K_tr * lever^2 / I_t ~ 17 Hz
    toe = labels["toe about kingpin"]
    assert 10.0 < toe["frequency_hz"] < 25.0 and toe["damping_ratio"] < 0.2


def test_free_toe_gives_ten_times_locked_tie_rod_force(vehicle):
    freqs = [12.0, 13.8, 16.0]
    res = {}
    for toe in ("free", "locked"):
        r = build_suspension_rig(vehicle, toe=toe)
        H = frequency_response(linearize_rig(r, solve_static(r)), freqs, direction="fore_aft")
        res[toe] = np.abs(H[:, OUT["tie_rod_force"]])
    assert np.all(res["free"] >= 10 * res["locked"])


def test_autodiff_linearisation_matches_static_finite_differences(rig, curb, lin):
    # Static compliance -C A^-1 B against central differences of the static solve.
    A, B, C = lin.A(), lin.B(), lin.C()
    lin_static = -C @ np.linalg.solve(A, B)
    for col, df in ((0, 100.0), (1, 100.0)):
        f = np.zeros(2)
        f[col] = df
        plus = rig.outputs(solve_static(rig, hub_force=f, context=curb))
        minus = rig.outputs(solve_static(rig, hub_force=-f, context=curb))
        for name in ("hub_x", "hub_z", "tie_rod_force", "toe_angle"):
            fd = (plus[name] - minus[name]) / (2 * df)
            assert lin_static[OUT[name], col] == pytest.approx(fd, rel=0.02, abs=1e-9)


def test_time_domain_spot_check_matches_frf(vehicle, lin):
    f_hz, amp = 10.0, 200.0
    H = frequency_response(lin, [f_hz], direction="fore_aft")[0]
    fresh = build_suspension_rig(vehicle)  # its diagram becomes a subsystem below
    curb = solve_static(fresh)
    builder = DiagramBuilder()
    r = builder.AddSystem(fresh.diagram)
    src = builder.AddSystem(Sine(np.array([amp, 0.0]), np.full(2, 2 * np.pi * f_hz),
                                 np.zeros(2)))
    builder.Connect(src.get_output_port(0), r.GetInputPort("hub_force"))
    log = builder.AddSystem(VectorLogSink(len(OUT)))
    builder.Connect(r.GetOutputPort("rig_outputs"), log.get_input_port())
    diagram = builder.Build()
    sim = Simulator(diagram)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="radau3", accuracy=1e-5,
                                         max_step_size=2e-3), sim)
    ctx = sim.get_mutable_context()
    ctx.SetContinuousState(curb.get_continuous_state_vector().CopyToVector())
    sim.Initialize()
    sim.AdvanceTo(2.0)
    data = log.FindLog(ctx)
    t, y = data.sample_times(), data.data()
    tail = t >= 2.0 - 5 / f_hz  # five periods of the settled tail
    basis = np.column_stack([np.cos(2 * np.pi * f_hz * t[tail]),
                             np.sin(2 * np.pi * f_hz * t[tail]), np.ones(tail.sum())])
    for name in ("tie_rod_force", "toe_angle", "hub_x"):
        coef, *_ = np.linalg.lstsq(basis, y[OUT[name], tail], rcond=None)
        assert np.hypot(coef[0], coef[1]) == pytest.approx(amp * abs(H[OUT[name]]), rel=0.03)


def test_diagram_converts_to_autodiff_and_ports_have_no_false_feedthrough(rig):
    assert rig.diagram.ToAutoDiffXd() is not None
    loads = rig.model.loads
    hub_in = loads.GetInputPort("left_hub_force").get_index()
    for out in ("left_hub_state", "left_toe_angle", "left_tie_rod_force"):
        assert not loads.HasDirectFeedthrough(hub_in, loads.GetOutputPort(out).get_index())
    rack = loads.GetInputPort("rack_state").get_index()
    assert not loads.HasDirectFeedthrough(rack, loads.GetOutputPort("left_hub_state")
                                          .get_index())


def test_mirrored_two_corner_plant(vehicle):
    builder = DiagramBuilder()
    model = add_suspension(builder, vehicle, sides=("left", "right"))
    for side in ("left", "right"):
        builder.ExportInput(model.loads.GetInputPort(f"{side}_hub_force"), f"{side}_hub_force")
    builder.ExportInput(model.loads.GetInputPort("rack_state"), "rack_state")
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    plant, loads = model.plant, model.loads
    pctx = plant.GetMyMutableContextFromRoot(ctx)
    lctx = loads.GetMyContextFromRoot(ctx)
    diagram.GetInputPort("rack_state").FixValue(ctx, np.zeros(2))
    # same hub force (fore-aft and vertical, corner frames) on both sides
    for side in ("left", "right"):
        diagram.GetInputPort(f"{side}_hub_force").FixValue(ctx, np.array([150.0, -80.0]))
    model.set_curb_state(pctx)
    nq = plant.num_positions()
    xdot = plant.EvalTimeDerivatives(pctx).get_vector().CopyToVector()
    iL, iR = model.state_indices("left"), model.state_indices("right")
    mirror = {"lca_slide": 1, "lca_pivot": 1, "uca_slide": 1, "uca_pivot": 1,
              "knuckle_roll": -1, "knuckle_pitch": 1, "knuckle_yaw": -1}
    for name, sgn in mirror.items():
        assert xdot[iR[name + "_v"]] == pytest.approx(sgn * xdot[iL[name + "_v"]], abs=1e-6)
    assert np.max(np.abs(xdot[nq:])) > 1.0  # the load does accelerate the corner
    fl = loads.GetOutputPort("left_tie_rod_force").Eval(lctx)[0]
    fr = loads.GetOutputPort("right_tie_rod_force").Eval(lctx)[0]
    assert fl == pytest.approx(fr, rel=1e-9)
    assert abs(loads.GetOutputPort("rack_force").Eval(lctx)[0]) < 1e-6 * abs(fl)
    for side in ("left", "right"):
        assert np.allclose(loads.GetOutputPort(f"{side}_hub_state").Eval(lctx), 0, atol=1e-9)
    # a rack displacement to the left stretches the right tie rod and
    # compresses the left one; the net rack force pushes the rack back
    diagram.GetInputPort("rack_state").FixValue(ctx, np.array([1e-3, 0.0]))
    assert loads.GetOutputPort("left_tie_rod_force").Eval(lctx)[0] < fl
    assert loads.GetOutputPort("right_tie_rod_force").Eval(lctx)[0] > fr
    assert loads.GetOutputPort("rack_force").Eval(lctx)[0] < 0


def test_rack_on_a_spring_lowers_the_toe_mode(vehicle):
    # The rack's mount (K_b2 / r_p^2 at the rack) is in series with the tie rod,
    # so the toe mode drops, and quasi-statically the tie rod carries less.
    toe_f, quasi = {}, {}
    for rack in ("fixed", "mass"):
        r = build_suspension_rig(vehicle, rack=rack)
        lin = linearize_rig(r, solve_static(r))
        toe_f[rack] = min(m["frequency_hz"] for m in corner_modes(r, lin)
                          if m["label"] == "toe about kingpin" and not m["overdamped"])
        quasi[rack] = abs(frequency_response(lin, [0.0], direction="fore_aft")
                          [0, OUT["tie_rod_force"]])
    assert toe_f["mass"] < toe_f["fixed"]
    assert quasi["mass"] < quasi["fixed"]


def test_axial_only_corner_is_the_thesis_topology(vehicle):
    axial = with_parameter(vehicle, "suspension.radial_bushing_compliance", False)
    r = build_suspension_rig(axial)
    # 4 arm coordinates + 3 knuckle rotations: the thesis's 7 (App. C)
    assert r.model.plant.num_positions() == 7
    assert build_suspension_rig(vehicle).model.plant.num_positions() == 11
    modes = corner_modes(r, linearize_rig(r, solve_static(r)))
    assert any(m["label"] == "toe about kingpin" and not m["overdamped"] for m in modes)


def test_knuckle_yaw_rate_is_the_toe_rate(rig, curb):
    # Left corner: toe-in positive = clockwise seen from above, so the
    # right-hand yaw rate about up is minus the toe-in rate (small angles).
    plant = rig.model.plant
    ctx = curb.Clone()
    pctx = plant.GetMyMutableContextFromRoot(ctx)
    idx = rig.model.state_indices("left")
    x = plant.GetPositionsAndVelocities(pctx).copy()
    h = 1e-6
    lctx = rig.model.loads.GetMyContextFromRoot(ctx)
    toe0 = rig.model.loads.GetOutputPort("left_toe_angle").Eval(lctx)[0]
    x[idx["knuckle_yaw"]] += h
    plant.SetPositionsAndVelocities(pctx, x)
    dtoe = rig.model.loads.GetOutputPort("left_toe_angle").Eval(lctx)[0] - toe0
    x[idx["knuckle_yaw"]] -= h
    x[idx["knuckle_yaw_v"]] = 1.0  # rad/s about the ball joint's z (the kingpin)
    plant.SetPositionsAndVelocities(pctx, x)
    rate = rig.model.loads.GetOutputPort("left_knuckle_yaw_rate").Eval(lctx)[0]
    assert dtoe / h == pytest.approx(-rate, rel=0.05)
    assert 0.9 < rate < 1.0  # the kingpin leans ~15 deg from vertical


def test_default_context_is_the_curb(vehicle):
    # add_suspension's joint defaults are the solved curb: a fresh context sits
    # in equilibrium (what the integrated diagrams start from).
    r = build_suspension_rig(vehicle)
    plant = r.model.plant
    xdot = plant.EvalTimeDerivatives(plant.GetMyContextFromRoot(r.curb_context()))
    assert np.max(np.abs(xdot.get_vector().CopyToVector())) < 1e-3


def test_three_component_hub_force_matches_two_component(vehicle):
    def xdot(size, force):
        builder = DiagramBuilder()
        m = add_suspension(builder, vehicle, sides=("left",), hub_force_size=size)
        builder.ExportInput(m.loads.GetInputPort("left_hub_force"), "hub_force")
        builder.ExportInput(m.loads.GetInputPort("rack_state"), "rack_state")
        d = builder.Build()
        ctx = d.CreateDefaultContext()
        d.GetInputPort("hub_force").FixValue(ctx, np.asarray(force, float))
        d.GetInputPort("rack_state").FixValue(ctx, np.zeros(2))
        return m.plant.EvalTimeDerivatives(m.plant.GetMyContextFromRoot(ctx)) \
            .get_vector().CopyToVector()

    two = xdot(2, [120.0, -60.0])
    three = xdot(3, [120.0, 0.0, -60.0])
    assert np.allclose(two, three, atol=1e-9)
    lateral = xdot(3, [120.0, 500.0, -60.0])  # an outboard push on the hub
    assert np.max(np.abs(lateral - three)) > 1.0


def test_corner_without_tread_ring_sits_at_curb_under_reduced_load(vehicle):
    # Integrated corner: the tire model carries the ring, the knuckle does not,
    # and the static hub load is the corner load minus the ring's weight.
    builder = DiagramBuilder()
    m = add_suspension(builder, vehicle, sides=("left", "right"), include_tread_ring_mass=False)
    for side in ("left", "right"):
        builder.ExportInput(m.loads.GetInputPort(f"{side}_hub_force"), f"{side}_hub_force")
    builder.ExportInput(m.loads.GetInputPort("rack_state"), "rack_state")
    d = builder.Build()
    ctx = d.CreateDefaultContext()
    for side in ("left", "right"):
        d.GetInputPort(f"{side}_hub_force").FixValue(ctx, np.zeros(2))
    d.GetInputPort("rack_state").FixValue(ctx, np.zeros(2))
    pctx = m.plant.GetMyContextFromRoot(ctx)
    assert np.max(np.abs(m.plant.EvalTimeDerivatives(pctx).get_vector().CopyToVector())) < 1e-3
    wheel = m.plant.GetBodyByName("left_wheel")
    assert wheel.default_mass() == pytest.approx(
        vehicle.suspension.wheel_assembly_mass - vehicle.tire.ring_mass)
    # same ride height as the full-mass rig (curb rule fixes the lower arm)
    idx = m.state_indices("left")
    assert m.plant.GetPositions(pctx)[idx["lca_pivot"]] == pytest.approx(
        vehicle.suspension.curb_lca_angle)


def test_camber_gain_in_bump_follows_the_knuckle_roll(rig, curb, vehicle):
    # Short upper arm: in bump the knuckle rolls top-inboard (the thesis's theta
    # grows) and the wheel, fixed to it, loses camber by the same angle.
    bump = solve_static(rig, hub_force=(0.0, 900.0), context=curb)
    idx = rig.model.state_indices("left")
    plant = rig.model.plant
    alpha = plant.GetPositions(plant.GetMyContextFromRoot(bump))[idx["lca_pivot"]]
    assert alpha > vehicle.suspension.curb_lca_angle + 0.05  # ~50 mm of bump
    d_theta = _hand_geometry(vehicle, alpha)["theta"] - _hand_geometry(vehicle)["theta"]
    c0 = corner_report(curb, rig.model, "left")["alignment"]["camber"]
    c1 = corner_report(bump, rig.model, "left")["alignment"]["camber"]
    assert c1 < c0
    assert c1 - c0 == pytest.approx(-d_theta, rel=0.15)
