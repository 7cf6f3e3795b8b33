"""Vehicle sensitivity and tolerance on the linearised vehicle (issue 8).

Numbers checked: the linear order-1 response against a short time-domain run (linear
friction), the rim-weight phasor against the tire model's own rim force, semi-analytic
gradients against central differences of the whole pipeline, the tolerance round trip,
the HSU pass/fail boundary at the admissible T1H, the CLI JSON contract.
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from nibble_drake import units
from nibble_drake.analysis import vehicle_sensitivity as vs
from nibble_drake.analysis.sensitivity import central_difference_gradient, vehicle_parameters
from nibble_drake.analysis.vehicle_response import (
    linear_vehicle,
    rim_weight_phasor,
    speed_sweep,
)
from nibble_drake.analysis.vehicle_tolerance import hsu_pass_fail, tolerance
from nibble_drake.params import ForceVariationHarmonic, HsuResults, Nonuniformity
from nibble_drake.vehicle import load_vehicle, with_parameter

ROOT = Path(__file__).resolve().parents[1]
SPEEDS = np.arange(60.0, 86.0, 1.0)


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


@pytest.fixture(scope="module")
def tol(vehicle):
    return tolerance(vehicle, speeds_mph=SPEEDS, threshold_dps2=400.0)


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


def test_linearisation_is_speed_independent_and_shared(vehicle):
    a = linear_vehicle(vehicle, speed=units.mph_to_mps(62.0))
    b = linear_vehicle(vehicle, speed=units.mph_to_mps(83.0))
    for x, y in zip(a.matrices(), b.matrices(), strict=True):
        assert np.max(np.abs(x - y)) <= 1e-10 * np.max(np.abs(x))
    r = speed_sweep(vehicle, [65.0, 75.0, 85.0], imbalance_g=28.0)
    assert r.shared_linearisation
    # Linear in the imbalance; a rim weight at the opposite angle flips only the phase.
    r2 = speed_sweep(vehicle, [65.0, 75.0, 85.0], imbalance_g=14.0, imbalance_angle_deg=180)
    assert r2.sw_accel_dps2 == pytest.approx(0.5 * r.sw_accel_dps2, rel=1e-12)
    assert r2.phasor == pytest.approx(-0.5 * r.phasor, rel=1e-12)


def test_per_speed_linearisation_path_agrees(vehicle, monkeypatch):
    from nibble_drake.analysis import vehicle_response

    speeds = [66.0, 74.0, 82.0]
    shared = speed_sweep(vehicle, speeds, imbalance_g=28.0)
    monkeypatch.setattr(vehicle_response, "_same", lambda a, b: False)
    each = speed_sweep(vehicle, speeds, imbalance_g=28.0)
    assert not each.shared_linearisation
    assert each.phasor == pytest.approx(shared.phasor, rel=1e-9)


def test_tolerance_is_consistent_and_round_trips(vehicle, tol):
    adm = np.array(tol["admissible_imbalance_g"])
    assert tol["max_imbalance_g"] == pytest.approx(adm.min(), rel=1e-12)
    assert tol["limiting_speed_mph"] == SPEEDS[int(np.argmin(adm))]
    assert 60.0 < tol["limiting_speed_mph"] < 85.0  # the resonance is inside the range
    # Round trip with the same response model: the admissible weight gives the threshold.
    for k in (0, int(np.argmin(adm)), len(SPEEDS) - 1):
        r = speed_sweep(vehicle, [SPEEDS[k]], imbalance_g=adm[k])
        assert r.sw_accel_dps2[0] == pytest.approx(400.0, rel=1e-9)
    # Doubling the threshold doubles every admissible amplitude (linear response).
    tol2 = tolerance(vehicle, speeds_mph=SPEEDS, threshold_dps2=800.0)
    assert np.array(tol2["admissible_t1h_N"]) == pytest.approx(
        2 * np.array(tol["admissible_t1h_N"]), rel=1e-12)


def test_hsu_pass_fail_switches_at_the_admissible_t1h(vehicle, tol):
    t1h = tol["max_t1h_N"]
    speeds = SPEEDS

    def tire(amplitude):
        return HsuResults(harmonics=[ForceVariationHarmonic(
            direction="tangential", order=1, amplitude=amplitude, phase=0.4,
            source="fixed")])

    ok = hsu_pass_fail(vehicle, tire(0.99 * t1h), speeds_mph=speeds)
    bad = hsu_pass_fail(vehicle, tire(1.01 * t1h), speeds_mph=speeds)
    assert ok["pass"] and not bad["pass"]
    assert bad["speed_of_max_mph"] == tol["t1h_limiting_speed_mph"]
    assert bad["max_sw_accel_dps2"] == pytest.approx(1.01 * 400.0, rel=1e-9)


GRADIENT_NAMES = [
    "steering.column_bearing_damping", "steering.sw_inertia", "friction.iwan.stiffness",
    "steering.torsion_bar_stiffness", "suspension.kingpin_inertia",
    "suspension.tie_rod_stiffness", "tire.rolling_radius", "tire.rim_radius",
    "suspension.wheel_assembly_mass", "tire.cornering_stiffness", "steering.pinion_radius",
    "suspension.uca_bushing_axial_damping",
]


def test_gradients_match_central_differences(vehicle):
    g = vs.gradients(vehicle, GRADIENT_NAMES, speeds_mph=SPEEDS)
    assert not g["base"]["on_edge"]
    base = vehicle_parameters(vehicle, GRADIENT_NAMES)
    fd = central_difference_gradient(vs.metrics_function(vehicle, speeds_mph=SPEEDS), base,
                                     GRADIENT_NAMES, rel_step=2e-4)
    for response, tol_abs in (("peak_sw_accel_dps2", 1e-6),
                              ("critical_speed_mph", 1e-4),
                              ("resonance_frequency_hz", 1e-5)):
        for n in GRADIENT_NAMES:
            exact = g["gradients"][response][n]
            numeric = fd[response][n] * base[n]  # d / d ln p
            assert exact == pytest.approx(numeric, rel=0.02, abs=tol_abs), (response, n)
    # Gradients that must be what they are: the response is proportional to R_H.
    assert g["gradients"]["peak_sw_accel_dps2"]["tire.rim_radius"] == pytest.approx(
        g["base"]["peak_sw_accel_dps2"], rel=1e-9)
    assert abs(g["gradients"]["critical_speed_mph"]["tire.rim_radius"]) < 1e-9


def test_parameter_list_is_physical_and_variable(vehicle):
    names = vs.parameter_names(vehicle)
    assert len(names) >= 40
    for n, *_ in vs.THESIS_VARIATIONS:
        assert n in names
    assert not any(n.startswith(("operating.", "sensors.", "friction.thesis.")) for n in names)
    # Every listed parameter can be varied by a percentage and validates (+-5 %: the
    # pinion radius and the rack travel per revolution must agree within 10 %).
    for n in names:
        value = vehicle_parameters(vehicle, [n])[n]
        assert value != 0.0 and math.isfinite(value)
        with_parameter(vehicle, n, value * 1.05)
        with_parameter(vehicle, n, value * 0.95)


def test_thesis_variations_directions(vehicle):
    """The physics the docs table rests on (docs/sensitivity.md)."""
    rows = {(r["name"], r["variation_pct"]): r for r in vs.variation_rows(
        [v for name, pct, *_ in vs.THESIS_VARIATIONS
         for v in vs.run_variations(vehicle, [name], pct, speeds_mph=SPEEDS)])}
    # More column damping lowers the resonant peak, but +-50 % is the weakest of the four.
    assert rows[("steering.column_bearing_damping", 50.0)]["peak_sw_accel_change_pct"] < 0
    assert rows[("steering.column_bearing_damping", -50.0)]["peak_sw_accel_change_pct"] > 0
    # Compliant friction is the strongest of the four; stiffer friction lowers the peak.
    swing = {n: max(abs(rows[(n, p)]["peak_sw_accel_change_pct"]),
                    abs(rows[(n, -p)]["peak_sw_accel_change_pct"]))
             for n, p, *_ in vs.THESIS_VARIATIONS}
    assert max(swing, key=swing.get) == "friction.iwan.stiffness"
    assert min(swing, key=swing.get) == "steering.column_bearing_damping"
    assert rows[("friction.iwan.stiffness", 20.0)]["peak_sw_accel_change_pct"] < 0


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
            "--variation-pct", "10", "--speeds-mph", "70:85:1", "--gradients", "varied",
            "--json", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert [(r["name"], r["variation_pct"]) for r in out["parameters"]] == [
        ("steering.sw_inertia", -10.0), ("steering.sw_inertia", 10.0),
        ("friction.iwan.stiffness", -10.0), ("friction.iwan.stiffness", 10.0)]
    for r in out["parameters"]:
        assert {"name", "variation_pct", "peak_sw_accel_change_pct",
                "critical_speed_change_mph"} <= set(r)
    assert set(out["gradients"]) == {"steering.sw_inertia", "friction.iwan.stiffness"}
    # A +-10 % variation is close to the linear estimate from the gradient.
    base = out["base"]["peak_sw_accel_dps2"]
    for r in out["parameters"]:
        linear = out["gradients"][r["name"]] * math.log1p(r["variation_pct"] / 100) / base
        assert 100 * linear == pytest.approx(r["peak_sw_accel_change_pct"], abs=3.0)
    assert (tmp_path / "sensitivity_tornado.png").exists()
    bad = cli("sensitivity", "--params", "steering.no_such_thing", "--json")
    assert bad.returncode == 2 and "--params" in bad.stderr and not bad.stdout


def test_time_domain_round_trip_at_the_limiting_speed(vehicle, tol):
    """The admissible imbalance at the limiting speed, simulated in the time domain with
    linear (stuck) friction, gives the threshold: checks the linear response model (FRF x
    rim-weight phasor) against the integrated Diagram. 1.2 s simulated (~0.5-1 min wall),
    order fit on the last 0.5 s (the 14.4 Hz mode's transient decays with tau ~ 0.17 s)."""
    from nibble_drake.analysis.vehicle_run import simulate_vehicle

    speed, grams = tol["limiting_speed_mph"], tol["max_imbalance_g"]
    run = simulate_vehicle(vehicle, model="corner", speed=units.mph_to_mps(speed),
                           friction="linear", duration=1.2, settle_s=0.7,
                           nonuniformity={"left": Nonuniformity(rim_mass=units.g_to_kg(grams))})
    assert run.summary["sw_accel_order1_dps2"] == pytest.approx(400.0, rel=0.05)
