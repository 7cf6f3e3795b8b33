"""Thesis friction: harmonic balance against the time domain (simulate_vehicle).

The fast check runs the corner for 1 s with the element's F_TR held at the harmonic
balance's value (``amplitude_source: parameter``): the time domain's nonuniform tire,
suspension plant, steering, Jenkins rack-housing element and ThesisMeshFriction must
give the balance's order-1 response once the mechanical transient (zeta ~0.07 at 13-16
Hz, time constant ~0.15 s) has gone. The slow checks run the estimator itself (the
element's F_TR from the running amplitude of the rack force, settling from F_TR = 0):
4 s corner runs at three speeds and a 3 s axle run (each 5-25 min on the shared 2-core
machine; ``pytest -m slow tests/test_vehicle_thesis_time.py``). Measured once (docs/analysis.md,
"Critical speed by friction model"): fixed force 2136.4 deg/s^2 / 61.87 N against the
balance's 2124.9 / 61.73; estimator, corner, 4 s: 466.9 / 2142.0 / 1506.4 deg/s^2 at 65 /
75 / 85 mph against 458.7 / 2124.9 / 1506.6 (85 mph lies beyond the fold, on the
high-force branch); the lead's 3 s axle runs 1048 / 1263 / 1160 / 1042 at 65-80 mph
against 1054.4 / 1264.2 / 1159.9 / 1041.2. A 1.5 s estimator run is not settled (1423
deg/s^2 at 75 mph: the corner's -249 N static rack force passes through the estimator's
mean filter for ~3 s), hence the fixed-force fast check.
"""

import dataclasses as dc

import pytest

from nibble_drake import units
from nibble_drake.analysis.linear.vehicle import order1_response
from nibble_drake.analysis.time_domain.vehicle_run import simulate_vehicle
from nibble_drake.vehicle import load_vehicle


def _compare(per, s, rel):
    assert per["sw_accel_order1_dps2"] == pytest.approx(s["sw_accel_order1_dps2"], rel=rel)
    assert per["tie_rod_force_order1_N"] == pytest.approx(s["tie_rod_force_order1_N"],
                                                          rel=rel)


def test_fixed_force_time_domain_matches_harmonic_balance():
    vehicle = load_vehicle()
    v = units.mph_to_mps(75.0)
    per = order1_response(vehicle, model="corner", speed=v, method="periodic",
                          friction_model="thesis")
    F = per["thesis_mesh"]["tie_rod_force_amplitude_N"]
    fr = vehicle.friction
    fixed = dc.replace(vehicle, friction=dc.replace(fr, thesis=dc.replace(
        fr.thesis, amplitude_source="parameter", force_amplitude=F)))
    run = simulate_vehicle(fixed, model="corner", speed=v, friction="thesis", duration=1.0,
                           settle_s=0.6)
    _compare(per, run.summary, 0.03)


@pytest.mark.slow
@pytest.mark.parametrize("mph", [65.0, 75.0, 85.0])
def test_estimator_time_domain_matches_harmonic_balance_corner(mph):
    vehicle = load_vehicle()
    v = units.mph_to_mps(mph)
    per = order1_response(vehicle, model="corner", speed=v, method="periodic",
                          friction_model="thesis")
    run = simulate_vehicle(vehicle, model="corner", speed=v, friction="thesis", duration=4.0)
    _compare(per, run.summary, 0.05)


@pytest.mark.slow
def test_estimator_time_domain_matches_harmonic_balance_axle():
    """The lead's 3 s axle runs gave 1048 / 1263 / 1160 / 1042 deg/s^2 at 65-80 mph."""
    vehicle = load_vehicle()
    v = units.mph_to_mps(70.0)
    per = order1_response(vehicle, model="axle", speed=v, method="periodic",
                          friction_model="thesis")
    run = simulate_vehicle(vehicle, model="axle", speed=v, friction="thesis", duration=3.0)
    _compare(per, run.summary, 0.05)
