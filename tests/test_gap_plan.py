"""Test planning (issue 18): ``diagnose --suggest N`` and ``plan`` (analysis/gap/plan.py)."""

import math

import numpy as np
import pytest

from nibble_drake.analysis.gap.checks.synth import synth_runs
from nibble_drake.analysis.gap.fit.diagnose import diagnosis_of
from nibble_drake.analysis.gap.io.runs import Imbalance, Run, Shaker
from nibble_drake.analysis.gap.io.specs import parse_runs
from nibble_drake.analysis.gap.model.effects import EFFECTS
from nibble_drake.analysis.gap.model.forward import ForwardModel
from nibble_drake.analysis.gap.plan.suggest import TestPlan as Plan  # (not a pytest class)
from nibble_drake.analysis.gap.plan.suggest import choose_runs, suggest_runs
from nibble_drake.cli import main
from nibble_drake.vehicle import load_vehicle

SMALL = Plan(speeds_mph=(60.0, 70.0, 80.0), masses_g=(20.0, 40.0),
                 configurations=("L", "R", "LR"), modal_hz=(12.0, 14.0), modal_force_N=(100.0,))


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


@pytest.fixture(scope="module")
def forward(vehicle):
    return ForwardModel(vehicle)


@pytest.fixture(scope="module")
def few_runs_diagnosis(vehicle, forward):
    """Three road runs of a gauge-gain truth diagnosed among two effects (fast)."""
    runs, _ = synth_runs(effect="strain_gauge_gain", magnitude=0.6, seed=3,
                         runs="road:60:28:0,road:70:28:0,road:80:28:0", vehicle=vehicle,
                         forward=forward)
    return diagnosis_of(runs, vehicle=vehicle, forward=forward,
                        effects=["strain_gauge_gain", "sensor_filter"])


def test_suggested_specs_parse_and_lie_in_the_test_plan(few_runs_diagnosis):
    runs, basis = suggest_runs(few_runs_diagnosis, 3, plan=SMALL)
    assert len(runs) == 3
    plan_specs = SMALL.specs()
    assert len({r["spec"] for r in runs}) == 3  # no run suggested twice
    names = {c["name"] for c in basis["candidates"]}
    assert "none" in names and len(names) >= 2
    for r in runs:
        (spec,) = parse_runs(r["spec"])
        assert spec in plan_specs
        if spec.test == "modal":
            assert spec.shaker[0] in SMALL.modal_hz and spec.shaker[1] in SMALL.modal_force_N
        else:
            assert spec.speed_mph in SMALL.speeds_mph
            assert all(m in SMALL.masses_g for _, m, _ in spec.weights)
        assert r["separates"] and all(set(p) <= names for p in r["separates"])
        assert r["expected_separation"] > 0
        assert r["confusion_after"] <= r["confusion_before"] + 1e-12
    # the parameters of the selection are narrowed, never widened
    last = runs[-1]["narrows"]
    for eff in last.values():
        for v in eff.values():
            assert v["std_after"] <= v["std_before"] + 1e-12


def _road_only_case(forward):
    """Two candidates that differ on the road and agree exactly in modal runs: the
    cornering stiffness (road only) against the nominal."""
    plan = Plan(speeds_mph=(70.0,), masses_g=(28.0,), configurations=("L",),
                    modal_hz=(12.0, 14.0, 16.0), modal_force_N=(100.0,))
    eff = EFFECTS["tire_lateral_force"]
    cands = {"none": [], "tire_lateral_force": [(eff, {"cornering_scale": 2.5})]}
    return choose_runs(forward, cands, 2, plan=plan)


def test_candidates_differing_only_on_the_road_get_a_road_run_first(forward):
    runs, planner = _road_only_case(forward)
    assert runs[0]["spec"].startswith("road:70:")
    assert runs[0]["separates"] == [["none", "tire_lateral_force"]]
    assert runs[0]["expected_separation"] > 3.0
    # negative control: in the modal runs (standing: no tire force) they agree exactly
    for k, spec in enumerate(planner.specs):
        if spec.test == "modal":
            assert planner.pure[k, 0] < 1e-20 and planner.fit[k, 0] < 1e-20
        else:
            assert planner.fit[k, 0] > 0.1 and planner.pure[k, 0] > 1.0


def test_an_unlogged_channel_is_suggested_where_only_it_can_settle_the_pair(vehicle, forward):
    """Only the SW accelerometer logged and a gauge-gain truth: the nominal and the gain
    predict the SW channels identically (the gain acts on the tie-rod channels only), so
    no run settles them; `suggested_channels` names the tie-rod gauges, and only them
    (every other channel adds no difference: negative control), and without any of them
    the confusion is the greedy choice's own last value."""
    runs, _ = synth_runs(effect="strain_gauge_gain", magnitude=1.0, seed=5,
                         runs="road:60:28:0,road:70:28:0,road:80:28:0", vehicle=vehicle,
                         forward=forward)
    for run in runs:
        run.channels = {c: v for c, v in run.channels.items()
                        if c == "sw_angular_acceleration" or c.startswith("wheel_angle")}
    res = diagnosis_of(runs, vehicle=vehicle, forward=forward, effects=["strain_gauge_gain"])
    suggested, basis = suggest_runs(res, 2, plan=SMALL)
    assert [c["name"] for c in basis["candidates"]] == ["none", "strain_gauge_gain"]
    gains = basis["suggested_channels"]
    assert gains and {g["channel"] for g in gains} <= {"tie_rod_force_left",
                                                        "tie_rod_force_right"}
    for g in gains:
        assert g["separates"] == ["none", "strain_gauge_gain"]
        assert g["confusion_without"] == pytest.approx(suggested[-1]["confusion_after"],
                                                       abs=1e-6)
        assert g["confusion_without"] > 0.4  # inseparable on the SW channel
        assert g["confusion_with"] < 0.05  # one gauge on the suggested runs settles it
    from nibble_drake.analysis.gap.report.html import _suggested

    assert "also log <code>tie_rod_force_" in _suggested({"suggested_runs": suggested,
                                                           "suggestion_basis": basis})


def test_expected_separation_equals_two_forward_model_predictions(vehicle):
    fresh = ForwardModel(vehicle)  # an independent cache
    eff = EFFECTS["steering_dissipation"]
    cands = {"none": [], "steering_dissipation": [(eff, {"rack_damping_Ns_per_m": 3000.0})]}
    plan = Plan(speeds_mph=(65.0, 75.0), masses_g=(28.0,), configurations=("L",),
                    modal_hz=(14.0,), modal_force_N=(100.0,))
    runs, _ = choose_runs(ForwardModel(vehicle), cands, 3, plan=plan)
    for r in runs:
        (spec,) = parse_runs(r["spec"])
        if spec.test == "modal":
            run = Run(name="x", test="modal", sample_rate_hz=1000.0, time=np.arange(2.0),
                      channels={}, shaker=Shaker(spec.shaker[1], spec.shaker[0]))
        else:
            run = Run(name="x", test="road", sample_rate_hz=1000.0, time=np.arange(2.0),
                      channels={}, speed_mph=spec.speed_mph,
                      imbalance=[Imbalance(*w) for w in spec.weights])
        a = fresh.predict(run)
        b = fresh.predict(run, effects=[(eff, {"rack_damping_Ns_per_m": 3000.0})])
        d2 = sum((abs(a[c][k] - b[c][k]) / r["noise"][c]) ** 2
                 for c in r["channels"] for k in (1, 2))
        assert r["expected_separation"] == pytest.approx(math.sqrt(d2), rel=1e-3)
        assert r["expected_separation"] > 0
        # the sensor-model noise of a 2.5 s order fit at 1 kHz (SensorParams rms)
        from nibble_drake.systems.sensors import CHANNEL_SENSORS, sensor_model

        c = r["channels"][0]
        assert r["noise"][c] == pytest.approx(
            sensor_model(CHANNEL_SENSORS[c], vehicle.sensors)[3] * math.sqrt(2 / 2500))


@pytest.mark.parametrize("value", ["-1", "0", "2.5", "abc"])
def test_suggest_must_be_a_positive_integer(value, capsys):
    assert main(["diagnose", "runs", "--suggest", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--suggest" in err[0]


@pytest.mark.parametrize("value", ["-1", "0", "2.5"])
def test_plan_runs_count_must_be_a_positive_integer(value, capsys):
    assert main(["plan", "--runs-count", value]) == 2
    assert "--runs-count" in capsys.readouterr().err


def test_locate_without_any_link_names_no_path_subsystem():
    """Two channels that are no link's ends (the plan check's SW accelerometer + left gauge)
    with a significant gap: the location is "unknown", not an error (regression)."""
    from types import SimpleNamespace

    from nibble_drake.analysis.gap.fit.locate import locate

    ratios = [{"sw_angular_acceleration": (0.3 + 0.1j, 0.001, 0j, 0.001),
               "tie_rod_force_left": (0.2 - 0.1j, 0.001, 0j, 0.001)} for _ in range(3)]
    feats = [SimpleNamespace(run=SimpleNamespace(test="road"), speed_mph=s, wheel_hz=s / 5)
             for s in (60.0, 65.0, 70.0)]
    loc = locate(ratios, feats)
    assert loc["subsystem"] == "unknown" and loc["links"] == {}
    assert loc["channels"] == ["sw_angular_acceleration", "tie_rod_force_left"]
    # negative control: with the knuckle gyro the excitation->knuckle link exists
    for r in ratios:
        r["knuckle_yaw_rate"] = (0.25 + 0j, 0.001, 0j, 0.001)
    assert locate(ratios, feats)["subsystem"] != "unknown"


@pytest.mark.slow
def test_suggested_runs_beat_random_runs_on_ambiguous_cases(vehicle):
    """Issue 18's acceptance (benchmarks/gap_suggest.py; ~8 min with 2 workers): over 24
    ambiguous cases the suggested runs make the diagnosis right more often than random runs
    from the same test plan, by >= 0.15 (measured 0.542 vs 0.333, docs/gap.md)."""
    from nibble_drake.analysis.gap.checks.plan_check import suggestion_check

    res = suggestion_check(cases=24, seed=18, vehicle=vehicle, workers=2)
    assert res["cases"] == 24
    assert res["accuracy_suggested"] - res["accuracy_random"] >= 0.15
