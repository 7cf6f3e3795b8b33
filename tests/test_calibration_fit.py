"""The calibration fit (issue 26, ``analysis/calibration/fit.py``) and ``nibble-drake
calibrate``: a synthetic recovery on the real fast paths (rig resonances and one tie-rod
force), an unidentifiable product and a fit at a bound on cheap stand-in evaluators, and
the command's JSON keys, files and exit 2 on a bad facts file."""

import dataclasses as dc
import json
import math

import pytest

from nibble_drake.analysis.calibration.facts import Fact, load_facts
from nibble_drake.analysis.calibration.fit import calibrate
from nibble_drake.analysis.calibration.overlay import write_overlay
from nibble_drake.analysis.calibration.priors import load_priors, vehicle_at
from nibble_drake.analysis.studies.vehicle_sensitivity import parameter_value
from nibble_drake.cli import main
from nibble_drake.errors import InputError
from nibble_drake.vehicle import load_vehicle


@pytest.fixture(scope="module")
def truck():
    return load_vehicle()


@pytest.fixture(scope="module")
def priors(truck):
    return load_priors("f150", vehicle=truck)


def _fact(name, value, sigma):
    return Fact(name=name, kind="order1_amplitude", unit="-", source="test",
                status="derived", conditions={}, value=value, uncertainty=sigma,
                channel="sw_accel")


def _scale(vehicle, name, published):
    return parameter_value(vehicle, name) / published


def test_synthetic_recovery_on_the_rig_and_the_tie_rod(truck, priors):
    # Facts computed on the fast paths from the published vehicle with two parameters
    # changed; the fit (prior included) recovers both within 10 %.
    from nibble_drake.analysis.calibration.evaluate import evaluate_facts

    facts = [f for f in load_facts("thesis").fitted()
             if f.kind in ("rig_resonance", "tie_rod_force")]
    truth = {"steering.sw_inertia": 1.15, "suspension.kingpin_inertia": 1.3}
    rows = evaluate_facts(vehicle_at(truck, priors, truth), facts)
    sigma = {"Hz": 0.01, "N": 0.3}
    synthetic = [dc.replace(f, value=r["model"], uncertainty=sigma[f.unit])
                 for f, r in zip(facts, rows, strict=True)]
    result = calibrate(synthetic, priors, truck, params=list(truth))
    assert result["valid"] and result["status"] == "calibrated"
    got = {p["name"]: p["scale"] for p in result["parameters"]}
    for name, s in truth.items():
        assert abs(got[name] / s - 1) <= 0.10, (name, got[name])
        row = next(p for p in result["parameters"] if p["name"] == name)
        assert row["interval_90_setting"][0] <= row["setting"] <= row["interval_90_setting"][1]
    assert all(r["after"]["met"] for r in result["facts"])
    assert set(result["identifiability"]["identifiable"]) == set(truth)


def test_two_parameters_acting_as_a_product_are_reported_unidentifiable(truck, priors):
    a, b = "steering.sw_inertia", "steering.rack_mass"
    pa, pb = priors[a].published, priors[b].published

    def product(vehicle, facts):
        ab = _scale(vehicle, a, pa) * _scale(vehicle, b, pb)
        return [10.0 * ab, 5.0 * ab ** 2][:len(facts)]

    facts = [_fact("f1", 11.0, 0.05), _fact("f2", 5.0 * 1.1 ** 2, 0.05)]
    result = calibrate(facts, priors, truck, params=[a, b], evaluator=product)
    ident = result["identifiability"]
    assert set(ident["unidentifiable"]) == {a, b}
    assert ident["n_significant"] == 1
    combo = ident["unidentifiable_combinations"][0]
    assert set(combo["components"]) == {a, b}
    ca, cb = combo["components"][a], combo["components"][b]
    assert ca * cb < 0  # ln a - ln b: the ratio is what the facts cannot see
    # one significant direction shared by the two (weighted by their prior sigmas)
    assert ident["scores"][a] + ident["scores"][b] == pytest.approx(1.0, abs=1e-6)
    ab = math.prod(p["scale"] for p in result["parameters"])
    assert abs(ab - 1.1) < 0.01  # the product itself is fitted


def test_a_fit_that_needs_a_parameter_outside_its_range_is_not_valid(truck, priors, tmp_path):
    name = "steering.sw_inertia"  # plausible x0.8-1.25
    published = priors[name].published

    def linear(vehicle, facts):
        return [10.0 * _scale(vehicle, name, published)]

    result = calibrate([_fact("f", 16.0, 0.1)], priors, truck, params=[name],
                       evaluator=linear)  # needs x1.6
    assert not result["valid"] and result["status"] == "needs_to_leave_plausible_range"
    flag = result["bound_flags"][0]
    assert flag["name"] == name and flag["bound"] == "high"
    assert "needs to leave its plausible range" in flag["message"]
    assert result["parameters"][0]["scale"] == pytest.approx(1.25, rel=1e-3)
    with pytest.raises(InputError, match="not a valid calibration"):
        write_overlay(result, tmp_path / "o.yaml")
    assert not (tmp_path / "o.yaml").exists()


def _standin(vehicle, facts):
    """Every quantitative fact off by (3 ln s - 0.5) sigma, s the kingpin inertia scale;
    the qualitative ones a small decrease."""
    s = _scale(vehicle, "suspension.kingpin_inertia", 1.2)
    return [-0.05 if f.is_qualitative else
            f.value + f.uncertainty * (3.0 * math.log(s) - 0.5) for f in facts]


def test_cli_json_keys_files_and_overlay(monkeypatch, tmp_path, capsys):
    from nibble_drake.analysis.calibration import fit

    monkeypatch.setattr(fit, "fast_path_evaluator", lambda **kw: _standin)
    out = tmp_path / "cal"
    rc = main(["calibrate", "--facts", "thesis", "--params", "suspension.kingpin_inertia",
               "--hold-out", "rig_resonance_2lbf", "--out", str(out), "--json"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    data = json.loads(captured.out)
    for key in ("valid", "status", "note", "parameters", "changed_parameters", "facts",
                "held_out", "identifiability", "conflicts", "bound_flags", "facts_met",
                "seconds", "overlay", "files"):
        assert key in data, key
    assert data["valid"] and data["parameters_fitted"] == ["suspension.kingpin_inertia"]
    p = data["changed_parameters"][0]
    assert p["scale"] == pytest.approx(math.exp(0.5 / 3), rel=0.02)
    held = {r["name"] for r in data["held_out"]}
    assert "rig_resonance_2lbf" in held and "variation_sw_inertia" in held
    assert "rig_resonance_2lbf" not in {r["name"] for r in data["facts"]}
    assert {"singular_values", "scores", "unidentifiable_combinations"} <= \
        set(data["identifiability"])
    assert {"pairs", "leave_one_out", "conflicting_facts"} <= set(data["conflicts"])
    assert sorted(f.name for f in out.iterdir()) == ["calibration.json",
                                                     "vehicle_overlay.yaml"]
    assert json.loads((out / "calibration.json").read_text())["status"] == "calibrated"
    text = (out / "vehicle_overlay.yaml").read_text()
    assert "plausible x0.8-2" in text and "Why uncertain" in text
    calibrated = load_vehicle(out / "vehicle_overlay.yaml")
    assert calibrated.suspension.kingpin_inertia == pytest.approx(p["value_si"])
    # the plain text names the same things
    assert main(["calibrate", "--facts", "thesis", "--params",
                 "suspension.kingpin_inertia"]) == 0
    text = capsys.readouterr().out
    assert "changed parameters" in text and "identifiability" in text
    assert "conflicts" in text and "held out" in text


@pytest.mark.parametrize("argv,needle", [
    (["--facts", "BAD"], "kind"),
    (["--facts", "thesis", "--params", "steering.sw_inertai"], "--params"),
    (["--facts", "thesis", "--hold-out", "nosuch"], "--hold-out"),
    (["--facts", "nowhere.yaml"], "--facts"),
])
def test_cli_bad_input_exits_2_with_one_line(argv, needle, tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: nibble-facts/1\nfacts:\n  - name: x\n    kind: resonance\n"
                   "    value: 1\n    uncertainty: 1\n    unit: Hz\n    source: s\n"
                   "    status: measured\n")
    argv = [str(bad) if a == "BAD" else a for a in argv]
    rc = main(["calibrate", *argv, "--json"])
    captured = capsys.readouterr()
    assert rc == 2 and captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], captured.err


def test_the_screen_ranks_by_what_a_parameter_can_do_for_the_misfit(truck, priors):
    good, loud = "suspension.kingpin_inertia", "steering.sw_inertia"
    pg, pl = priors[good].published, priors[loud].published

    def standin(vehicle, facts):
        g, ll = math.log(_scale(vehicle, good, pg)), math.log(_scale(vehicle, loud, pl))
        return [1.0 + 0.5 * g + 50.0 * ll, 2.0 + 80.0 * ll]

    facts = [_fact("off", 1.3, 0.05), _fact("pinned", 2.0, 0.05)]
    result = calibrate(facts, priors, truck, params=[good, loud, "tire.hub_inertia"],
                       evaluator=standin, screen=True, screen_top=1)
    screen = result["screen"]
    assert screen["selected"][0] == good  # the one that helps, not the loudest
    assert screen["rows"][0]["name"] == good and screen["rows"][0]["chi2_reduction"] > 1
    assert "tire.hub_inertia" not in screen["selected"]  # moves nothing
    assert result["parameters_fitted"] == screen["selected"]


def test_rig_facts_shifted_by_the_time_domain_offset():
    """--time-domain-rig's correction: a rig fact's fitted value moves by -(td - fast) so
    that the fast path plus the offset meets the measured value; other facts unchanged."""
    from nibble_drake.analysis.calibration.time_rig import corrected_facts

    thesis = load_facts("thesis")
    rig = [f for f in thesis if f.kind == "rig_resonance"][:2]
    road = next(f for f in thesis if f.kind == "critical_speed")
    result = {"facts": [{"name": rig[0].name, "after": {"model": rig[0].value + 0.05}},
                        {"name": rig[1].name, "after": {"model": rig[1].value - 0.02}},
                        {"name": road.name, "after": {"model": 75.3}}]}
    td = {rig[0].name: rig[0].value + 0.30, rig[1].name: rig[1].value - 0.02}
    out = {f.name: f for f in corrected_facts([*rig, road], result, td)}
    assert out[rig[0].name].value == pytest.approx(rig[0].value - 0.25)
    assert out[rig[1].name].value == pytest.approx(rig[1].value)
    assert out[road.name] is road
