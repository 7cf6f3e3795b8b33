"""Fast forward model and effect library of the gap diagnosis (analysis/gap)."""

import dataclasses as dc
import math

import numpy as np
import pytest

from nibble_drake.analysis.gap.io.runs import Imbalance, Run, Shaker
from nibble_drake.analysis.gap.model.effects import EFFECTS, DriverHands, PreslidingFriction
from nibble_drake.analysis.gap.model.forward import (
    HUB,
    ForwardModel,
    PhaseReference,
    excitation_of,
    linearise_core,
)
from nibble_drake.analysis.signals import order_amplitudes
from nibble_drake.params import SensorParams
from nibble_drake.systems.sensors import CHANNEL_SENSORS
from nibble_drake.units import MPH_TO_MPS

SPEED = 70.0  # mph


@pytest.fixture(scope="module")
def core(vehicle):
    return linearise_core(vehicle, speed=SPEED * MPH_TO_MPS, condition="road")


def _meta(speed=SPEED, mass=28.0, angle=0.0, wheel="left"):
    return Run(name="m", test="road", sample_rate_hz=1000.0, time=np.arange(2.0), channels={},
               speed_mph=speed, imbalance=[Imbalance(wheel, mass, angle)])


def _frf(core, freqs):
    return np.array([core.frf(f) for f in freqs])


def test_wheel_weight_phasor_matches_the_tire_rim_force(vehicle):
    """excitation_of's phasors = order fit of the tire model's rim force formula."""
    run = _meta(mass=40.0, angle=75.0)
    exc = excitation_of(run, vehicle)
    om = 2 * math.pi * exc.frequency_hz
    t = np.arange(0, 2.0, 1e-3)
    theta = om * t
    m, rh, a = 0.040, vehicle.tire.rim_radius, math.radians(75.0)
    fx = -m * rh * om**2 * np.sin(theta + a)  # tire.py: fw_x, fw_z at steady spin
    fz = -m * rh * om**2 * np.cos(theta + a)
    for k, sig in enumerate((fx, fz)):
        fit = order_amplitudes(t, sig, wheel_angle=theta, orders=(1,))
        assert fit[1].phasor == pytest.approx(exc.parts["ref"][1][HUB["left"][k]], rel=1e-6)


@pytest.mark.parametrize("side", ["left", "right"])
def test_wheel_weight_excitation_equals_vehicle_linear_blocked_hub_force(vehicle, side):
    """The analytic rim-weight force on each side = blocked_hub_force of the axle's own tire
    model (vehicle_linear, an independent numerical path through the ring model)."""
    from nibble_drake.analysis.linear.vehicle import blocked_hub_force, linearize_vehicle
    from nibble_drake.params import Nonuniformity

    vlm = linearize_vehicle(vehicle, model="axle", speed=SPEED * MPH_TO_MPS, condition="road",
                            friction_model="linear")
    run = _meta(mass=35.0, angle=-50.0, wheel=side)
    run.wheel_hz_measured = vlm.wheel_hz
    exc = excitation_of(run, vehicle, reference=PhaseReference(vlm.wheel_hz, side=side))
    ref = blocked_hub_force(vlm.vehicle_model, side,
                            Nonuniformity(rim_mass=0.035, rim_angle=math.radians(-50.0)))
    got = exc.parts["ref"][1][list(HUB[side])]
    assert np.allclose(got, ref, rtol=1e-3, atol=1e-6 * np.abs(ref).max())


def test_right_wheel_weight_is_the_mirror_image_of_the_left(vehicle):
    """Axle symmetry: a right-rim weight gives the left weight's steering response with the
    sign reversed (rack and steering wheel mirror) and the tie-rod forces swapped; weights
    on both rims in phase cancel at the steering wheel, at 180 deg they double it (friction
    stuck: superposition; the mirror part holds at the operating friction too)."""
    op = ForwardModel(vehicle)
    a, b = (op.predict(_meta(angle=40.0, wheel=w))["sw_angular_acceleration"][1]
            for w in ("left", "right"))
    assert b == pytest.approx(-a, rel=1e-6)
    fm = ForwardModel(vehicle, friction="stuck")
    left = fm.predict(_meta(angle=40.0))
    right = fm.predict(_meta(angle=40.0, wheel="right"))
    for c in ("sw_angular_acceleration", "rack_acceleration", "pinion_angular_rate"):
        assert right[c][1] == pytest.approx(-left[c][1], rel=1e-6)
    assert right["tie_rod_force_right"][1] == pytest.approx(left["tie_rod_force_left"][1],
                                                            rel=1e-6)
    assert right["tie_rod_force_left"][1] == pytest.approx(left["tie_rod_force_right"][1],
                                                           rel=1e-6)
    both = [Imbalance("left", 28.0, 40.0), Imbalance("right", 28.0, 40.0 + 180.0)]
    run = _meta(angle=40.0)
    run.imbalance = both
    doubled = fm.predict(run)["sw_angular_acceleration"][1]
    assert doubled == pytest.approx(2 * left["sw_angular_acceleration"][1], rel=1e-6)
    run.imbalance = [Imbalance("left", 28.0, 40.0), Imbalance("right", 28.0, 40.0)]
    assert abs(fm.predict(run)["sw_angular_acceleration"][1]) < 1e-6 * abs(doubled)


def test_wheel_offset_rotates_the_other_wheels_part(vehicle):
    """With theta_right = theta_left + delta, a right weight at angle a is, in the left
    wheel's angle, the right weight at a with its phasor turned by delta."""
    fm = ForwardModel(vehicle)
    run = _meta(wheel="right", angle=10.0)
    f = excitation_of(run, vehicle).frequency_hz
    plain = fm.predict(run, reference=PhaseReference(f, side="right"))
    turned = fm.predict(run, reference=PhaseReference(f, side="left", offset_rad=0.7))
    for c in plain:
        assert turned[c][1] == pytest.approx(plain[c][1] * np.exp(0.7j), rel=1e-9)


def test_second_order_excitation_stays_on_its_tire_whichever_wheel_is_the_reference(vehicle):
    """The run-out of the left tire, on a run with the weight on the right rim: referenced
    to the right wheel (what the diagnosis does with such a run) or to the left one, the
    same signals, so every phasor differs only by the reference's angle, exp(-i k delta)
    at order k. (The effect used to follow the reference wheel: on right-rim runs it
    put the run-out on the right hub, where the synthesis had it on the left.)"""
    from nibble_drake.analysis.gap.model.effects import SecondOrderExcitation

    fm = ForwardModel(vehicle)
    run = _meta(wheel="right", angle=10.0)
    f = excitation_of(run, vehicle).frequency_hz
    effect = [(SecondOrderExcitation(), {"force_N": 120.0, "phase_deg": 60.0})]
    delta = 0.7
    left = fm.predict(run, effects=effect,
                      reference=PhaseReference(f, side="left", offset_rad=delta))
    right = fm.predict(run, effects=effect,
                       reference=PhaseReference(f, side="right", offset_rad=delta))
    nominal = fm.predict(run, reference=PhaseReference(f, side="left", offset_rad=delta))
    for c in left:
        for k in (1, 2):
            assert right[c][k] == pytest.approx(left[c][k] * np.exp(-1j * k * delta),
                                                rel=1e-9, abs=1e-12)
    moved = max(abs(left[c][2] - nominal[c][2]) / abs(nominal[c][1]) for c in left)
    assert moved > 0.01  # the run-out shows at order 2


def test_modal_prediction_is_the_shaker_force_frf(vehicle):
    """A modal run read as ``rig: axle`` (friction stuck) = the standing axle's shaker_force
    FRF (vehicle_linear) times the force, times the sensor response."""
    from nibble_drake.analysis.linear.vehicle import linearize_vehicle
    from nibble_drake.systems.sensors import frequency_response

    fm = ForwardModel(vehicle, friction="stuck")
    run = Run(name="modal", test="modal", sample_rate_hz=1000.0, time=np.arange(2.0),
              channels={}, shaker=Shaker(80.0, 13.0), rig="axle")
    pred = fm.predict(run)
    vlm = linearize_vehicle(vehicle, model="axle", speed=0.0, condition="road",
                            friction_model="linear")
    for c, out in (("sw_angular_acceleration", "sw_accel"),
                   ("tie_rod_force_right", "tie_rod_force_right"),
                   ("rack_acceleration", "rack_acceleration")):
        h = vlm.frf("shaker_force", out, [13.0]).response[0]
        s = frequency_response(CHANNEL_SENSORS[c], fm.sensors, [13.0])[0]
        assert pred[c][1] == pytest.approx(80.0 * h * s, rel=1e-9)
        assert pred[c][2] == 0


def test_driver_hands_equals_the_column_parameters(vehicle, core):
    """Hands = added SW inertia, SW-to-ground stiffness and damping: exactly the same model
    as the vehicle with sw_inertia, column_mount_stiffness and column_bearing_damping raised
    (an independent path through the Drake build and linearisation)."""
    vals = {"inertia_kgm2": 0.03, "stiffness_Nm_per_rad": 50.0, "damping_Nms_per_rad": 0.5}
    mod = DriverHands().linear(core, vals)
    st = vehicle.steering
    v2 = dc.replace(vehicle, steering=dc.replace(
        st, sw_inertia=st.sw_inertia + 0.03,
        column_mount_stiffness=st.column_mount_stiffness + 50.0,
        column_bearing_damping=st.column_bearing_damping + 0.5))
    ref = linearise_core(v2, speed=SPEED * MPH_TO_MPS, condition="road")
    freqs = (9.0, 13.5, 17.0)
    H1, H2 = _frf(mod, freqs)[:, :, :2], _frf(ref, freqs)[:, :, :2]
    assert np.abs(H1 - H2).max() <= 1e-6 * np.abs(H2).max()
    assert np.abs(H1 - _frf(core, freqs)[:, :, :2]).max() > 1e-2 * np.abs(H2).max()


def test_presliding_stiffness_scale_equals_a_softer_stuck_contact(vehicle, core):
    s = 0.4
    mod = PreslidingFriction().linear(core, {"stiffness_scale": s, "loss_factor": 0.0})
    iw = vehicle.friction.iwan
    total = iw.stiffness + iw.residual_stiffness
    v2 = dc.replace(vehicle, friction=dc.replace(vehicle.friction, iwan=dc.replace(
        iw, stiffness=s * total - iw.residual_stiffness)))
    ref = linearise_core(v2, speed=SPEED * MPH_TO_MPS, condition="road")
    freqs = (10.0, 14.0)
    H1, H2 = _frf(mod, freqs)[:, :, :2], _frf(ref, freqs)[:, :, :2]
    assert np.abs(H1 - H2).max() <= 1e-6 * np.abs(H2).max()


def test_nominal_values_reproduce_the_nominal_model(vehicle):
    fm = ForwardModel(vehicle)
    run = _meta()
    base = fm.predict(run)
    for name, eff in EFFECTS.items():
        if name == "chassis_mode":
            continue  # its "nominal" is a stiff, heavy chassis: close, not equal
        pred = fm.predict(run, effects=[(eff, dict(eff.nominal))])
        for c in base:
            assert pred[c][1] == pytest.approx(base[c][1], rel=1e-9, abs=1e-12), (name, c)


def test_steering_dissipation_damps_most_at_resonance(vehicle):
    """Added rack damping lowers the SW acceleration most near the nibble resonance (friction
    stuck: a linear structure with one resonance)."""
    fm = ForwardModel(vehicle, friction="stuck")
    eff = EFFECTS["steering_dissipation"]
    speeds = np.arange(50.0, 86.0, 5.0)
    base = np.array([abs(fm.predict(_meta(s))["sw_angular_acceleration"][1]) for s in speeds])
    damped = np.array([abs(fm.predict(_meta(s), effects=[(eff, {"rack_damping_Ns_per_m":
                                                                   5000.0})])
                           ["sw_angular_acceleration"][1]) for s in speeds])
    ratio = damped / base
    assert np.all(ratio < 1.0)
    assert np.argmin(ratio) == pytest.approx(np.argmax(base / speeds**2), abs=1)


def test_strain_gauge_gain_scales_only_the_tie_rod(vehicle):
    fm = ForwardModel(vehicle)
    base = fm.predict(_meta())
    pred = fm.predict(_meta(), effects=[(EFFECTS["strain_gauge_gain"], {"gain": 2.0})])
    for c in base:
        want = 2.0 if c.startswith("tie_rod_force") else 1.0
        assert pred[c][1] == pytest.approx(want * base[c][1], rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("weights", [(("left", 28.0, 0.0),),
                                     (("left", 28.0, 30.0), ("right", 28.0, 210.0))])
def test_forward_model_matches_the_time_domain(vehicle, weights):
    """Order-1 SW acceleration (amplitude and phase) and both tie-rod forces: the axle's
    linear FRF vs the Drake time domain of the axle (simulate_vehicle, linear friction),
    a left weight alone and weights on both rims at 180 deg phasing (the right wheel's
    angle convention and the mirror symmetry checked against an independent path)."""
    from nibble_drake.analysis.time_domain.vehicle_run import simulate_vehicle
    from nibble_drake.params import Nonuniformity

    nu = {s: Nonuniformity() for s in ("left", "right")}
    for w, m, a in weights:
        nu[w] = Nonuniformity(rim_mass=m * 1e-3, rim_angle=math.radians(a))
    run = simulate_vehicle(vehicle, model="axle", speed=75 * MPH_TO_MPS, condition="road",
                           friction="linear", duration=3.0, settle_s=2.0, nonuniformity=nu)
    meta = _meta(75.0)
    meta.imbalance = [Imbalance(*w) for w in weights]
    meta.wheel_hz_measured = run.wheel_hz
    fm = ForwardModel(vehicle, friction="stuck")  # as the time domain's linear friction
    fm.sensors = SensorParams(bandwidth_hz=1e6)  # compare the structure, not the sensors
    pred = fm.predict(meta)
    sw = pred["sw_angular_acceleration"][1]
    assert math.degrees(abs(sw)) == pytest.approx(run.summary["sw_accel_order1_dps2"],
                                                  rel=0.05)
    dphase = math.degrees(np.angle(sw)) - run.summary["sw_accel_order1_phase_deg"]
    assert abs((dphase + 180) % 360 - 180) < 8.0
    for side in ("left", "right"):
        assert abs(pred[f"tie_rod_force_{side}"][1]) == pytest.approx(
            run.summary[f"tie_rod_force_order1_{side}_N"], rel=0.05)


def test_resonance_from_a_speed_series_is_the_steering_mode(vehicle, core):
    """Peak of SW acceleration per unit centrifugal force over a speed series = the
    lightly damped ~14 Hz steering mode of the linearised axle."""
    from nibble_drake.analysis.gap.fit.features import RunFeatures
    from nibble_drake.analysis.gap.fit.locate import resonance
    from nibble_drake.analysis.linear.vehicle import linearize_vehicle
    from nibble_drake.analysis.linear.vehicle.response import speed_sweep

    fm = ForwardModel(vehicle, friction="stuck")  # the stuck modes below
    speeds = np.arange(55.0, 90.0, 2.5)
    # "Measured": an independent path to the same series, vehicle_linear's axle (linear
    # friction, stuck) swept by vehicle_response.speed_sweep with the same 28 g weight.
    other = speed_sweep(vehicle, speeds, imbalance_g=28.0, model="axle", method="linear",
                        friction_model="linear")
    feats, preds = [], []
    for s, y in zip(speeds, other.phasor, strict=True):
        run = _meta(s)
        p = fm.predict(run)
        wheel = excitation_of(run, vehicle).frequency_hz
        feats.append(RunFeatures(run=run, wheel_hz=wheel, noise={},
                                 phasors={"sw_angular_acceleration": {1: complex(y)}}))
        preds.append(p)
        # measured: the two paths' order-1 SW acceleration within 0.09-0.56 %; tolerance 1 %
        assert abs(y) == pytest.approx(abs(p["sw_angular_acceleration"][1]), rel=0.01)
    res = resonance(feats, preds)
    vlm = linearize_vehicle(vehicle, model="axle", speed=SPEED * MPH_TO_MPS, condition="road",
                            friction_model="linear")
    # the nibble mode of the axle: both knuckles steering together (the rack moves)
    modes = [m for m in vlm.modes().physical() if m.label.startswith("knuckle steer")
             and m.label.endswith("L+R") and 10 < m.frequency_hz < 18]
    assert len(modes) == 1
    assert res["simulated_hz"] == pytest.approx(modes[0].frequency_hz, abs=0.3)
    # measured 13.780 Hz (vehicle_linear path) against 13.779 Hz (forward model); tolerance
    # 0.01 Hz (a 1 mph shift of the speed series moves the peak by ~0.19 Hz)
    assert res["measured_hz"] == pytest.approx(res["simulated_hz"], abs=0.01)


@pytest.mark.parametrize("speed", [60.0, 72.0])
def test_operating_friction_is_the_harmonic_balance_of_vehicle_linear(vehicle, speed):
    """With the vehicle's Iwan friction the forward model's nominal = the first-harmonic
    balance of vehicle_linear.order1_response(method="periodic") (its own blocked hub
    force and amplitude iteration), and differs from the stuck-friction model."""
    from nibble_drake.analysis.linear.vehicle import order1_response
    from nibble_drake.params import Nonuniformity

    assert vehicle.friction.model == "iwan"
    fm = ForwardModel(vehicle)
    assert fm.friction == "operating"
    fm.sensors = SensorParams(bandwidth_hz=1e6)
    meta = _meta(speed, mass=28.0, angle=0.0)
    hb = order1_response(vehicle, model="axle", speed=speed * MPH_TO_MPS, method="periodic",
                         nonuniformity={"left": Nonuniformity(rim_mass=0.028),
                                        "right": Nonuniformity()})
    meta.wheel_hz_measured = hb["wheel_hz"]
    pred = fm.predict(meta)
    sw = pred["sw_angular_acceleration"][1]
    assert math.degrees(abs(sw)) == pytest.approx(hb["sw_accel_order1_dps2"], rel=1e-3)
    assert math.degrees(np.angle(sw)) == pytest.approx(hb["sw_accel_order1_phase_deg"],
                                                       abs=0.2)
    assert abs(pred["tie_rod_force_right"][1]) == pytest.approx(
        hb["tie_rod_force_order1_right_N"], rel=1e-3)
    stuck = ForwardModel(vehicle, friction="stuck")
    stuck.sensors = fm.sensors
    assert abs(abs(stuck.predict(meta)["sw_angular_acceleration"][1]) / abs(sw) - 1) > 0.05
