"""Vehicle sensitivity and tolerance on the fast order-1 response (issue 8).

Numbers checked: the layer's response against ``vehicle_linear.order1_response`` (fresh
linearisation, the tire model's own blocked force), the rim-weight phasor against the
tire model's rim force, the tolerance round trip (harmonic balance at the admissible
imbalance = the threshold, through the independent path; time domain in the slow test),
the amplitude dependence (HB admits less than the stuck model), the HSU pass/fail
boundary, implicit HB gradients against central differences of the whole pipeline, the
CLI JSON contract.
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from nibble_drake import units
from nibble_drake.analysis.linear import vehicle as vl
from nibble_drake.analysis.linear.vehicle import response as vr
from nibble_drake.analysis.linear.vehicle.response import rim_weight_phasor, speed_sweep
from nibble_drake.analysis.studies import vehicle_sensitivity as vs
from nibble_drake.analysis.studies.sensitivity import central_difference_gradient
from nibble_drake.analysis.studies.vehicle_tolerance import hsu_pass_fail, tolerance
from nibble_drake.params import ForceVariationHarmonic, HsuResults, Nonuniformity
from nibble_drake.vehicle import with_parameter

ROOT = Path(__file__).resolve().parents[1]
SPEEDS = np.arange(60.0, 86.0, 1.0)


@pytest.fixture(scope="module")
def tol(vehicle):
    return tolerance(vehicle, speeds_mph=SPEEDS, threshold_dps2=400.0)


@pytest.fixture(scope="module")
def tol_linear(vehicle):
    return tolerance(vehicle, speeds_mph=SPEEDS, threshold_dps2=400.0, method="linear")


def test_rim_weight_phasor_is_the_tire_models_rim_force(vehicle):
    from nibble_drake.diagrams.corner import build_vehicle_model

    m, angle, speed = 0.028, 0.7, units.mph_to_mps(75.0)
    vm = build_vehicle_model(vehicle, speed=speed, friction="linear",
                             nonuniformity={"left": Nonuniformity(rim_mass=m, rim_angle=angle)})
    ctx = vm.default_context()
    tire = vm.tires["left"]
    omega = speed / vehicle.tire.rolling_radius
    F = rim_weight_phasor(mass_kg=m, omega=omega, rim_radius=vehicle.tire.rim_radius,
                          angle_rad=angle)
    for t in (0.0, 0.013, 0.031):
        ctx.SetTime(t)
        f = tire.GetOutputPort("hub_force_rim_mass").Eval(tire.GetMyContextFromRoot(ctx))
        expected = np.real(F * np.exp(1j * omega * t))
        # The tire adds the hub's small torsional twist to the weight's angle.
        assert f == pytest.approx(expected, rel=2e-3, abs=2e-3 * abs(F[0]))
    # ... and the blocked hub force of vehicle_linear (the HSU machine's force).
    blocked = vl.blocked_hub_force(vm, "left", Nonuniformity(rim_mass=m, rim_angle=angle))
    assert blocked == pytest.approx(F, rel=1e-9)


def test_layer_equals_order1_response_and_shares_one_linearisation(vehicle):
    """The layer (one shared linearisation, analytic rim-weight phasor) against a fresh
    ``order1_response`` per speed (its own linearisation and blocked force)."""
    speeds = [66.0, 74.0, 83.0]
    models, shared = vr.linear_models(vehicle, speeds)
    assert shared
    for method in ("periodic", "linear"):
        r = speed_sweep(vehicle, speeds, imbalance_g=14.0, imbalance_angle_deg=30.0,
                        method=method, models=(models, shared))
        each = speed_sweep(vehicle, speeds, imbalance_g=14.0, imbalance_angle_deg=30.0,
                           method=method,
                           models=vr.linear_models(vehicle, speeds, shared=False))
        assert not each.shared_linearisation
        assert each.phasor == pytest.approx(r.phasor, rel=1e-9)
        for s, value in zip(speeds, r.sw_accel_dps2, strict=True):
            ref = vl.order1_response(
                vehicle, model="axle", speed=units.mph_to_mps(s), method=method,
                nonuniformity={"left": Nonuniformity(rim_mass=0.014,
                                                     rim_angle=math.radians(30.0)),
                               "right": Nonuniformity()})
            assert value == pytest.approx(ref["sw_accel_order1_dps2"], rel=1e-8)


def test_stuck_response_is_linear_and_the_periodic_one_is_not(vehicle):
    lin = speed_sweep(vehicle, [74.0, 84.0], imbalance_g=28.0, method="linear")
    lin2 = speed_sweep(vehicle, [74.0, 84.0], imbalance_g=14.0, imbalance_angle_deg=180,
                       method="linear")
    assert lin2.phasor == pytest.approx(-0.5 * lin.phasor, rel=1e-12)
    hb = speed_sweep(vehicle, [74.0, 84.0], imbalance_g=28.0)
    hb2 = speed_sweep(vehicle, [74.0, 84.0], imbalance_g=14.0)
    # The Iwan element slips more at 28 g: softer, the SW mode nearer the band.
    assert np.all(hb.sw_accel_dps2 > 2.05 * hb2.sw_accel_dps2)
    assert np.all(hb.sw_accel_dps2 > 1.3 * lin.sw_accel_dps2)


def test_tolerance_round_trips_on_the_harmonic_balance(vehicle, tol, tol_linear):
    adm = np.array(tol["admissible_imbalance_g"])
    assert tol["max_imbalance_g"] == pytest.approx(adm.min(), rel=1e-12)
    assert tol["limiting_speed_mph"] == SPEEDS[int(np.argmin(adm))]
    assert 60.0 < tol["limiting_speed_mph"] < 85.0  # the resonance is inside the range
    assert tol["method"] == "periodic" and tol["friction"] == "iwan"
    # Round trip through the independent path (fresh linearisation, blocked force).
    for k in (0, int(np.argmin(adm)), len(SPEEDS) - 1):
        ref = vl.order1_response(
            vehicle, model="axle", speed=units.mph_to_mps(SPEEDS[k]), method="periodic",
            nonuniformity={"left": Nonuniformity(rim_mass=units.g_to_kg(adm[k])),
                           "right": Nonuniformity()})
        assert ref["sw_accel_order1_dps2"] == pytest.approx(400.0, rel=0.005)
    # Same for T1H, as a pure tangential blocked force at the limiting speed.
    k = SPEEDS.tolist().index(tol["t1h_limiting_speed_mph"])
    models, _ = vr.linear_models(vehicle, [SPEEDS[k]], shared=False)
    u = vr.input_vector(models[0], {"left": np.array([tol["max_t1h_N"], 0.0])})
    assert vr.order1(models[0], u).sw_accel_dps2 == pytest.approx(400.0, rel=1e-6)
    # The friction slips: the harmonic balance admits less than the stuck model
    # everywhere, and twice the threshold admits less than twice the imbalance.
    assert np.all(adm < np.array(tol_linear["admissible_imbalance_g"]))
    tol2 = tolerance(vehicle, speeds_mph=[tol["limiting_speed_mph"]], threshold_dps2=800.0)
    assert tol2["max_imbalance_g"] < 1.9 * tol["max_imbalance_g"]
    # The stuck model is proportional: twice the threshold, twice every amplitude.
    lin2 = tolerance(vehicle, speeds_mph=SPEEDS, threshold_dps2=800.0, method="linear")
    assert np.array(lin2["admissible_t1h_N"]) == pytest.approx(
        2 * np.array(tol_linear["admissible_t1h_N"]), rel=1e-9)


def test_hsu_pass_fail_switches_at_the_admissible_t1h(vehicle, tol):
    t1h = tol["max_t1h_N"]

    def tire(amplitude):
        return HsuResults(harmonics=[ForceVariationHarmonic(
            direction="tangential", order=1, amplitude=amplitude, phase=0.4,
            source="fixed")])

    ok = hsu_pass_fail(vehicle, tire(0.99 * t1h), speeds_mph=SPEEDS)
    bad = hsu_pass_fail(vehicle, tire(1.01 * t1h), speeds_mph=SPEEDS)
    assert ok["pass"] and not bad["pass"]
    assert bad["speed_of_max_mph"] == tol["t1h_limiting_speed_mph"]
    assert ok["max_sw_accel_dps2"] < 400.0 < bad["max_sw_accel_dps2"] < 1.05 * 400.0


GRADIENT_NAMES = [
    "steering.column_bearing_damping", "steering.sw_inertia", "friction.iwan.stiffness",
    "friction.iwan.residual_stiffness", "friction.iwan.breakaway",
    "steering.torsion_bar_stiffness", "suspension.kingpin_inertia",
    "suspension.tie_rod_stiffness", "tire.rolling_radius", "tire.rim_radius",
    "suspension.wheel_assembly_mass", "tire.cornering_stiffness",
]
GRADIENT_IMBALANCE_G = 14.0  # near the threshold level: the peak is inside 60-85 mph


def _check_gradients(vehicle, method, names):
    kw = {"speeds_mph": SPEEDS, "imbalance_g": GRADIENT_IMBALANCE_G, "method": method}
    g = vs.gradients(vehicle, names, **kw)
    assert not g["base"]["on_edge"]
    base = vs.parameters(vehicle, names)
    fd = central_difference_gradient(vs.metrics_function(vehicle, **kw), base, names,
                                     rel_step=2e-5)
    for response, tol_abs in (("peak_sw_accel_dps2", 1e-3),
                              ("critical_speed_mph", 1e-4),
                              ("resonance_frequency_hz", 1e-5)):
        for n in names:
            exact = g["gradients"][response][n]
            numeric = fd[response][n] * base[n]  # d / d ln p
            assert exact == pytest.approx(numeric, rel=0.02, abs=tol_abs), (response, n)
    return g


def test_harmonic_balance_gradients_match_central_differences(vehicle):
    """Implicit differentiation of the HB fixed point vs re-solving it (12 parameters)."""
    names = [*GRADIENT_NAMES, "friction.iwan.stiffness_scale"]
    g = _check_gradients(vehicle, "periodic", names)
    gp = g["gradients"]["peak_sw_accel_dps2"]
    # The response is proportional to R_H at fixed friction amplitudes, but the friction
    # amplitude grows with it: d ln peak / d ln R_H > 1.
    assert gp["tire.rim_radius"] > 1.05 * g["base"]["peak_sw_accel_dps2"]
    # The derived factor scales both stiffnesses: its gradient is their sum.
    assert gp["friction.iwan.stiffness_scale"] == pytest.approx(
        gp["friction.iwan.stiffness"] + gp["friction.iwan.residual_stiffness"], rel=1e-6)


def test_stuck_gradients_match_central_differences(vehicle):
    # (Not the rolling radius here: the stuck peak lies between two nearly equal grid
    # points, 74 and 75 mph, and a step in R swaps them, so the central difference of
    # the parabola vertex jumps; the implicit gradient is fine, see the HB test.)
    names = [n for n in GRADIENT_NAMES if n != "tire.rolling_radius"]
    g = _check_gradients(vehicle, "linear", names)
    # Stuck: the response is proportional to R_H (F = m R_H Omega^2).
    assert g["gradients"]["peak_sw_accel_dps2"]["tire.rim_radius"] == pytest.approx(
        g["base"]["peak_sw_accel_dps2"], rel=1e-6)
    assert abs(g["gradients"]["critical_speed_mph"]["tire.rim_radius"]) < 1e-6
    assert abs(g["gradients"]["peak_sw_accel_dps2"]["friction.iwan.breakaway"]) < 1e-9


def test_parameter_list_is_physical_and_variable(vehicle):
    names = vs.parameter_names(vehicle)
    assert len(names) >= 40
    for n, *_ in vs.THESIS_VARIATIONS:
        assert n in names or n in vs.DERIVED
    assert "friction.iwan.breakaway" in names  # slip acts in the harmonic balance
    assert "friction.iwan.breakaway" not in vs.parameter_names(vehicle, "linear")
    assert not any(n.startswith(("operating.", "sensors.", "friction.thesis.")) for n in names)
    # Every listed parameter can be varied by a percentage and validates (+-5 %: the
    # pinion radius and the rack travel per revolution must agree within 10 %).
    for n in names:
        value = vs.parameter_value(vehicle, n)
        assert value != 0.0 and math.isfinite(value)
        with_parameter(vehicle, n, value * 1.05)
        with_parameter(vehicle, n, value * 0.95)
    scaled = vs.vehicle_with(vehicle, {"friction.iwan.stiffness_scale": 1.2})
    assert scaled.friction.iwan.stiffness == pytest.approx(1.2 * vehicle.friction.iwan.stiffness)
    assert scaled.friction.iwan.residual_stiffness == pytest.approx(
        1.2 * vehicle.friction.iwan.residual_stiffness)
    assert scaled.friction.iwan.breakaway == vehicle.friction.iwan.breakaway


def test_thesis_variations_with_the_slipping_friction(vehicle):
    """The physics the docs table rests on (docs/sensitivity.md), at the threshold level
    (14 g) where the nibble peak is inside 60-85 mph."""
    kw = {"speeds_mph": SPEEDS, "imbalance_g": GRADIENT_IMBALANCE_G}
    rows = {(r["name"], r["variation_pct"]): r for r in vs.variation_rows(
        [v for name, pct, *_ in vs.THESIS_VARIATIONS
         for v in vs.run_variations(vehicle, [name], pct, **kw)])}

    def peak(n, p):
        return rows[(n, p)]["peak_sw_accel_change_pct"]

    # More column damping lowers the peak; with the friction slipping it acts (a few %).
    assert peak("steering.column_bearing_damping", 50.0) < -1.0
    assert peak("steering.column_bearing_damping", -50.0) > 1.0
    # Softer compliant friction / more SW inertia: the slipping SW mode comes down into
    # the band and moves the critical speed by several mph (the thesis's "shifts the
    # resonant frequency").
    assert peak("friction.iwan.stiffness_scale", -20.0) > 10.0
    assert peak("friction.iwan.stiffness_scale", 20.0) < 0
    assert peak("steering.sw_inertia", 25.0) > 10.0
    assert abs(rows[("steering.sw_inertia", 25.0)]["critical_speed_change_mph"]) > 3.0


def cli(*argv):
    return subprocess.run([sys.executable, "-m", "nibble_drake.cli", *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


def test_tolerance_cli_json_contract(tmp_path, tol):
    hsu = tmp_path / "tire.yaml"
    hsu.write_text("reference_speed_mph: 75\n"
                   f"t1h: {{amplitude_N: {0.5 * tol['max_t1h_N']}, phase_deg: 10}}\n")
    p = cli("tolerance", "--speeds-mph", "60:85:1", "--threshold-dps2", "400", "--json",
            "--hsu", str(hsu), "--out", str(tmp_path / "o"))
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    for key in ("max_imbalance_g", "max_t1h_N", "limiting_speed_mph",
                "admissible_imbalance_g", "speeds_mph"):
        assert key in out
    assert out["speeds_mph"] == SPEEDS.tolist()
    assert out["max_imbalance_g"] == pytest.approx(tol["max_imbalance_g"], rel=1e-9)
    assert out["hsu"]["pass"] is True
    assert (tmp_path / "o" / "tolerance.png").exists()
    bad = cli("tolerance", "--threshold-dps2", "-3", "--json")
    assert bad.returncode == 2 and "--threshold-dps2" in bad.stderr and not bad.stdout


def test_sensitivity_cli_json_contract(tmp_path):
    p = cli("sensitivity", "--params", "steering.sw_inertia", "friction.iwan.stiffness",
            "--variation-pct", "10", "--speeds-mph", "66:82:1", "--gradients", "varied",
            "--imbalance-g", "14", "--json", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert [(r["name"], r["variation_pct"]) for r in out["parameters"]] == [
        ("steering.sw_inertia", -10.0), ("steering.sw_inertia", 10.0),
        ("friction.iwan.stiffness", -10.0), ("friction.iwan.stiffness", 10.0)]
    for r in out["parameters"]:
        assert {"name", "variation_pct", "peak_sw_accel_change_pct",
                "critical_speed_change_mph"} <= set(r)
    assert set(out["gradients"]) == {"steering.sw_inertia", "friction.iwan.stiffness"}
    assert out["method"] == "periodic" and not out["base_on_edge"]
    # A +-10 % variation is close to the linear estimate from the gradient.
    base = out["base"]["peak_sw_accel_dps2"]
    for r in out["parameters"]:
        linear = out["gradients"][r["name"]] * math.log1p(r["variation_pct"] / 100) / base
        assert 100 * linear == pytest.approx(r["peak_sw_accel_change_pct"], abs=3.0)
    assert (tmp_path / "sensitivity_tornado.png").exists()
    bad = cli("sensitivity", "--params", "steering.no_such_thing", "--json")
    assert bad.returncode == 2 and "--params" in bad.stderr and not bad.stdout


@pytest.mark.slow
def test_time_domain_round_trip_at_the_limiting_speed(vehicle, tol):
    """The admissible imbalance at the limiting speed, simulated in the time domain with
    the vehicle's (iwan) friction on the axle, gives the threshold within 5 %. 2 s
    simulated, order fit on the last 0.5 s. Measured: 12.524 g at 74 mph -> 397.9
    deg/s^2 (-0.52 %), ~6 min wall on the loaded 2-core box."""
    from nibble_drake.analysis.time_domain.vehicle_run import simulate_vehicle

    speed, grams = tol["limiting_speed_mph"], tol["max_imbalance_g"]
    run = simulate_vehicle(vehicle, model="axle", speed=units.mph_to_mps(speed),
                           friction=vehicle.friction.model, duration=2.0, settle_s=1.5,
                           nonuniformity={"left": Nonuniformity(rim_mass=units.g_to_kg(grams)),
                                          "right": Nonuniformity()})
    assert run.summary["sw_accel_order1_dps2"] == pytest.approx(400.0, rel=0.05)
