"""``diagnose-check --faults`` (issue 28): the blind check on truths with measurement faults.

The cases (``fault_case_list``: a fault alone, a fault beside a library effect twice, a
clean case), the records (``truth_faults``, ``named_faults``; the check without faults
keeps its records' keys), the scores on hand-made records (each rate able to fail), the
command's refusal with the other truths, and one real case through ``run_case`` (the
forward model with the friction stuck, 8 road runs).
"""

import pytest

from nibble_drake.analysis.gap.checks import check
from nibble_drake.analysis.gap.checks.check import (
    FAULT_ALONE,
    FAULT_BESIDE,
    FAULT_CLEAN,
    case_list,
    diagnose_check,
    fault_case_list,
    fault_items,
    fault_score,
    run_case,
    score,
)
from nibble_drake.analysis.gap.checks.faults import parse_faults
from nibble_drake.analysis.gap.model.effects import EFFECTS
from nibble_drake.cli import main
from nibble_drake.errors import InputError

RECORD_KEYS = {"truth", "truth_subsystem", "in_library", "magnitude", "named", "subsystem",
               "shrink_fraction", "gap_before", "gap_after"}
"""The keys of a library case's record before issue 28's check (``case_record``)."""
RATES = ("fault_named_rate", "fault_channel_rate", "cause_beside_fault_rate",
         "false_fault_rate")
TIE_RODS = {"tie_rod_force_left", "tie_rod_force_right"}


def _channels(spec):
    (fault,) = parse_faults(spec)
    if hasattr(fault, "channels"):
        return set(fault.channels)
    return {fault.channel}


def test_fault_case_list_cycles_alone_beside_beside_clean():
    cases = fault_case_list(24, 5)
    slots = ["clean" if c["faults"] is None else "alone" if c["effect"] == "none" else
             "beside" for c in cases]
    assert slots == ["alone", "beside", "beside", "clean"] * 6
    assert sum(c["faults"] is None for c in cases) == 6  # the clean share: a quarter
    alone = [c["faults"] for c in cases if c["faults"] and c["effect"] == "none"]
    assert alone == list(FAULT_ALONE)  # every fault alone once in 24 cases
    kinds = {parse_faults(c["faults"])[0].item.split(":")[0] for c in cases if c["faults"]}
    assert kinds == {"polarity", "unit", "swap", "delay"}
    touched = set().union(*(_channels(c["faults"]) for c in cases
                            if c["faults"] and not c["faults"].startswith("delay")))
    assert touched == TIE_RODS | {"sw_angular_acceleration"}
    beside = [c for c in cases if c["faults"] and c["effect"] != "none"]
    assert len(beside) == 12 and all(c["effect"] in EFFECTS for c in beside)
    assert all(not c["faults"].startswith("delay") for c in beside)  # delays alone only
    for c in beside:
        assert c["effect"] in FAULT_BESIDE[c["faults"]]
        if c["effect"] == "strain_gauge_gain":  # it scales the tie rods: not beside theirs
            assert not (_channels(c["faults"]) & TIE_RODS)
    clean = [c["effect"] for c in cases if c["faults"] is None]
    assert clean == [*FAULT_CLEAN, "none"]  # the nominal first, then the effects
    # the per-case draws are case_list's: magnitude, seed and angle of case i
    draws = [(c["magnitude"], c["seed"], c["angle_deg"]) for c in case_list(24, 5)]
    assert [(c["magnitude"], c["seed"], c["angle_deg"]) for c in cases] == draws


def test_fault_case_list_leaves_out_skipped_effects():
    cases = fault_case_list(40, 2, skip={"steering_dissipation": "cannot act"})
    assert all(c["effect"] != "steering_dissipation" for c in cases)
    assert {c["effect"] for c in cases if c["faults"] and c["effect"] != "none"} >= \
        {"driver_hands", "strain_gauge_gain"}


def test_fault_items_are_in_the_diagnosis_convention():
    assert fault_items({"fault": "polarity", "channel": "tie_rod_force_right", "runs": []}) \
        == [{"fault": "polarity", "channel": "tie_rod_force_right"}]
    assert fault_items({"fault": "unit", "channels": ["tie_rod_force_left",
                                                      "tie_rod_force_right"]}) == \
        [{"fault": "unit", "channel": "tie_rod_force_left"},
         {"fault": "unit", "channel": "tie_rod_force_right"}]
    assert fault_items({"fault": "swap", "channels": ["tie_rod_force_left",
                                                      "tie_rod_force_right"]}) == \
        [{"fault": "swap", "channel": "tie_rod_force_left+tie_rod_force_right"}]
    assert fault_items({"fault": "delay", "channels": ["a", "b"], "delay_s": 0.008}) == \
        [{"fault": "delay", "channel": "a+b"}]


def _rec(truth, named, truth_faults=(), named_faults=()):
    lib = truth in EFFECTS
    return {"truth": truth, "truth_subsystem": EFFECTS[truth].subsystem if lib else "none",
            "in_library": lib, "magnitude": 1.0, "named": list(named),
            "subsystem": EFFECTS[named[0]].subsystem if named[0] in EFFECTS else "none",
            "shrink_fraction": 0.9, "gap_before": 1.0, "gap_after": 0.1,
            "truth_faults": [dict(zip(("fault", "channel"), f, strict=True))
                             for f in truth_faults],
            "named_faults": [dict(zip(("fault", "channel"), f, strict=True))
                             for f in named_faults]}


POL = ("polarity", "tie_rod_force_right")
SWAP = ("swap", "tie_rod_force_left+tie_rod_force_right")
UNITS = [("unit", "tie_rod_force_left"), ("unit", "tie_rod_force_right")]
DELAY_ALL = ("delay", "sw_angular_acceleration+sw_angular_rate+tie_rod_force_left")


def test_fault_scores_count_right_on_hand_made_records():
    good = [
        _rec("none", ["unexplained"], [POL], [POL]),  # alone, named
        _rec("steering_dissipation", ["steering_dissipation"], [SWAP], [SWAP]),  # beside
        _rec("none", ["unexplained"], UNITS, UNITS),
        _rec("none", ["unexplained"], [DELAY_ALL], [("delay", "sw_angular_rate")]),
        _rec("driver_hands", ["driver_hands"]),  # clean
    ]
    out = fault_score(good)
    assert [out[k] for k in RATES] == [1.0, 1.0, 1.0, 0.0]
    assert out["n_fault_cases"] == 4 and out["n_clean_cases"] == 1
    assert out["accuracy"] == 1.0 and out["false_alarm_rate"] == 0.0
    assert set(score(good)) < set(out)  # the usual scores over all cases besides

    # each rate can fail: a wrong kind, a wrong channel, a wrong cause, a false fault
    wrong_kind = _rec("none", ["unexplained"], [POL], [("unit", "tie_rod_force_right")])
    wrong_channel = _rec("none", ["unexplained"], [POL], [("polarity", "tie_rod_force_left")])
    half_unit = _rec("none", ["unexplained"], UNITS, UNITS[:1])
    wrong_cause = _rec("steering_dissipation", ["unexplained"], [SWAP], [SWAP])
    false_fault = _rec("none", ["unexplained"], (), [POL])
    out = fault_score([wrong_kind, wrong_channel, half_unit, wrong_cause, false_fault])
    assert out["fault_named_rate"] == pytest.approx(3 / 4)  # the wrong kind only
    assert out["fault_channel_rate"] == pytest.approx(1 / 4)  # only the swap is all right
    assert out["cause_beside_fault_rate"] == 0.0
    assert out["false_fault_rate"] == 1.0
    assert out["accuracy"] == pytest.approx(4 / 5)  # the missed cause
    # a delay named on a channel that was not delayed is the wrong channel
    off = _rec("none", ["unexplained"], [("delay", "sw_angular_rate")],
               [("delay", "sw_angular_rate+rack_acceleration")])
    assert fault_score([off])["fault_channel_rate"] == 0.0


def test_fault_scores_without_cases_are_none_and_the_text_says_why():
    from nibble_drake.commands.gap import check_text

    out = fault_score([_rec("none", ["unexplained"])])
    assert out["fault_named_rate"] is None and out["cause_beside_fault_rate"] is None
    assert out["false_fault_rate"] == 0.0
    text = check_text(out)
    assert "fault_named_rate: n/a (no case with a fault)" in text
    assert "cause_beside_fault_rate: n/a (no case with a fault beside an effect)" in text
    assert "false_fault_rate: 0.000" in text


def _fake_check(monkeypatch, faults):
    """diagnose_check with the case runner replaced (no synthesis, no diagnosis): the
    cases it runs and the scores it returns."""
    seen = []

    def fake_run(case, vehicle, runs_spec="12", refit_friction=None, friction=None):
        seen.append(case)
        rec = _rec(case["effect"] if case["effect"] in EFFECTS else "none", ["unexplained"])
        if "faults" not in case:
            return {k: rec[k] for k in RECORD_KEYS}
        return rec

    monkeypatch.setattr(check, "run_case", fake_run)
    monkeypatch.setattr(check, "acting_effects", lambda *a, **k: (list(EFFECTS), {}))
    monkeypatch.setattr(check, "_forward", lambda *a, **k: None)
    out = diagnose_check(cases=8, seed=4, vehicle=None, workers=1, faults=faults)
    return seen, out


def test_the_check_without_faults_runs_case_list_and_scores_as_before(monkeypatch):
    seen, out = _fake_check(monkeypatch, False)
    assert seen == case_list(8, 4)
    assert all("faults" not in c for c in seen)
    assert not set(RATES) & set(out) and "n_fault_cases" not in out
    assert list(out) == [*score([]), "skipped_effects"]
    seen, out = _fake_check(monkeypatch, True)
    assert seen == fault_case_list(8, 4)
    assert list(out)[:4] == list(RATES)


def test_faults_and_pairs_are_refused_where_they_do_not_apply(capsys):
    """``--faults`` takes model and time truths (the time check's own cycle), not parameter
    truths; ``--pairs`` model truths without faults: exit 2, one line naming the option."""
    for extra, word in ((["--faults", "--truth", "params"], "params"),
                        (["--pairs", "--truth", "time"], "--pairs"),
                        (["--pairs", "--faults"], "--pairs")):
        code = main(["diagnose-check", "--cases", "1", "--seed", "1", *extra])
        assert code == 2
        cap = capsys.readouterr()
        err = cap.err.strip().splitlines()
        assert len(err) == 1 and extra[0] in err[0] and word in err[0] and cap.out == ""
    with pytest.raises(InputError, match="--faults"):
        diagnose_check(cases=1, seed=1, vehicle=None, truths="params", faults=True)
    with pytest.raises(InputError, match="--pairs"):
        diagnose_check(cases=1, seed=1, vehicle=None, faults=True, pairs=True)


def test_time_fault_cases_cycle_faults_beside_the_damping_and_a_clean_control():
    from nibble_drake.analysis.gap.checks.truth_time import (
        TIME_FAULT_CASES,
        time_case_list,
        time_fault_case_list,
    )

    cases = time_fault_case_list(8, 5)
    assert [(c["effect"], c["faults"]) for c in cases] == \
        [TIME_FAULT_CASES[i % len(TIME_FAULT_CASES)] for i in range(8)]
    plain = time_case_list(8, 5)
    assert [c["seed"] for c in cases] == [c["seed"] for c in plain]  # the same draws
    assert any(f is None for _, f in TIME_FAULT_CASES)  # a clean control
    assert {e for e, f in TIME_FAULT_CASES if f} == {"none", "steering_dissipation"}


def test_pair_cases_and_their_score():
    from nibble_drake.analysis.gap.checks.check import PAIR_CASES, pair_case_list, pair_score
    from nibble_drake.analysis.gap.io.specs import parse_runs

    cases = pair_case_list(6, 2)
    assert [c["effect"] for c in cases] == [PAIR_CASES[i % len(PAIR_CASES)] for i in range(6)]
    rec = {"truth": "a+b", "truth_subsystem": "steering", "in_library": True,
           "magnitude": 1.0, "subsystem": "steering", "shrink_fraction": 0.9,
           "gap_before": 0.3, "gap_after": 0.01}
    out = pair_score([{**rec, "named": ["b", "a"]}, {**rec, "named": ["a"]},
                      {**rec, "named": ["a", "c"]}, {**rec, "named": ["unexplained"]}])
    assert out["both_named_rate"] == 0.25 and out["one_named_rate"] == 0.5
    assert out["accuracy"] == 0.25
    from nibble_drake.analysis.gap.checks.check import PAIR_RUNS

    both = [s for s in parse_runs(PAIR_RUNS) if len(s.weights) == 2]
    assert len(parse_runs(PAIR_RUNS)) == 12 and len(both) == 11


def test_a_case_without_faults_keeps_the_record_keys_of_before(vehicle):
    """A case of ``case_list`` through ``run_case`` (friction stuck, 8 runs): exactly the
    record keys of before; the same case as a clean fault case gains the two fault keys."""
    case = case_list(1, 3)[0]
    rec = run_case(case, vehicle, "8", friction="stuck")
    assert set(rec) == RECORD_KEYS
    clean = run_case({**case, "faults": None}, vehicle, "8", friction="stuck")
    assert set(clean) == RECORD_KEYS | {"truth_faults", "named_faults"}
    assert clean["truth_faults"] == [] and clean["named_faults"] == []
    assert {k: clean[k] for k in RECORD_KEYS} == rec  # no fault: the same case


def test_a_reversed_gauge_beside_extra_damping_is_named_with_the_damping(vehicle):
    """One real fault+effect case through ``run_case``: the right tie-rod gauge reversed
    beside steering_dissipation (forward model with the friction stuck, 8 road runs): the
    polarity named on its channel and the damping found."""
    case = {"effect": "steering_dissipation", "magnitude": 1.0, "seed": 3, "angle_deg": 30.0,
            "faults": "polarity:tie_rod_force_right"}
    rec = run_case(case, vehicle, "8", friction="stuck")
    assert rec["truth_faults"] == [{"fault": "polarity", "channel": "tie_rod_force_right"}]
    assert {"fault": "polarity", "channel": "tie_rod_force_right"} in rec["named_faults"]
    assert rec["named"] == ["steering_dissipation"]
    out = fault_score([rec])
    assert out["fault_named_rate"] == out["fault_channel_rate"] == 1.0
    assert out["cause_beside_fault_rate"] == 1.0 and out["accuracy"] == 1.0


@pytest.mark.slow
def test_faults_beside_the_drivers_hands_are_found_by_the_second_look(vehicle):
    """Issue 28: the driver's hands move the SW, pinion, rack and right tie-rod channels and
    not the rest, so the run's other channels are no reference for a tie-rod fault beside
    them: in the first acceptance run of ``diagnose-check --faults --cases 24 --seed 1`` all
    four such cases were "unexplained" with no fault named (the reversed right gauge left
    0.93 of gap, the swap 1.2). The second look (fit/fault_beside.py: the channel judged
    against the best effect fitted without it) names the fault and the hands: two of those
    cases, the reversed right gauge and the swap, on the default 12 runs."""
    from concurrent.futures import ProcessPoolExecutor

    cases = [fault_case_list(24, 1)[k] for k in (10, 18)]
    assert [(c["effect"], c["faults"]) for c in cases] == [
        ("driver_hands", "polarity:tie_rod_force_right"), ("driver_hands", "swap")]
    with ProcessPoolExecutor(max_workers=2) as pool:
        recs = list(pool.map(check._worker, [(c, vehicle, "12", None, None) for c in cases]))
    for rec in recs:
        assert rec["named"] == ["driver_hands"], rec
        assert rec["named_faults"] == rec["truth_faults"], rec
    assert fault_score(recs)["cause_beside_fault_rate"] == 1.0


@pytest.mark.slow
def test_pairs_of_effects_are_both_named(vehicle):
    """Issue 28's pair acceptance, one case of each pair of ``PAIR_CASES`` (``diagnose-check
    --pairs --cases 4 --seed 1``, 12 both-rim road runs): both effects named in each. The
    driver's hands beside the second-order source rank last alone (held-out 1.44 of 1.48:
    the source hides them) and were never tried while forward selection took the six
    best-ranked only ("unexplained", gap 0.59 left); every ranked effect is tried now (gap
    0.019 left, hands 0.035 kg m^2 for 0.038)."""
    from nibble_drake.analysis.gap.checks.check import PAIR_RUNS

    out = diagnose_check(cases=4, seed=1, vehicle=vehicle, workers=2, runs_spec=PAIR_RUNS,
                         pairs=True)
    assert out["both_named_rate"] == 1.0, [(r["truth"], r["named"]) for r in out["cases"]]
    assert out["median_shrink_fraction"] >= 0.9
