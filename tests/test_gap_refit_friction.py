"""Issue 17, second bullet: the friction state re-solved at each effect trial
(``ForwardModel(refit_friction=True)``), the default for Iwan vehicles (docs/gap.md)."""

import dataclasses as dc
import math

import numpy as np
import pytest

from nibble_drake.analysis.gap.io.runs import Imbalance, Run
from nibble_drake.analysis.gap.model.effects import EFFECTS
from nibble_drake.analysis.gap.model.forward import ForwardModel
from nibble_drake.params import Nonuniformity, SensorParams
from nibble_drake.units import MPH_TO_MPS

HANDS = {"inertia_kgm2": 0.03, "stiffness_Nm_per_rad": 50.0, "damping_Nms_per_rad": 0.5}


def _hands_vehicle(vehicle):
    st = vehicle.steering
    return dc.replace(vehicle, steering=dc.replace(
        st, sw_inertia=st.sw_inertia + HANDS["inertia_kgm2"],
        column_mount_stiffness=st.column_mount_stiffness + HANDS["stiffness_Nm_per_rad"],
        column_bearing_damping=st.column_bearing_damping + HANDS["damping_Nms_per_rad"]))


@pytest.mark.parametrize("speed", [60.0, 68.0])
def test_refit_effect_is_the_harmonic_balance_of_the_changed_vehicle(vehicle, speed):
    """driver_hands is exactly a change of three vehicle parameters (test_gap_forward); with
    the friction re-solved its prediction is the first-harmonic balance of that changed
    vehicle (order1_response(method="periodic"), its own Iwan amplitudes) to 1e-6, where the
    friction frozen at the nominal's state is 5-14 % off (measured 172.97 vs 200.60 deg/s^2
    at 60 mph, 571.2 vs 594.4 at 68)."""
    from nibble_drake.analysis.linear.vehicle import order1_response

    hb = order1_response(_hands_vehicle(vehicle), model="axle", speed=speed * MPH_TO_MPS,
                         method="periodic",
                         nonuniformity={"left": Nonuniformity(rim_mass=0.028),
                                        "right": Nonuniformity()})
    meta = Run(name="m", test="road", sample_rate_hz=1000.0, time=np.arange(2.0), channels={},
               speed_mph=speed, imbalance=[Imbalance("left", 28.0, 0.0)])
    meta.wheel_hz_measured = hb["wheel_hz"]
    got = {}
    for refit in (False, True):
        fm = ForwardModel(vehicle, refit_friction=refit)
        fm.sensors = SensorParams(bandwidth_hz=1e6)
        p = fm.predict(meta, effects=[(EFFECTS["driver_hands"], HANDS)])
        got[refit] = math.degrees(abs(p["sw_angular_acceleration"][1]))
    assert got[True] == pytest.approx(hb["sw_accel_order1_dps2"], rel=1e-6)
    assert abs(got[False] / hb["sw_accel_order1_dps2"] - 1) > 0.03


def test_refit_is_the_default_and_nominal_unchanged(vehicle):
    """The default for the Iwan vehicle (issue 17), off when the friction is stuck; with no
    effect and no nuisance the refit model is the nominal."""
    assert ForwardModel(vehicle).refit_friction is True
    assert ForwardModel(vehicle, friction="stuck").refit_friction is False
    meta = Run(name="m", test="road", sample_rate_hz=1000.0, time=np.arange(2.0), channels={},
               speed_mph=66.0, imbalance=[Imbalance("left", 28.0, 0.0)])
    a = ForwardModel(vehicle, refit_friction=False).predict(meta)
    b = ForwardModel(vehicle, refit_friction=True).predict(meta)
    for c in a:
        assert b[c][1] == pytest.approx(a[c][1], rel=1e-12, abs=1e-15)


def test_warm_start_gives_the_same_balance(vehicle):
    """solve_friction_amplitudes(initial=...) converges to the same amplitudes as the start
    from the stuck response (1e-7), from a start 30 % off."""
    from nibble_drake.analysis.linear.vehicle import linearize_vehicle, solve_friction_amplitudes

    vlm = linearize_vehicle(vehicle, model="axle", speed=65 * MPH_TO_MPS)
    u = np.zeros(len(vlm.base.input_names), dtype=complex)
    u[vlm.base.input_index("hub_fore_aft_force")] = 60j
    u[vlm.base.input_index("hub_vertical_force")] = -60.0
    f = vlm.wheel_hz
    cold, _ = solve_friction_amplitudes(vlm, u, f)
    warm, info = solve_friction_amplitudes(
        vlm, u, f, initial={n: 1.3 * a for n, a in cold.amplitudes.items()})
    assert info["converged"]
    for n, a in cold.amplitudes.items():
        assert warm.amplitudes[n] == pytest.approx(a, rel=1e-7)


@pytest.mark.slow
def test_thesis_case_with_refit_friction(tmp_path, vehicle):
    """The 12-run thesis case synthesised and diagnosed with the friction re-solved at every
    trial: both effects named and sized (measured: gain 1.968, rack damping 6126 vs 6000
    N s/m, shrink 0.880). Its wall time (30 s on the idle machine) is measured in
    benchmarks/gap_diagnose.py, not asserted here: a timed test fails on a loaded machine
    (it did, issue 25)."""

    from nibble_drake.analysis.gap.checks.synth import synth_runs, write_synth
    from nibble_drake.analysis.gap.fit.diagnose import diagnose
    from nibble_drake.analysis.gap.io.runs import load_runs

    runs, truth = synth_runs(effect="steering_dissipation+strain_gauge_gain", seed=7, runs="12",
                             vehicle=vehicle, forward=ForwardModel(vehicle, refit_friction=True))
    write_synth(runs, truth, tmp_path)
    (tmp_path / "truth.json").unlink()
    res = diagnose(load_runs(tmp_path), vehicle=vehicle,
                   forward=ForwardModel(vehicle, refit_friction=True))
    assert sorted(res["effects"]) == ["steering_dissipation", "strain_gauge_gain"]
    assert res["parameters"]["strain_gauge_gain"]["gain"] == pytest.approx(2.0, rel=0.05)
    assert res["parameters"]["steering_dissipation"]["rack_damping_Ns_per_m"] == \
        pytest.approx(6000.0, rel=0.1)
    assert res["shrink_fraction"] > 0.8
