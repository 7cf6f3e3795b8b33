"""The calibration's blind check (issue 26, ``analysis/calibration/check.py``) on a cheap
stand-in evaluator whose identifiability is known: one parameter seen alone
(identifiable), two acting as a sum of logs (a product: unidentifiable), the rest unseen.
The scoring is checked both ways: a recovered truth and a wrong value, an honest report
and a claim of identifying the unidentifiable."""

import math

import numpy as np
import pytest

from nibble_drake.analysis.calibration.check import (
    TOLERANCE,
    check_case,
    draw_case,
    oracle_identifiability,
    score_case,
    summarise,
)
from nibble_drake.analysis.calibration.facts import Fact
from nibble_drake.analysis.calibration.priors import load_priors
from nibble_drake.analysis.studies.vehicle_sensitivity import parameter_value
from nibble_drake.cli import main
from nibble_drake.vehicle import load_vehicle

SEEN = "steering.sw_inertia"
PRODUCT = ("tire.tangential.k", "tire.hub_inertia")  # equal priors (x0.8-1.25)


@pytest.fixture(scope="module")
def setup():
    truck = load_vehicle()
    priors = load_priors("f150", vehicle=truck)
    published = {n: parameter_value(truck, n) for n in (SEEN, *PRODUCT)}

    def stand_in(vehicle, facts):
        ln = {n: math.log(parameter_value(vehicle, n) / published[n]) for n in published}
        vals = {"f1": 10.0 + 5.0 * ln[SEEN],
                "f2": 5.0 + 3.0 * (ln[PRODUCT[0]] + ln[PRODUCT[1]]),
                "f3": 2.0 + 1.0 * ln[SEEN] + 2.0 * (ln[PRODUCT[0]] + ln[PRODUCT[1]])}
        return [vals[f.name] for f in facts]

    facts = [Fact(name=n, kind="order1_amplitude", unit="-", source="test",
                  status="derived", conditions={}, value=v, uncertainty=0.02,
                  channel="sw_accel") for n, v in (("f1", 10.0), ("f2", 5.0), ("f3", 2.0))]
    return truck, priors, facts, stand_in


def _case(setup, settings):
    truck, priors, facts, stand_in = setup
    return check_case(settings, facts=facts, priors=priors, vehicle=truck,
                      evaluator=stand_in)


def test_oracle_sees_the_lone_parameter_and_not_the_product(setup):
    truck, priors, facts, stand_in = setup
    ident = oracle_identifiability(truck, priors, facts, {SEEN: 1.1}, stand_in)
    assert ident["scores"][SEEN] > 0.99
    assert ident["scores"][PRODUCT[0]] == pytest.approx(0.5, abs=0.01)
    assert ident["scores"][PRODUCT[1]] == pytest.approx(0.5, abs=0.01)
    assert ident["scores"]["suspension.tie_rod_stiffness"] < 1e-12
    assert ident["n_significant"] == 2


def test_identifiable_truth_is_recovered_by_the_blind_fit(setup):
    case = _case(setup, {SEEN: 1.18})
    assert case["identifiable"] and case["recovered"], case
    p = case["parameters"][0]
    assert abs(p["fitted"] / 1.18 - 1) <= TOLERANCE
    assert SEEN in case["claimed_identifiable"]


def test_a_product_is_reported_unidentifiable_and_not_claimed(setup):
    case = _case(setup, {PRODUCT[0]: 1.15, SEEN: 0.9})
    assert not case["identifiable"]
    assert case["unidentifiable_reported"], case
    assert PRODUCT[0] not in case["claimed_identifiable"]
    assert case["facts_met"]  # the facts are met by some split of the product


def test_scoring_fails_a_wrong_value_and_a_false_claim(setup):
    _, priors, _, _ = setup
    oracle = {"scores": {SEEN: 0.95, PRODUCT[0]: 0.5}}
    result = {"settings": {SEEN: 1.18 * (1 + 2 * TOLERANCE)}, "valid": True,
              "status": "calibrated", "facts_met": True,
              "cost": {"facts_chi2_after": 0.0},
              "identifiability": {"identifiable_overall": [SEEN]}}
    wrong = score_case(priors, {SEEN: 1.18}, oracle, result)
    assert wrong["identifiable"] and not wrong["recovered"]
    result["settings"] = {PRODUCT[0]: 1.3}
    result["identifiability"]["identifiable_overall"] = [PRODUCT[0]]
    claim = score_case(priors, {PRODUCT[0]: 1.3}, oracle, result)
    assert not claim["identifiable"] and not claim["unidentifiable_reported"]
    s = summarise([{**wrong, "case": 0}, {**claim, "case": 1}], seed=0)
    assert s["recovered_rate"] == 0.0 and s["unidentifiable_reported_rate"] == 0.0
    assert s["identifiable_cases"] == 1 and s["unidentifiable_cases"] == 1


def test_draws_stay_inside_the_range_and_away_from_the_published(setup):
    _, priors, _, _ = setup
    rng = np.random.default_rng(3)
    for _ in range(200):
        for name, s in draw_case(priors, rng, priors.names()).items():
            p = priors[name]
            assert p.low < s < p.high
            assert abs(s - p.nominal) > 0


def test_cli_refuses_bad_facts_before_any_work(tmp_path, capsys):
    bad = tmp_path / "f.yaml"
    bad.write_text("format: nibble-facts/1\nfacts: [{name: x}]\n")
    assert main(["calibrate-check", "--cases", "2", "--facts", str(bad), "--json"]) == 2
    out = capsys.readouterr()
    assert out.out == "" and str(bad) in out.err


def test_forward_selection_sees_a_pair_and_skips_a_repeat(setup):
    """Two parameters that explain the facts only together are both selected, with the
    linear solution at their truths; a third that repeats the first's secant adds nothing
    and is not selected; a single-parameter ranking would not tell them apart."""
    from nibble_drake.analysis.calibration.select import forward_selection

    _, priors, _, _ = setup
    a, b = np.array([40.0, 0.0, 10.0]), np.array([0.0, 30.0, -10.0])
    names = ["steering.sw_inertia", "tire.hub_inertia", "tire.tangential.k"]
    x_true = {names[0]: 0.15, names[1]: -0.12}
    r0 = -(a * x_true[names[0]] + b * x_true[names[1]])
    rows = []
    for name, vec in zip(names, (a, b, a), strict=True):
        p = priors[name]
        ends = {}
        for side, end in (("low", p.low), ("high", p.high)):
            x_end = math.log(end)
            ends[side] = {"setting": end, "change_sigma": {
                f"f{i}": float(v) for i, v in enumerate(vec * x_end)}}
        rows.append({"name": name, "ends": ends})
    selected, steps, x = forward_selection(rows, r0, priors)
    assert set(selected) == {names[0], names[1]} or set(selected) == {names[2], names[1]}
    assert len(selected) == 2 and len(steps) == 2
    got = dict(zip(selected, x, strict=True))
    first = names[0] if names[0] in got else names[2]
    assert got[first] == pytest.approx(0.15, abs=0.01)
    assert got[names[1]] == pytest.approx(-0.12, abs=0.01)


def test_cli_writes_each_case_as_it_finishes(tmp_path, capsys, monkeypatch):
    """``--out``: a case file per finished case (a stopped run keeps them), the summary at
    the end, the same JSON on stdout."""
    import json

    import nibble_drake.analysis.calibration.check as check

    def fake(n, seed, *, facts_name, jobs, progress, on_case):
        cases = [{"case": k, "truth": {SEEN: 1.1}, "identifiable": True, "recovered": True,
                  "valid": True, "facts_met": True,
                  "parameters": [{"name": SEEN, "truth": 1.1, "fitted": 1.1,
                                  "oracle_score": 1.0}]} for k in range(n)]
        for c in cases:
            on_case(c)
            assert (tmp_path / f"case_{c['case']:03d}.json").exists()
        return {**summarise(cases, seed), "pool": [SEEN], "facts": facts_name,
                "seconds": 0.0}

    monkeypatch.setattr(check, "calibrate_check", fake)
    assert main(["calibrate-check", "--cases", "3", "--out", str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["recovered_rate"] == 1.0 and out["out"] == str(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "calibrate_check.json", "case_000.json", "case_001.json", "case_002.json"]
    assert json.loads((tmp_path / "calibrate_check.json").read_text())["cases"] == 3


def test_linearised_map_shrinks_a_weakly_seen_change_by_the_prior():
    """One parameter, one fact: J = s (sigma per unit coordinate), prior sigma p: the
    linearised MAP of noise-free facts is x_t s^2 p^2 / (1 + s^2 p^2) (1 sigma of the prior
    seen by one fact sigma: half the change)."""
    from nibble_drake.analysis.calibration.check import linearised_map
    from nibble_drake.analysis.calibration.identify import Coordinate

    priors = load_priors("f150", vehicle=load_vehicle())
    c = Coordinate(priors[SEEN])
    x_t = 0.5 * c.upper
    p = c.sigma(x_t)
    for s_p, expect in ((1.0, 0.5), (10.0, 100.0 / 101.0)):
        got = linearised_map(np.array([[s_p / p]]), [c], np.array([x_t]))[SEEN]
        assert c.coordinate(got) == pytest.approx(expect * x_t, rel=1e-6)
