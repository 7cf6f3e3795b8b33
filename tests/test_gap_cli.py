"""``nibble-drake synth-measured | diagnose | diagnose-check``: contract of options and keys."""

import json

import pytest

from nibble_drake.analysis.gap.checks.check import case_list, score
from nibble_drake.analysis.gap.io.runs import load_runs
from nibble_drake.analysis.gap.model.effects import EFFECTS
from nibble_drake.cli import main


def _json(capsys, argv):
    code = main(argv)
    out = capsys.readouterr().out
    assert code == 0
    return json.loads(out)


def test_synth_then_diagnose_json_contract(tmp_path, capsys):
    d = tmp_path / "runs"
    res = _json(capsys, ["synth-measured", "--effect", "strain_gauge_gain", "--magnitude",
                         "0.8", "--seed", "3", "--runs",
                         "road:55:28:0,road:63:28:0,road:71:28:0,road:79:28:0",
                         "--out", str(d), "--json"])
    assert res["count"] == 4
    truth = json.loads((d / "truth.json").read_text())
    assert truth["parameters"]["strain_gauge_gain"]["gain"] == pytest.approx(1.8)
    runs = load_runs(d)  # truth.json is not a run: skipped by the loader
    assert [r.name for r in runs] == ["run00", "run01", "run02", "run03"]
    (d / "truth.json").unlink()  # diagnose must not need it
    rep = tmp_path / "rep"
    out = _json(capsys, ["diagnose", str(d), "--effects", "strain_gauge_gain",
                         "steering_dissipation", "--json", "--out", str(rep)])
    for key in ("location", "gap_before", "ranking", "effects", "gap_after",
                "shrink_fraction"):
        assert key in out
    assert {"subsystem", "channels", "speeds_mph"} <= set(out["location"])
    assert "overall" in out["gap_before"] and "overall" in out["gap_after"]
    assert {"effect", "parameters", "heldout_gap_after", "shrink_fraction"} <= \
        set(out["ranking"][0])
    assert out["effects"] == ["strain_gauge_gain"]
    assert out["parameters"]["strain_gauge_gain"]["gain"] == pytest.approx(1.8, rel=0.05)
    assert (rep / "diagnosis.json").exists() and (rep / "gap_tie_rod_force_left.png").exists()


@pytest.mark.parametrize("argv, needle", [
    (["diagnose", "NOPE_DIR_XYZ"], "NOPE_DIR_XYZ"),
    (["synth-measured", "--effect", "gremlins", "--seed", "1", "--out", "OUT"], "--effect"),
    (["synth-measured", "--effect", "none", "--seed", "1", "--runs", "road:1:2", "--out",
      "OUT"], "--runs"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, argv, needle):
    argv = [a.replace("OUT", str(tmp_path / "o")) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]


def test_synth_runs_spec_both_wheels_right_and_modal(tmp_path, capsys):
    """--runs items with weights on both rims, the right rim only, and modal runs write
    the documented metadata (per-wheel weights, shaker) and both wheel angles / the
    shaker force; diagnose uses all of them."""
    d = tmp_path / "runs"
    spec = "road:58:L28@0+R28@180,road:66:R30@90,road:74:L20@45+R20@225,modal:12:100," \
        "modal:13.5:100,modal:15:100"
    _json(capsys, ["synth-measured", "--effect", "strain_gauge_gain", "--magnitude", "0.8",
                   "--seed", "4", "--runs", spec, "--out", str(d), "--json"])
    (d / "truth.json").unlink()
    runs = {r.name: r for r in load_runs(d)}
    meta = json.loads((d / "run00.json").read_text())
    assert meta["imbalance"] == [{"wheel": "left", "mass_g": 28.0, "angle_deg": 0.0},
                                 {"wheel": "right", "mass_g": 28.0, "angle_deg": 180.0}]
    assert {"wheel_angle_left", "wheel_angle_right", "tie_rod_force_right"} <= \
        set(runs["run00"].channels)
    assert [i.wheel for i in runs["run01"].imbalance] == ["right"]
    modal = json.loads((d / "run04.json").read_text())
    assert modal["test"] == "modal" and "speed_mph" not in modal
    assert modal["shaker"] == {"force_amplitude_N": 100.0, "frequency_hz": 13.5}
    assert "shaker_force" in runs["run04"].channels
    out = _json(capsys, ["diagnose", str(d), "--effects", "strain_gauge_gain",
                         "steering_dissipation", "--json"])
    assert sorted(out["runs"]) == sorted(runs)
    assert out["effects"] == ["strain_gauge_gain"]
    assert out["parameters"]["strain_gauge_gain"]["gain"] == pytest.approx(1.8, rel=0.05)
    assert out["location"]["modal_band_hz"][0] == pytest.approx(12.0, abs=0.1)


@pytest.mark.parametrize("spec, needle", [
    ("road:70:L28", "weights like"), ("road:70:L28@0+L20@10", "one weight per wheel"),
    ("modal:14", "modal:FREQ_HZ:FORCE_N"), ("modal:500:100", "1-100 Hz"),
    ("road:70:X28@0", "weights like"), ("road:abc:28:0", "expected a number"),
])
def test_runs_spec_errors_name_the_item(spec, needle):
    from nibble_drake.analysis.gap.io.specs import parse_runs
    from nibble_drake.errors import InputError

    with pytest.raises(InputError, match=needle):
        parse_runs(spec)


def test_runs_spec_round_trips():
    from nibble_drake.analysis.gap.io.specs import parse_runs

    spec = "road:75:28:10,shop:60:L28@0+R28@180,road:71:R40@200,modal:14:100"
    runs = parse_runs(spec)
    assert [r.spec() for r in runs] == ["road:75:L28@10", "shop:60:L28@0+R28@180",
                                        "road:71:R40@200", "modal:14:100"]
    assert parse_runs(",".join(r.spec() for r in runs)) == runs
    assert runs[1].rotated(90).weights == (("left", 28.0, 90.0), ("right", 28.0, 270.0))


def test_check_cases_cover_every_effect_and_controls():
    cases = case_list(48, seed=5)
    names = [c["effect"] for c in cases]
    for eff in EFFECTS:
        assert names.count(eff) >= 4
    assert names.count("none") >= 4
    assert sum(n in ("daq_delay", "excitation_error") for n in names) >= 4


def test_score_counts():
    recs = [
        {"truth": "none", "truth_subsystem": "none", "in_library": False, "named":
         ["unexplained"], "subsystem": "none", "shrink_fraction": 0.0},
        {"truth": "none", "truth_subsystem": "none", "in_library": False, "named":
         ["driver_hands"], "subsystem": "steering", "shrink_fraction": 0.4},
        {"truth": "daq_delay", "truth_subsystem": "sensor", "in_library": False, "named":
         ["unexplained"], "subsystem": "sensor", "shrink_fraction": 0.0},
        {"truth": "misalignment", "truth_subsystem": "steering", "in_library": True, "named":
         ["misalignment"], "subsystem": "steering", "shrink_fraction": 0.9},
    ]
    s = score(recs)
    assert s["accuracy"] == pytest.approx(0.75)
    assert s["false_alarm_rate"] == pytest.approx(0.5)
    assert s["unexplained_recall"] == pytest.approx(1.0)
    assert s["location_accuracy"] == pytest.approx(1.0)
    assert s["median_shrink_fraction"] == pytest.approx(0.9)
    assert s["confusion"]["none"] == {"unexplained": 1, "driver_hands": 1}
