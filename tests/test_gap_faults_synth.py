"""Measurement faults in the synthesis (issue 28): ``checks/faults.py``, ``synth_runs(faults=)``
and ``synth-measured --fault``. Each fault against the same synthesis without it."""

import json
import math

import numpy as np
import pytest

from nibble_drake.analysis.gap.checks.faults import apply_faults, parse_faults
from nibble_drake.analysis.gap.checks.synth import synth_runs, write_synth
from nibble_drake.analysis.gap.io.runs import load_runs
from nibble_drake.analysis.gap.model.forward import ForwardModel
from nibble_drake.analysis.signals import order_amplitudes
from nibble_drake.cli import main
from nibble_drake.errors import InputError

TRUTH_KEYS = {"effect", "effects", "parameters", "magnitude", "seed", "subsystem",
              "subsystems", "in_library", "parameter_truth", "scatter"}
"""The truth's keys before the faults (unchanged by them)."""


@pytest.fixture(scope="module")
def forward(vehicle):
    return ForwardModel(vehicle, friction="stuck")


@pytest.fixture(scope="module")
def base(vehicle, forward):
    return synth_runs(effect="none", seed=3, runs="6", vehicle=vehicle, forward=forward)


def _faulty(vehicle, forward, faults):
    return synth_runs(effect="none", seed=3, runs="6", vehicle=vehicle, forward=forward,
                      faults=faults)


def _same_but(base_runs, runs, changed):
    """Every channel but ``changed`` identical to the run without the fault, time too."""
    for b, r in zip(base_runs, runs, strict=True):
        assert np.array_equal(b.time, r.time) and b.units == r.units
        assert set(b.channels) == set(r.channels)
        for c in b.channels:
            if c not in changed:
                assert np.array_equal(b.channels[c], r.channels[c]), (r.name, c)


def test_no_fault_truth_and_runs_as_before(vehicle, forward, base, tmp_path):
    runs, truth = base
    assert set(truth) == TRUTH_KEYS | {"faults"} and truth["faults"] == []
    again, truth2 = _faulty(vehicle, forward, None)
    assert truth2 == truth
    _same_but(runs, again, ())
    # the data-set id of a run set without faults is the one before the key existed
    write_synth(runs, truth, tmp_path / "with")
    write_synth(runs, {k: v for k, v in truth.items() if k != "faults"}, tmp_path / "without")
    ids = [json.loads((tmp_path / d / "truth.json").read_text())["data_set"]
           for d in ("with", "without")]
    assert ids[0] == ids[1]


def test_polarity_negates_the_channel_only(vehicle, forward, base):
    runs, truth = _faulty(vehicle, forward, "polarity")
    for b, r in zip(base[0], runs, strict=True):
        assert np.array_equal(r.channels["tie_rod_force_right"],
                              -b.channels["tie_rod_force_right"])
    _same_but(base[0], runs, {"tie_rod_force_right"})
    assert truth["faults"] == [{"fault": "polarity", "channel": "tie_rod_force_right",
                                "runs": [r.name for r in runs]}]
    assert {k: truth[k] for k in TRUTH_KEYS} == {k: base[1][k] for k in TRUTH_KEYS}


def test_unit_confusions_scale_by_their_factor(vehicle, forward, base, tmp_path):
    runs, truth = _faulty(vehicle, forward, "unit")  # both tie-rod forces in lbf labelled N
    forces = ("tie_rod_force_left", "tie_rod_force_right")
    for b, r in zip(base[0], runs, strict=True):
        for c in forces:
            assert np.array_equal(r.channels[c], b.channels[c] * (1 / 4.4482216152605))
    _same_but(base[0], runs, set(forces))
    (rec,) = truth["faults"]
    assert rec["confusion"] == "lbf/N" and rec["channels"] == list(forces)
    assert rec["factor"] == 1 / 4.4482216152605
    # the file says N (the declared units unchanged): read back, the lbf numbers as N
    write_synth(runs, truth, tmp_path)
    back = load_runs(tmp_path)
    assert back[0].units["tie_rod_force_left"] == base[0][0].units["tie_rod_force_left"]
    assert np.allclose(back[0].channels["tie_rod_force_left"],
                       base[0][0].channels["tie_rod_force_left"] / 4.4482216152605,
                       rtol=1e-12, atol=1e-12)
    runs, truth = _faulty(vehicle, forward,
                          "unit:sw_angular_acceleration,unit:rack_acceleration=mm/m")
    assert [f["confusion"] for f in truth["faults"]] == ["deg/rad", "mm/m"]
    for b, r in zip(base[0], runs, strict=True):
        assert np.array_equal(r.channels["sw_angular_acceleration"],
                              b.channels["sw_angular_acceleration"] * (1 / (math.pi / 180)))
        assert np.array_equal(r.channels["rack_acceleration"],
                              b.channels["rack_acceleration"] * 1e3)
    _same_but(base[0], runs, {"sw_angular_acceleration", "rack_acceleration"})


def test_swap_exchanges_the_two_arrays(vehicle, forward, base):
    runs, truth = _faulty(vehicle, forward, "swap")
    for b, r in zip(base[0], runs, strict=True):
        assert np.array_equal(r.channels["tie_rod_force_left"], b.channels["tie_rod_force_right"])
        assert np.array_equal(r.channels["tie_rod_force_right"], b.channels["tie_rod_force_left"])
    _same_but(base[0], runs, {"tie_rod_force_left", "tie_rod_force_right"})
    assert truth["faults"][0]["channels"] == ["tie_rod_force_left", "tie_rod_force_right"]
    runs, _ = _faulty(vehicle, forward, "swap:uca_acceleration_x+lca_acceleration_y")
    assert np.array_equal(runs[2].channels["uca_acceleration_x"],
                          base[0][2].channels["lca_acceleration_y"])


def _phase1(run, channel):
    fit = order_amplitudes(run.time, run.channels[channel], orders=(1,), settle_s=0.1,
                           wheel_angle=run.channels["wheel_angle_left"])
    return fit[1].phase_rad, fit.wheel_hz


# channels whose order 1 stands well above the noise (where the noise dominates, the fit
# window's edges move the phase by more than the tolerance)
@pytest.mark.parametrize("spec, delays", [
    ("delay:0.008", {"sw_angular_acceleration": 0.008, "tie_rod_force_left": 0.008}),
    ("delay:sw_angular_rate=0.0125", {"sw_angular_rate": 0.0125}),
])
def test_delay_shifts_the_order1_phase(vehicle, forward, base, spec, delays):
    runs, truth = _faulty(vehicle, forward, spec)
    (rec,) = truth["faults"]
    assert rec["delay_s"] == max(delays.values())
    if "channel" not in rec:  # every channel but the phase references
        _same_but(base[0], runs, set(base[0][0].channels) - {"wheel_angle_left",
                                                            "wheel_angle_right"})
    else:
        _same_but(base[0], runs, set(delays))
    for b, r in zip(base[0], runs, strict=True):
        for c, tau in delays.items():
            (p0, f), (p1, _) = _phase1(b, c), _phase1(r, c)
            lag = (p0 - p1) % (2 * math.pi)
            assert abs(lag - 2 * math.pi * f * tau) < 1e-3, (r.name, c, lag)


def test_dropout_zeros_a_span_on_two_runs(vehicle, forward, base):
    runs, truth = _faulty(vehicle, forward, "dropout")
    (rec,) = truth["faults"]
    c = "tie_rod_force_left"
    assert rec["channel"] == c and rec["span_s"] == 0.3 and len(rec["runs"]) == 2
    _same_but(base[0], runs, {c})
    for b, r in zip(base[0], runs, strict=True):
        if r.name not in rec["runs"]:
            assert np.array_equal(r.channels[c], b.channels[c])
            continue
        t0 = rec["start_s"][r.name]
        inside = (r.time >= t0 - 1e-9) & (r.time < t0 + 0.3 - 1e-9)
        assert inside.sum() == 300 and np.all(r.channels[c][inside] == 0.0)
        assert np.array_equal(r.channels[c][~inside], b.channels[c][~inside])
    assert _faulty(vehicle, forward, "dropout")[1]["faults"] == truth["faults"]  # seeded


def test_clipping_on_the_faster_runs(vehicle, forward, base):
    runs, truth = _faulty(vehicle, forward, "clipping")
    (rec,) = truth["faults"]
    c = "sw_angular_acceleration"
    median = np.median([r.speed_mph for r in base[0]])
    faster = [r.name for r in base[0] if r.speed_mph >= median]
    assert rec["runs"] == faster and 0 < len(faster) < len(runs)
    _same_but(base[0], runs, {c})
    for b, r in zip(base[0], runs, strict=True):
        if r.name in faster:
            level = rec["levels"][r.name]
            assert level == pytest.approx(0.6 * np.max(np.abs(b.channels[c])), rel=1e-12)
            assert np.max(r.channels[c]) == level and np.min(r.channels[c]) == -level
            keep = np.abs(b.channels[c]) <= level
            assert np.array_equal(r.channels[c][keep], b.channels[c][keep])
        else:
            assert np.array_equal(r.channels[c], b.channels[c])


def test_truth_json_records_the_faults(vehicle, forward, tmp_path):
    runs, truth = _faulty(vehicle, forward, "polarity,delay:0.008,dropout")
    write_synth(runs, truth, tmp_path)
    key = json.loads((tmp_path / "truth.json").read_text())
    assert [f["fault"] for f in key["faults"]] == ["polarity", "delay", "dropout"]
    assert key["faults"] == json.loads(json.dumps(truth["faults"]))


def test_apply_faults_leaves_its_input_alone(base):
    runs = base[0]
    before = runs[0].channels["tie_rod_force_right"].copy()
    out, records = apply_faults(runs, "polarity,clipping:tie_rod_force_right",
                                np.random.default_rng(0))
    assert np.array_equal(runs[0].channels["tie_rod_force_right"], before)
    assert out[0] is not runs[0] and len(records) == 2


@pytest.mark.parametrize("spec, needle", [
    ("bogus", "'bogus'"),
    ("", "KIND[:ARG]"),
    ("polarity:", "'polarity:'"),
    ("polarity:tie_rod_force_rigth", "did you mean 'tie_rod_force_right'"),
    ("unit:tie_rod_force_left=deg/rad", "force"),
    ("unit:tie_rod_force_left=furlong", "lbf/N"),
    ("swap:tie_rod_force_left", "CHANNEL_A+CHANNEL_B"),
    ("swap:tie_rod_force_left+rack_acceleration", "one kind"),
    ("delay:-1", "SECONDS > 0"),
    ("delay:nan", "SECONDS > 0"),
    ("delay:sw_angular_rate=abc", "SECONDS > 0"),
    ("delay:soon", "delay:SECONDS or delay:CHANNEL"),
    ("polarity,clipping:nope", "'clipping:nope'"),
])
def test_bad_fault_spec_names_the_option_and_item(spec, needle):
    with pytest.raises(InputError) as e:
        parse_faults(spec)
    assert str(e.value).startswith("--fault: ") and needle in str(e.value)


def test_fault_on_a_channel_no_run_logs(vehicle, forward):
    with pytest.raises(InputError, match="--fault: polarity:wheel_angle_left: no run logs"):
        synth_runs(effect="none", seed=1, runs="modal:14:66.7,modal:15:66.7",
                   vehicle=vehicle, forward=forward, faults="polarity:wheel_angle_left")


def test_cli_synth_measured_with_a_fault(tmp_path, capsys):
    d = tmp_path / "runs"
    code = main(["synth-measured", "--effect", "none", "--seed", "1", "--runs", "4",
                 "--fault", "polarity", "--out", str(d), "--json"])
    res = json.loads(capsys.readouterr().out)
    assert code == 0 and res["count"] == 4
    key = json.loads((d / "truth.json").read_text())
    assert key["faults"] == [{"fault": "polarity", "channel": "tie_rod_force_right",
                              "runs": ["run00", "run01", "run02", "run03"]}]
    assert len(load_runs(d)) == 4


def test_cli_fault_joins_an_effect(tmp_path, capsys):
    d = tmp_path / "runs"
    assert main(["synth-measured", "--effect", "steering_dissipation", "--seed", "2",
                 "--runs", "2", "--fault", "polarity:tie_rod_force_right,delay:0.008",
                 "--out", str(d), "--json"]) == 0
    key = json.loads((d / "truth.json").read_text())
    assert key["effects"] == ["steering_dissipation"]
    assert [f["fault"] for f in key["faults"]] == ["polarity", "delay"]


@pytest.mark.parametrize("value, needle", [("bogus", "'bogus'"), ("delay:-1", "'delay:-1'"),
                                           ("", "KIND[:ARG]")])
def test_cli_bad_fault_exits_2_with_one_line(tmp_path, capsys, value, needle):
    code = main(["synth-measured", "--effect", "none", "--seed", "1", "--fault", value,
                 "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "argument --fault: expected" in err[0] and needle in err[0]  # the option's check
    assert not (tmp_path / "o").exists()
