"""Inflation pressure (issue 29): each law against an independent evaluation, the published
tire unchanged at the reference pressure, each wheel of the axle at its own rate."""

import dataclasses as dc
import math

import numpy as np
import pytest

from nibble_drake.params import REFERENCE_PRESSURE, Vehicle
from nibble_drake.systems.tire import pressure as tp
from nibble_drake.vehicle import VehicleFileError, dump_vehicle, load_vehicle

PSI = 6894.757293168


def with_pressures(vehicle, left=None, right=None):
    t = vehicle.tire
    ip = dc.replace(t.inflation_pressure, **{k: v for k, v in (("left", left), ("right", right))
                                              if v is not None})
    return dc.replace(vehicle, tire=dc.replace(t, inflation_pressure=ip))


def test_reference_is_35_psi_and_the_published_tire_is_unchanged_there():
    v = load_vehicle()
    assert v.tire.reference_pressure == pytest.approx(35 * PSI, abs=0.01)
    assert v.tire.inflation_pressure.left == v.tire.inflation_pressure.right == REFERENCE_PRESSURE
    for side in ("left", "right"):
        assert tp.side_tire(v, side) is v.tire  # the very object: bit for bit
        assert tp.rolling_radius(v, side) == 0.38195
    assert tp.beat_hz(v, 33.528) == 0.0 and not tp.pressures_differ(v)


def test_vertical_stiffness_follows_mf_pfz1_exactly():
    v = load_vehicle()
    for ratio in (0.7, 0.85, 1.2):
        p = ratio * REFERENCE_PRESSURE
        t = tp.tire_at_pressure(v.tire, p, load=v.suspension.corner_load)
        dpi = ratio - 1.0
        expected = tp.vertical_stiffness(v.tire) * (1 + 0.7098 * dpi)
        assert tp.vertical_stiffness(t) == pytest.approx(expected, rel=1e-12)
        # tangential and torsional sidewall (Maxwell branches too) by 1 + PCFX3 dpi
        g = 1 + t.pressure_law.pcfx3 * dpi
        assert t.tangential.k2 == pytest.approx(v.tire.tangential.k2 * g, rel=1e-12)
        assert t.torsional.k == pytest.approx(v.tire.torsional.k * g, rel=1e-12)
        # dampers, masses, inertias kept
        assert t.radial.c1 == v.tire.radial.c1 and t.ring_mass == v.tire.ring_mass
        assert t.contact_damping == v.tire.contact_damping
        assert t.reference_pressure == p  # the returned tire's data hold at p


def _mf_effective_radius(free_radius, fz, cz, fz0, cz0, b, d, f):
    """MF-Swift R_e = R_free - rho_Fz0 (D atan(B rho_d) + F rho_d), rho_d = (Fz/Cz)/(Fz0/Cz0)."""
    rho0 = fz0 / cz0
    rho_d = (fz / cz) / rho0
    return free_radius - rho0 * (d * math.atan(b * rho_d) + f * rho_d)


def test_rolling_radius_change_sign_and_size_against_the_mf_swift_law():
    v = load_vehicle()
    t0, w = v.tire, v.suspension.corner_load
    cz0 = tp.vertical_stiffness(t0)
    law = t0.pressure_law
    free = 0.42  # m: any free radius; only the difference is read
    re0 = _mf_effective_radius(free, w, cz0, w, cz0, law.breff, law.dreff, law.freff)
    for ratio in (0.7, 0.9, 1.1, 1.3):
        t = tp.tire_at_pressure(t0, ratio * REFERENCE_PRESSURE, load=w)
        cz = cz0 * (1 + law.pfz1 * (ratio - 1))
        re = _mf_effective_radius(free, w, cz, w, cz0, law.breff, law.dreff, law.freff)
        assert t.rolling_radius - t0.rolling_radius == pytest.approx(re - re0, rel=1e-9)
        # deflated: smaller radius; inflated: larger
        assert (t.rolling_radius < t0.rolling_radius) == (ratio < 1)
    # 70 % of nominal: about 2.2 mm smaller (the deflection grows by 27 %, 22.8 mm, and the
    # effective radius follows it at about a tenth of its slope)
    deflated = tp.tire_at_pressure(t0, 0.7 * REFERENCE_PRESSURE, load=w)
    assert 1.5e-3 < t0.rolling_radius - deflated.rolling_radius < 3.0e-3


def _mf_cornering_stiffness(fz, fz0, dpi, pky1, pky2, pky4, ppy1, ppy2):
    """MF 6.1 K_ya at zero camber: PKY1 Fz0 (1 + PPY1 dpi) sin(PKY4 atan(Fz / (PKY2 (1 + PPY2
    dpi) Fz0)))."""
    return pky1 * fz0 * (1 + ppy1 * dpi) * math.sin(
        pky4 * math.atan(fz / (pky2 * (1 + ppy2 * dpi) * fz0)))


def test_cornering_relaxation_and_aligning_laws():
    v = with_pressures(load_vehicle())
    t0 = dc.replace(v.tire, relaxation_length=0.34, aligning_stiffness=500.0)
    law = t0.pressure_law
    w = v.suspension.corner_load
    for ratio in (0.7, 1.25):
        dpi = ratio - 1
        t = tp.tire_at_pressure(t0, ratio * REFERENCE_PRESSURE, load=w)
        k = [_mf_cornering_stiffness(w, w, d, -15.0, law.pky2, law.pky4, law.ppy1, law.ppy2)
             for d in (0.0, dpi)]
        assert t.cornering_stiffness / t0.cornering_stiffness == pytest.approx(k[1] / k[0],
                                                                             rel=1e-12)
        assert t.relaxation_length == pytest.approx(
            0.34 * (k[1] / k[0]) / (1 + law.pcfy3 * dpi), rel=1e-12)
        assert t.aligning_stiffness == pytest.approx(
            500.0 * (k[1] / k[0]) * math.sqrt(1 / (1 + law.pfz1 * dpi)), rel=1e-12)
    # MF 6.1's sign (PPY1 < 0): at the nominal load a softer tire corners stiffer
    soft = tp.tire_at_pressure(t0, 0.7 * REFERENCE_PRESSURE, load=w)
    assert 1.1 < soft.cornering_stiffness / t0.cornering_stiffness < 1.25


@pytest.mark.parametrize("text, key", [
    ("tire: {inflation_pressure: {right: -100000}}", "tire.inflation_pressure.right"),
    ("tire: {inflation_pressure: {left: 5.0e6}}", "tire.inflation_pressure.left"),
    ("tire: {inflation_pressure: {left: 1.0e3}}", "tire.inflation_pressure.left"),
    ("tire: {inflation_pressure: {left: .nan}}", "tire.inflation_pressure.left"),
    ("tire: {inflation_pressure: {right: fast}}", "tire.inflation_pressure.right"),
    ("tire: {inflation_pressure: {middle: 2.0e5}}", "tire.inflation_pressure.middle"),
    ("tire: {reference_pressure: 30}", "tire.reference_pressure"),
    ("tire: {pressure_law: {pky2: 0}}", "tire.pressure_law.pky2"),
    ("tire: {pressure_law: {pfz1: 5}, inflation_pressure: {left: 1.0e5}}",
     "tire.pressure_law"),
])
def test_bad_pressures_name_their_key(text, key):
    with pytest.raises(VehicleFileError, match=key.replace(".", r"\.")):
        load_vehicle(data=text)


def test_per_side_pressures_round_trip():
    v = load_vehicle(data="tire: {inflation_pressure: {left: 250000.0, right: 168921.55}}")
    assert v.tire.inflation_pressure.left == 250000.0
    assert v.tire.inflation_pressure.right == 168921.55
    assert load_vehicle(data=dump_vehicle(v)) == v
    assert v != Vehicle()


def test_each_wheel_turns_at_its_own_rate_and_the_angles_drift_at_the_difference():
    from nibble_drake.diagrams.corner import build_vehicle_model

    v = with_pressures(load_vehicle(), right=0.7 * REFERENCE_PRESSURE)
    speed = 33.528
    vm = build_vehicle_model(v, sides=("left", "right"), speed=speed)
    f = vm.wheel_hz_by_side
    assert f["left"] == pytest.approx(speed / (2 * math.pi * 0.38195), rel=1e-12)
    assert f["right"] == pytest.approx(speed / (2 * math.pi * tp.rolling_radius(v, "right")),
                                       rel=1e-12)
    assert f["right"] > f["left"]  # the deflated tire rolls on a smaller radius: faster
    assert f["right"] - f["left"] == pytest.approx(tp.beat_hz(v, speed), rel=1e-12)
    ctx = vm.default_context()
    for t in (0.0, 1.0, 6.0):
        ctx.SetTime(t)
        a = {s: float(vm.diagram.GetOutputPort(f"wheel_angle_{s}").Eval(ctx)[0])
             for s in ("left", "right")}
        assert a["right"] - a["left"] == pytest.approx(2 * math.pi * (f["right"] - f["left"]) * t,
                                                       abs=1e-9)
    # the tires: the right one at its pressure, the left one the published tire
    assert vm.tires["left"].model.ring.radius == 0.38195
    assert vm.tires["right"].model.ring.radius == tp.rolling_radius(v, "right")
    assert vm.tires["right"].model.ring.kz == pytest.approx(
        v.tire.radial.k * (1 - 0.3 * 0.7098), rel=1e-12)


def test_the_deflated_corner_reads_its_own_cornering_stiffness():
    """At curb both knuckles sit at the mirrored curb toe: the lateral forces differ by the
    cornering-stiffness ratio of the law."""
    from nibble_drake.diagrams.corner import build_vehicle_model

    v = with_pressures(load_vehicle(), right=0.7 * REFERENCE_PRESSURE)
    vm = build_vehicle_model(v, sides=("left", "right"), speed=33.528)
    ctx = vm.default_context()
    loads = vm.suspension.loads
    fy = {s: float(loads.GetOutputPort(f"{s}_tire_lateral").Eval(
        loads.GetMyContextFromRoot(ctx))[0]) for s in ("left", "right")}
    ratio = tp.side_tire(v, "right").cornering_stiffness / v.tire.cornering_stiffness
    assert abs(fy["left"]) > 10.0
    assert fy["right"] / fy["left"] == pytest.approx(ratio, rel=1e-9)
    assert np.isfinite(vm.diagram.EvalTimeDerivatives(ctx).CopyToVector()).all()


def test_on_stands_the_driveline_turns_both_wheels_at_one_rate():
    """Shop condition (no contact): a deflated tire's sidewall is softer but both wheels turn
    at the target speed's rate (App. D: four-wheel drive on jack stands): no drift."""
    from nibble_drake.diagrams.corner import build_vehicle_model

    v = with_pressures(load_vehicle(), right=0.7 * REFERENCE_PRESSURE)
    vm = build_vehicle_model(v, sides=("left", "right"), speed=33.528, condition="shop")
    assert vm.wheel_hz_by_side["left"] == vm.wheel_hz_by_side["right"]
    assert not tp.pressures_differ(v, "shop") and tp.pressures_differ(v)
    assert vm.tires["right"].model.ring.kx == pytest.approx(
        v.tire.tangential.k * (1 - 0.3 * 0.7098), rel=1e-12)
