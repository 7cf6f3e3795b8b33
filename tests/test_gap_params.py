"""Any vehicle parameter as a candidate cause (issue 17): param:NAME effects, the screen,
parameter truths in synthesis and the CLI."""

import json
import math

import numpy as np
import pytest

from nibble_drake.analysis.gap.checks.check import param_case_list, param_score
from nibble_drake.analysis.gap.checks.synth import synth_runs
from nibble_drake.analysis.gap.fit import diagnose as dg
from nibble_drake.analysis.gap.fit.features import run_features
from nibble_drake.analysis.gap.fit.problem import FitProblem
from nibble_drake.analysis.gap.fit.screen import screen_names, screen_parameters
from nibble_drake.analysis.gap.fit.weights import residual_vector
from nibble_drake.analysis.gap.io.specs import parse_runs
from nibble_drake.analysis.gap.model.forward import ForwardModel
from nibble_drake.analysis.gap.model.param_effects import GRID_NODES, param_effect
from nibble_drake.analysis.gap.model.param_forward import ParamForwardModel
from nibble_drake.analysis.gap.model.scaling import to_unit
from nibble_drake.cli import main
from nibble_drake.errors import InputError
from nibble_drake.vehicle import get_parameter, with_parameter

RUNS = "road:54:28:0,road:60:28:0,road:66:28:0,road:72:28:0,road:78:28:0,road:63:20:120"
CHANNELS = ("sw_angular_acceleration", "tie_rod_force_left", "rack_acceleration",
            "knuckle_yaw_rate")


@pytest.fixture(scope="module")
def forward(vehicle):
    return ParamForwardModel(vehicle)


def _meta_runs(vehicle):
    """Runs (metadata only) of every condition: road, shop, modal on the default rig and
    on the axle (the modal rig's steering goes through the phasor interpolation)."""
    runs, _ = synth_runs(effect="none", seed=1, vehicle=vehicle, forward=ForwardModel(vehicle),
                         runs="road:76:L28@0+R28@180,shop:70:28:0,modal:14:66.7,"
                              "modal:13:100:axle", duration_s=1.0)
    return runs


@pytest.mark.parametrize("name", ["suspension.tie_rod_stiffness", "suspension.kingpin_inertia",
                                  pytest.param("steering.torsion_bar_stiffness",
                                               marks=pytest.mark.slow)])
def test_parameter_effect_matches_the_exact_relinearised_vehicle(vehicle, forward, name):
    """Between grid nodes the interpolated effect equals a vehicle built with the changed
    value and linearised from scratch (its own ForwardModel, every speed), near resonance
    crossings included (the kingpin inertia moves the toe mode through the band: phasor
    interpolation was 35-60 % off there, the state-space interpolation 4e-4)."""
    eff = param_effect(f"param:{name}")
    runs = _meta_runs(vehicle)
    base = float(get_parameter(vehicle, name))
    worst = 0.0
    for s in (0.6, 2.7):
        assert s not in GRID_NODES
        exact_model = ForwardModel(with_parameter(vehicle, name, base * s))
        for run in runs:
            got = forward.predict(run, effects=[(eff, {"scale": s})])
            exact = exact_model.predict(run)
            for c in CHANNELS:
                if abs(exact[c][1]) > 1e-9:
                    worst = max(worst, abs(got[c][1] / exact[c][1] - 1.0))
    assert worst < 5e-3
    # the effect is not the nominal (the comparison can fail)
    nominal = forward.predict(runs[0])
    changed = forward.predict(runs[0], effects=[(eff, {"scale": 0.6})])
    assert abs(changed["sw_angular_acceleration"][1] / nominal["sw_angular_acceleration"][1]
               - 1.0) > 0.02


def test_scale_one_is_the_nominal_and_log_scale_round_trips(vehicle, forward):
    eff = param_effect("param:suspension.tie_rod_stiffness")
    run = _meta_runs(vehicle)[0]
    a = forward.predict(run)
    b = forward.predict(run, effects=[(eff, {"scale": 1.0})])
    # To the harmonic balance's tolerance (1e-8): the friction is re-solved on either path,
    # warm-started from the run's last balance, so the call history moves the last digits.
    assert all(b[c][1] == pytest.approx(a[c][1], rel=1e-6, abs=0) for c in a)
    plain = ForwardModel(vehicle).predict(run)  # the nominal: the base model's
    assert all(plain[c][k] == pytest.approx(a[c][k], rel=1e-6, abs=0)
               for c in a for k in (1, 2))
    for s in (0.25, 0.5, 1.0, 3.1, 4.0):
        (u,) = to_unit(eff, {"scale": s})
        assert FitProblem.combo([(eff, {})], [u])[0][1]["scale"] == pytest.approx(s)
    assert to_unit(eff, {"scale": 1.0})[0] == pytest.approx(0.5)  # log scale: 1 mid-way
    assert eff.subsystem == "suspension"
    assert param_effect("param:friction.iwan.stiffness").subsystem == "steering"


def _problem(vehicle, forward, effect, seed=5):
    runs, truth = synth_runs(effect=effect, seed=seed, vehicle=vehicle, forward=forward,
                             runs=RUNS, duration_s=2.0)
    feats = [run_features(r, vehicle) for r in runs]
    problem = FitProblem(feats, forward)
    idx = list(range(len(feats)))
    return problem, (lambda combo: residual_vector(problem.ratios(idx, combo))), truth


SCREEN = ["suspension.tie_rod_stiffness", "steering.torsion_bar_stiffness",
          "suspension.kingpin_inertia", "suspension.knuckle_mass", "steering.sw_inertia",
          "suspension.uca_bushing_axial_stiffness", "tire.cornering_stiffness"]


@pytest.mark.parametrize("truth,top", [("param:suspension.tie_rod_stiffness=0.6", 1),
                                       ("param:steering.torsion_bar_stiffness=1.8", 3)])
def test_screen_puts_the_true_parameter_on_top(vehicle, forward, truth, top):
    problem, residual, _ = _problem(vehicle, forward, truth)
    ranking = screen_parameters(problem, residual, SCREEN)
    names = [r["name"] for r in ranking]
    key, scale = truth.split("=")
    assert key in names[:top]
    best = ranking[names.index(key)]
    assert best["score"] > 0.5
    assert best["scale"] == pytest.approx(float(scale), rel=0.3)


def test_screen_on_a_nominal_truth_explains_little(vehicle, forward):
    """Negative control: with no change in the truth no parameter explains much (the gap
    is the nuisance: noise and the 3 % scatter)."""
    problem, residual, _ = _problem(vehicle, forward, "none")
    ranking = screen_parameters(problem, residual, SCREEN)
    assert ranking[0]["score"] < 0.5
    gap = float(np.linalg.norm(residual([])))
    assert gap > 0


def test_screen_names_are_scalable_vehicle_keys(vehicle):
    names = screen_names(vehicle)
    assert "suspension.tie_rod_stiffness" in names and "steering.rack_mass" in names
    assert not any(n.startswith(("sensors.", "operating.")) for n in names)
    assert "suspension.curb_lca_angle" not in names and "tire.rim_radius" not in names


def test_diagnose_names_a_halved_tie_rod_stiffness_at_half(vehicle, forward):
    """The acceptance case with a restricted candidate set (the full screen: slow test
    below): the tie-rod stiffness halved comes out as that parameter at ~0.5x, not as the
    gauge or a misalignment, and not unexplained."""
    runs, truth = synth_runs(effect="param:suspension.tie_rod_stiffness=0.5", seed=7,
                             vehicle=vehicle, forward=forward, runs=RUNS, duration_s=2.0)
    res = dg.diagnose(runs, vehicle=vehicle, forward=forward,
                      effects=["strain_gauge_gain", "misalignment", "steering_dissipation",
                               "param:suspension.tie_rod_stiffness"])
    assert res["effects"] == ["param:suspension.tie_rod_stiffness"]
    assert res["parameters"]["param:suspension.tie_rod_stiffness"]["scale"] == \
        pytest.approx(0.5, rel=0.1)
    assert res["location"]["subsystem"] == "suspension"
    assert res["shrink_fraction"] > 0.8
    assert "parameter_screen" not in res


def test_physical_effect_preferred_when_a_parameter_explains_it_equally():
    """The ranking penalty: a parameter effect with the same held-out gap ranks after the
    physical effect, and needs a gap more than 1 - 1/1.15 smaller to rank first."""
    assert dg.PARAM_PENALTY > 0.1
    phys = 0.1 * (1 + dg.PENALTY)
    assert 0.1 * (1 + dg.PENALTY) * (1 + dg.PARAM_PENALTY) > phys
    assert 0.085 * (1 + dg.PENALTY) * (1 + dg.PARAM_PENALTY) < phys


def test_synth_parameter_truth_grammar(vehicle):
    from nibble_drake.analysis.gap.checks.synth import truth_effects, truth_values

    (eff,) = truth_effects("param:suspension.tie_rod_stiffness=0.5")
    assert eff.name == "param:suspension.tie_rod_stiffness"
    assert truth_values(eff, 1.0) == {"scale": 0.5}
    assert truth_values(eff, 0.5)["scale"] == pytest.approx(math.sqrt(0.5))  # log scale
    assert truth_values(eff, 0.0) == {"scale": 1.0}
    effs = truth_effects("param:steering.torsion_bar_stiffness=2+strain_gauge_gain")
    assert [e.name for e in effs] == ["param:steering.torsion_bar_stiffness",
                                      "strain_gauge_gain"]
    for bad in ("param:steering.nope=0.5", "param:suspension.tie_rod_stiffness=9",
                "param:suspension.tie_rod_stiffness=x", "param:sensors.bandwidth_hz=2",
                "param:suspension.geometry=2"):
        with pytest.raises(InputError, match="--effect"):
            truth_effects(bad)


def test_parameter_truth_is_the_exact_changed_vehicle(vehicle):
    """A synthetic parameter truth is the changed vehicle linearised from scratch (not the
    diagnosis's interpolation): without nuisance its runs equal that vehicle's nominal."""
    spec = parse_runs("road:66:28:0")
    fm = ForwardModel(vehicle)
    a, _ = synth_runs(effect="param:suspension.kingpin_inertia=1.3", seed=2, runs=spec,
                      vehicle=vehicle, forward=fm, scatter=0.0, duration_s=0.5)
    changed = with_parameter(vehicle, "suspension.kingpin_inertia",
                             1.3 * vehicle.suspension.kingpin_inertia)
    b, _ = synth_runs(effect="none", seed=2, runs=spec, vehicle=changed,
                      forward=ForwardModel(changed), scatter=0.0, duration_s=0.5)
    y1, y2 = a[0].channels["tie_rod_force_left"], b[0].channels["tie_rod_force_left"]
    assert np.max(np.abs(y1 - y2)) < 1e-9 * np.max(np.abs(y2))


def test_param_case_list_and_score():
    cases = param_case_list(12, 3)
    names = {c["effect"].split("=")[0] for c in cases}
    assert len(names) >= 4 and all(c["screen_params"] for c in cases)
    scales = [float(c["effect"].split("=")[1]) for c in cases]
    assert all(1.6 < max(s, 1 / s) < 2.4 for s in scales)
    recs = [{"truth": "param:a=0.5", "truth_parameter": "param:a", "truth_scale": 0.5,
             "fitted_scale": 0.55, "named": ["param:a"], "named_subsystems": ["steering"],
             "subsystem": "steering", "truth_subsystem": "steering", "shrink_fraction": 0.9},
            {"truth": "param:b=2", "truth_parameter": "param:b", "truth_scale": 2.0,
             "fitted_scale": 1.2, "named": ["param:b"], "named_subsystems": ["suspension"],
             "subsystem": "suspension", "truth_subsystem": "suspension",
             "shrink_fraction": 0.5},
            {"truth": "param:b=2", "truth_parameter": "param:b", "truth_scale": 2.0,
             "fitted_scale": None, "named": ["strain_gauge_gain"],
             "named_subsystems": ["sensor"], "subsystem": "sensor",
             "truth_subsystem": "suspension", "shrink_fraction": 0.4}]
    s = param_score(recs)
    assert s["parameter_named_rate"] == pytest.approx(1 / 3)  # 1.2 vs 2: outside 25 %
    assert s["sensor_blame_rate"] == pytest.approx(1 / 3)
    assert s["accuracy"] == pytest.approx(2 / 3)
    assert s["n_parameters"] == 2


# ------------------------------------------------------------------------------ CLI
@pytest.mark.parametrize("argv,option", [
    (["diagnose", "runs", "--effects", "param:suspension.tie_rod_stifness"], "--effects"),
    (["diagnose", "runs", "--effects", "param:operating.speed"], "--effects"),
    (["diagnose", "runs", "--effects", "param:"], "--effects"),
    (["diagnose", "runs", "--effects", "param:steering.rack_mass,"], "--effects"),
    (["diagnose", "runs", "--effects", "strain_gauge_gain", "bogus"], "--effects"),
    (["synth-measured", "--effect", "param:steering.nope=0.5", "--seed", "1", "--out", "x"],
     "--effect"),
    (["diagnose-check", "--cases", "2", "--seed", "1", "--truth", "maybe"], "--truth"),
])
def test_cli_bad_parameter_names_exit_2_naming_the_option(capsys, argv, option):
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and option in err[0]
    if "param:" in " ".join(argv) and option == "--effects":
        assert "vehicle show" in err[0]  # where valid names are


def test_cli_diagnose_with_a_parameter_effect(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("NIBBLE_DRAKE_QUIET", "1")
    d = tmp_path / "runs"
    assert main(["synth-measured", "--effect", "param:suspension.tie_rod_stiffness=0.5",
                 "--seed", "4", "--runs", RUNS, "--out", str(d), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["count"] == 6
    truth = json.loads((d / "truth.json").read_text())
    assert truth["parameters"] == {"param:suspension.tie_rod_stiffness": {"scale": 0.5}}
    assert truth["subsystem"] == "suspension" and truth["parameter_truth"]
    (d / "truth.json").unlink()
    assert main(["diagnose", str(d), "--effects", "strain_gauge_gain",
                 "param:suspension.tie_rod_stiffness", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["effects"] == ["param:suspension.tie_rod_stiffness"]
    assert out["parameters"]["param:suspension.tie_rod_stiffness"]["scale"] == \
        pytest.approx(0.5, rel=0.1)
    assert {r["effect"] for r in out["ranking"]} == {"strain_gauge_gain",
                                                     "param:suspension.tie_rod_stiffness"}


def test_effects_option_expands_comma_lists():
    from nibble_drake.commands.gap import _effect_names

    assert _effect_names("param:suspension.tie_rod_stiffness,steering.torsion_bar_stiffness") \
        == ["param:suspension.tie_rod_stiffness", "param:steering.torsion_bar_stiffness"]
    assert _effect_names("misalignment") == ["misalignment"]
    assert _effect_names("param:friction.iwan.stiffness_scale") == \
        ["param:friction.iwan.stiffness_scale"]  # a derived factor


@pytest.mark.slow
def test_halved_tie_rod_found_by_the_screen_with_the_whole_library(vehicle):
    """Acceptance (issue 17), slow: the default 12 runs, the tie-rod stiffness halved,
    ``diagnose --screen-params`` with the whole library: the parameter at ~0.5x."""
    fm = ForwardModel(vehicle)
    runs, _ = synth_runs(effect="param:suspension.tie_rod_stiffness=0.5", seed=3,
                         vehicle=vehicle, forward=fm)
    res = dg.diagnose(runs, vehicle=vehicle, forward=fm, screen_params=True)
    assert res["parameter_screen"][0]["name"] == "param:suspension.tie_rod_stiffness"
    assert res["effects"] == ["param:suspension.tie_rod_stiffness"]
    assert res["parameters"]["param:suspension.tie_rod_stiffness"]["scale"] == \
        pytest.approx(0.5, rel=0.1)
    assert res["shrink_fraction"] > 0.8
