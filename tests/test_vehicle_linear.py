"""Linear analysis of the integrated vehicle (nibble_drake.analysis.linear.vehicle)."""

import dataclasses as dc
import math

import numpy as np
import pytest

from nibble_drake import units
from nibble_drake.analysis.linear import frf_matrix, linearize
from nibble_drake.analysis.linear import vehicle as vl
from nibble_drake.params import Nonuniformity

SPEED = units.mph_to_mps(75.0)


@pytest.fixture(scope="module")
def stuck(vehicle):
    return vl.linearize_vehicle(vehicle, model="corner", speed=SPEED)


def test_autodiff_and_differences_agree(vehicle, stuck):
    """Two independent linearisations of the whole corner Diagram."""
    dif = vl.linearize_vehicle(vehicle, model="corner", speed=SPEED, method="differences")
    freqs = [5.0, 10.0, 14.0, 20.0, 40.0]
    for inp, out in (("hub_fore_aft_force", "sw_accel"), ("tie_rod_force", "tie_rod_force"),
                     ("hub_vertical_force", "knuckle_yaw_rate")):
        a = stuck.frf(inp, out, freqs).response
        b = dif.frf(inp, out, freqs).response
        assert np.max(np.abs(a - b) / np.abs(a)) < 1e-4, (inp, out)


def test_stuck_model_equals_iwan_diagram_at_rest(vehicle, stuck):
    """The stuck model (linear-spring build) is the linearisation of the Iwan Diagram at its
    unloaded state: an independent path through the real friction systems."""
    from nibble_drake.diagrams.corner import build_vehicle_model

    vm = build_vehicle_model(vehicle, sides=("left",), speed=SPEED, friction="iwan",
                             nonuniformity={"left": Nonuniformity()})
    lin = linearize(vm.diagram, vm.default_context(),
                    input_ports=["hub_force_input_left[0]", "rack_force_input"],
                    output_ports=["sw_angular_acceleration", "tie_rod_force_left"])
    freqs = np.array([3.0, 8.0, 13.0, 14.5, 19.0, 30.0])
    H = frf_matrix(lin.A, lin.B, lin.C, lin.D, freqs)
    Hs, _ = stuck.response_matrix(freqs, ["hub_fore_aft_force", "tie_rod_force"],
                                  ["sw_accel", "tie_rod_force"])
    assert np.max(np.abs(H - Hs) / np.abs(Hs)) < 1e-6


def test_describing_function_substitution_matches_rebuilt_diagram(vehicle, stuck):
    """k z -> k_eq z in the linear model equals a Diagram rebuilt with stiffness k_eq."""
    import dataclasses as dc

    k_new = 0.4 * vehicle.friction.iwan.stiffness
    fr = vehicle.friction
    v2 = dc.replace(vehicle, friction=dc.replace(fr, iwan=dc.replace(fr.iwan, stiffness=k_new)))
    rebuilt = vl.linearize_vehicle(v2, model="corner", speed=SPEED, friction_model="linear")
    from nibble_drake.systems.friction import iwan_bank

    k_rp = float(np.sum(iwan_bank(v2.friction.iwan)[0]))  # stuck: the bank + residual
    ks = {"rack_pinion": complex(k_rp), "rack_housing": complex(fr.iwan.rack_housing_stiffness)}
    A, B, C, D = stuck.matrices(14.0, complex_stiffness=ks)
    np.testing.assert_allclose(A, rebuilt.base.A, rtol=1e-9, atol=1e-9 * np.abs(A).max())
    np.testing.assert_allclose(C, rebuilt.base.C, rtol=1e-9, atol=1e-9 * np.abs(C).max())


def test_complex_stiffness_is_used_exactly_at_each_frequency(stuck):
    """With K = k_eq + j d/a the FRF equals the state-space model at c_eq = Im K / w."""
    model = stuck.with_amplitudes({"rack_pinion": 2e-3})
    f = 13.0
    H, _ = model.response_matrix([f], ["hub_fore_aft_force"], ["sw_accel"])
    lin = model.linear_model(frequency_hz=f)
    i, j = lin.output_index("sw_accel"), lin.input_index("hub_fore_aft_force")
    H2 = frf_matrix(lin.A, lin.B[:, [j]], lin.C[[i]], lin.D[np.ix_([i], [j])], [f])[0, 0, 0]
    assert abs(H[0, 0, 0] - H2) < 1e-10 * abs(H2)
    # the slipping contact is softer than stuck and dissipates (Im K > 0)
    K = model.contact_stiffness(f)["rack_pinion"]
    assert K.imag > 0 and K.real < model.contacts["rack_pinion"].stuck_stiffness


def test_blocked_force_of_a_wheel_weight_is_the_rotating_force(stuck):
    """A wheel weight m at R_H is exactly the force m R_H Omega^2 rotating with the wheel."""
    vm = stuck.vehicle_model
    rm = vm.tires["left"].model
    m, angle = 0.028, 0.7
    f = vl.blocked_hub_force(vm, "left", Nonuniformity(rim_mass=m, rim_angle=angle))
    mag = m * rm.ring.rim_radius * rm.omega ** 2
    expected = mag * np.exp(1j * angle) * np.array([1j, -1.0])
    np.testing.assert_allclose(f, expected, rtol=1e-9, atol=1e-9 * mag)


def test_modes_labels_energy_and_penalty(stuck):
    res = stuck.modes()
    for m in res.modes:
        for fr in (m.energy_fractions, m.kinetic_fractions, m.strain_fractions):
            assert sum(fr.values()) == pytest.approx(1.0, abs=1e-9)
        assert m.kinetic_fractions["friction"] == 0.0
    sw = vl.steering_mode(res)
    assert sw.kinetic_fractions["steering"] > 0.5
    assert sw.strain_fractions["friction"] > 0.3  # the stuck contact is its spring
    # the loop-closure bushing modes are flagged, the physical ones below 100 Hz are not
    assert any(m.is_penalty for m in res.modes)
    assert all(m.closure_strain_fraction > 0.5 for m in res.modes if m.is_penalty)
    assert not any(m.is_penalty for m in res.modes if m.undamped_frequency_hz < 100.0)
    # the sw_accel FRF from the hub fore-aft force peaks on a lightly damped mode
    freqs = np.arange(5.0, 30.0, 0.05)
    fr = stuck.frf("hub_fore_aft_force", "sw_accel", freqs)
    f_peak = freqs[np.argmax(fr.magnitude)]
    assert min(abs(m.frequency_hz - f_peak) for m in res.physical()
               if m.damping_ratio < 0.2) < 0.5


def test_describing_function_softens_and_damps_the_steering_mode(vehicle, stuck):
    """At the 28 g case's self-consistent amplitude the steering-wheel mode is lower and
    more damped than stuck (the Iwan element's stiffness falls, hysteresis grows)."""
    model, info = vl.operating_friction_model(vehicle, model="corner", speed=SPEED)
    assert info["converged"]
    s0, s1 = vl.steering_mode(stuck.modes()), vl.steering_mode(model.modes())
    assert s1.frequency_hz < s0.frequency_hz
    assert s1.damping_ratio > s0.damping_ratio


def test_acceptance_steering_torsion_in_nibble_band(vehicle):
    """Issue 7: at 75 mph with the friction at the 28 g case's amplitude a mode labelled
    steering-wheel torsion lies in 12-16 Hz; stuck it is higher (reported too)."""
    model, _ = vl.operating_friction_model(vehicle, model="corner", speed=SPEED)
    m = vl.steering_mode(model.modes())
    assert 12.0 <= m.frequency_hz <= 16.0
    assert vl.steering_mode(model.with_amplitudes(
        {n: 0.0 for n in model.contacts}).modes()).frequency_hz > 16.0


def test_acceptance_order1_crosses_steering_torsion_between_70_and_80_mph(vehicle):
    """Issue 7's acceptance (order 1 crosses the steering-wheel torsion at the 28 g
    amplitude between 70 and 80 mph) is a known, documented limitation of this model
    (docs/analysis.md, issue 7 blocked): with the amplitude held at its 75 mph value the
    steering-wheel mode is at 12.15 Hz, which order 1 meets at 65.2 mph. This test pins
    what the model gives, so a change is noticed either way: a drift of the mode, or the
    model reaching the window (then this test fails and the acceptance is met: make it
    the 70-80 mph check). It was a non-strict xfail, which no outcome could fail."""
    model, info = vl.operating_friction_model(vehicle, model="corner", speed=SPEED)
    assert info["converged"]
    m = vl.steering_mode(model.modes())
    assert m.label == "steering-wheel torsion"
    crossing_mph = 75.0 * m.frequency_hz / model.wheel_hz  # modes are speed-independent
    # measured 12.145 Hz at the 13.971 Hz order 1 of 75 mph: 65.20 mph; tolerance 0.3 mph
    assert crossing_mph == pytest.approx(65.2, abs=0.3)
    assert crossing_mph < 70.0  # the acceptance window is not met (documented)


def test_crossing_window_is_set_by_the_toe_mode(vehicle):
    """What places the issue-7 crossing (what-if, not applied to the vehicle file): with
    the kingpin inertia at 0.8 kg m^2 instead of T4.2's 1.2 the rig's toe mode is near the
    thesis's "above 20 Hz" (19.7 Hz) and the same check lands inside 70-80 mph; with the
    tabulated value the knuckle's mode in the band pulls the steering-wheel mode down to
    ~12 Hz (benchmarks/toe_mode_whatif.py; docs/analysis.md)."""
    crossing = {}
    for inertia in (vehicle.suspension.kingpin_inertia, 0.8):
        v = dc.replace(vehicle, suspension=dc.replace(vehicle.suspension,
                                                      kingpin_inertia=inertia))
        model, _ = vl.operating_friction_model(v, model="corner", speed=SPEED)
        m = vl.steering_mode(model.modes())
        crossing[inertia] = 75.0 * m.frequency_hz / model.wheel_hz
    assert crossing[vehicle.suspension.kingpin_inertia] < 70.0
    assert 70.0 <= crossing[0.8] <= 80.0


def test_order1_linear_matches_reference_and_periodic_is_self_consistent(vehicle, stuck):
    lin = vl.order1_response(vehicle, speed=SPEED, method="linear", friction_model="linear")
    # the same rotating force through the FRF by hand
    rm = stuck.vehicle_model.tires["left"].model
    mag = vehicle.operating.left.rim_mass * rm.ring.rim_radius * rm.omega ** 2
    H, _ = stuck.response_matrix([stuck.wheel_hz], ["hub_fore_aft_force", "hub_vertical_force"],
                                 ["sw_accel"])
    y = H[0, 0] @ (mag * np.array([1j, -1.0]))
    assert lin["sw_accel_order1_dps2"] == pytest.approx(math.degrees(abs(y)), rel=1e-9)
    per = vl.order1_response(vehicle, speed=SPEED, method="periodic", friction_model="iwan")
    amps = per["friction_amplitudes"]
    model = stuck.with_amplitudes(amps, reference_frequency_hz=stuck.wheel_hz)
    u = vl.excitation_vector(model, {"left": vehicle.operating.left})
    x, _ = vl._respond(model, u, stuck.wheel_hz)
    for name, c in model.contacts.items():
        assert abs(x[c.state_index]) == pytest.approx(amps[name], rel=1e-6)
    assert per["wall_time_s"] < 10.0


def test_mode_tracking_across_speeds(vehicle):
    """Friction at the 28 g case's amplitude at every speed: the amplitude grows with
    speed and the two steering modes veer (they exchange character near 63 mph); MAC
    tracking follows each branch with MAC >= 0.9 between neighbours at 2.5 mph steps."""
    mph = np.arange(60.0, 75.1, 2.5)
    speeds = units.mph_to_mps(mph)
    res = vl.campbell_vehicle(vehicle, speeds=speeds, model="corner", friction="operating")
    for name, track in res["tracks"].items():
        assert track.min_mac >= 0.9, name
    # at every speed the label rule names one mode steering-wheel torsion
    for k in range(mph.size):
        labels = [tr.labels[k] for tr in res["tracks"].values()]
        assert labels.count(vl.STEERING_LABEL) == 1
    orders = {c["order"] for c in res["crossings"]}
    assert 1 in orders
    for c in res["crossings"]:
        f_line = c["order"] * np.interp(c["speed_mph"], mph, res["wheel_hz"])
        assert c["frequency_hz"] == pytest.approx(f_line, rel=1e-2)


def test_blocked_force_matches_the_time_domain_hsu_rig(vehicle, stuck):
    """Tread mass + run-out + stiffness variation + wheel weight: the first-order
    blocked force equals the full tire simulated on the HSU machine (hub held)."""
    from nibble_drake.diagrams.hsu_rig import simulate_hsu

    nu = Nonuniformity(rim_mass=0.028, rim_angle=0.3, tread_mass=0.01, tread_angle=1.0,
                       runout_amplitude=3e-4, runout_angle=0.5, stiffness_variation_1h=0.02)
    vm = stuck.vehicle_model
    f = vl.blocked_hub_force(vm, "left", nu)
    r = simulate_hsu(tire=vehicle.tire, nonuniformity=nu, speed=SPEED,
                     static_load=vm.tires["left"].model.static_load)
    assert abs(f[0]) == pytest.approx(r.t1h, rel=2e-3)
    assert abs(f[1]) == pytest.approx(r.r1h, rel=2e-3)
