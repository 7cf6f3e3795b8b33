"""The modal test as performed (issue 28): ``shaker.side``, the tie rod the shaker drives.

The thesis instrumented the left corner; a campaign that shook the left tie rod had no
way to say so, and its data showed a gap of ~29 (log) in ``tie_rod_force_left``, which the
right-side rig model predicts zero on the steering rig. The forward model now mirrors the
rig for ``shaker.side: left`` (model/shaker_side.py).
"""

import json

import numpy as np
import pytest

from nibble_drake.analysis.gap.checks.synth import synth_runs, write_synth
from nibble_drake.analysis.gap.fit.diagnose import diagnose
from nibble_drake.analysis.gap.io.runs import RunFileError, load_run, load_runs
from nibble_drake.analysis.gap.io.specs import parse_runs, spec_run
from nibble_drake.analysis.gap.model.forward import ForwardModel
from nibble_drake.errors import InputError

SPEC = ",".join(f"modal:{f:g}:66.7" for f in (11, 12, 13, 13.5, 14, 14.5, 15, 16, 17, 18))
"""Ten stepped-sine modal runs at 66.7 N (15 lbf) on the default (steering) rig."""


@pytest.fixture(scope="module")
def forward(vehicle):
    return ForwardModel(vehicle)


def test_side_key_read_written_and_checked(tmp_path, vehicle, forward):
    runs, truth = synth_runs(effect="none", seed=2, runs="modal:14:66.7:left,modal:15:66.7",
                             vehicle=vehicle, forward=forward, duration_s=1.0)
    write_synth(runs, truth, tmp_path)
    meta = json.loads((tmp_path / "run00.json").read_text())
    assert meta["shaker"]["side"] == "left"
    assert "side" not in json.loads((tmp_path / "run01.json").read_text())["shaker"]
    assert load_run(tmp_path / "run00.json").shaker.side == "left"
    assert load_run(tmp_path / "run01.json").shaker.side == "right"  # the default
    meta["shaker"]["side"] = "front"
    (tmp_path / "run00.json").write_text(json.dumps(meta))
    with pytest.raises(RunFileError, match=r"run00\.json: shaker\.side: expected .left. or "
                                           r".right."):
        load_run(tmp_path / "run00.json")


def test_runs_spec_takes_a_side():
    specs = parse_runs("modal:14:66.7:left,modal:15:66.7:vehicle_one_knuckle:left,"
                       "modal:13:50:right:axle")
    assert [(s.rig, s.side) for s in specs] == [(None, "left"), ("vehicle_one_knuckle", "left"),
                                                ("axle", "right")]
    assert specs[1].spec() == "modal:15:66.7:vehicle_one_knuckle:left"
    assert parse_runs(specs[1].spec()) == [specs[1]]
    for bad in ("modal:14:66.7:up", "modal:14:66.7:left:left", "modal:14:66.7:axle:left:x"):
        with pytest.raises(InputError, match="--runs"):
            parse_runs(bad)


def _predict(forward, item):
    return forward.predict(spec_run(parse_runs(item)[0]))


def test_left_shaker_is_the_mirrored_rig(forward):
    """The premise (the model is symmetric left to right: on the axle rig, whose knuckles
    are both on the rack, the two tie rods carry opposite forces to 1e-9), and the mirror:
    the steering channels unchanged, the shaker's own rod reading +F in tension on the left
    (-F on the right), the other rod minus the model's, the left corner's instruments zero
    when its knuckle is off the rack; the axle rig unchanged by the side."""
    axle = _predict(forward, "modal:14:66.7:axle")
    assert axle["tie_rod_force_left"][1] == pytest.approx(-axle["tie_rod_force_right"][1],
                                                          rel=1e-9)
    for rig in ("steering", "vehicle_one_knuckle"):
        right = _predict(forward, f"modal:14:66.7:{rig}")
        left = _predict(forward, f"modal:14:66.7:{rig}:left")
        for c in ("sw_angular_acceleration", "pinion_angular_rate", "rack_acceleration"):
            assert left[c][1] == pytest.approx(right[c][1], rel=1e-12), (rig, c)
        assert left["tie_rod_force_left"][1] == pytest.approx(-right["tie_rod_force_right"][1])
        assert left["tie_rod_force_right"][1] == pytest.approx(-right["tie_rod_force_left"][1])
        assert left["knuckle_yaw_rate"][1] == 0
        # the shaker's rod reads the shaker force (through its gauge's sensor model)
        assert abs(left["tie_rod_force_left"][1]) == pytest.approx(66.7, rel=0.01)
    one = _predict(forward, "modal:14:66.7:vehicle_one_knuckle:left")
    assert abs(one["tie_rod_force_right"][1]) > 10  # the right knuckle is on the rack
    assert _predict(forward, "modal:14:66.7:axle:left") == axle
    # a channel asked for alone is the same as in the full prediction
    alone = forward.predict(spec_run(parse_runs("modal:14:66.7:left")[0]),
                            channels=["tie_rod_force_left"])
    assert alone == {"tie_rod_force_left": _predict(forward, "modal:14:66.7:left")[
        "tie_rod_force_left"]}


def test_left_shaker_runs_have_no_gap_and_say_so_when_mislabelled(tmp_path, vehicle, forward):
    """Issue 28's acceptance: nominal modal runs with the shaker on the left tie rod, from
    runs synthesised with the shaker on the right and turned into a left-side test by
    hand (the isolated steering sees only the rack force: the left rod's gauge now reads
    the shaker force in tension, the right rod nothing): no significant gap when labelled
    ``side: left``; labelled as before (right, the default) the gap sits in
    ``tie_rod_force_left`` (the issue's symptom)."""
    runs, truth = synth_runs(effect="none", seed=4, runs=SPEC, vehicle=vehicle,
                             forward=forward, scatter=0.0)
    for r in runs:
        right = r.channels["tie_rod_force_right"]
        r.channels["tie_rod_force_left"], r.channels["tie_rod_force_right"] = \
            -right, r.channels["tie_rod_force_left"]
        r.shaker.side = "left"
    write_synth(runs, truth, tmp_path / "left")
    res = diagnose(load_runs(tmp_path / "left"), vehicle=vehicle, forward=forward,
                   effects=["driver_hands", "steering_dissipation"])
    assert res["significant_gap"] is False
    assert res["gap_before"]["overall"] < 0.05
    assert "tie_rod_force_left" in res["gap_before"]  # the shaker's rod is compared
    for r in runs:
        r.shaker.side = "right"
    write_synth(runs, truth, tmp_path / "unlabelled")
    res = diagnose(load_runs(tmp_path / "unlabelled"), vehicle=vehicle, forward=forward,
                   effects=["driver_hands", "steering_dissipation"])
    assert res["significant_gap"] is True
    worst = max((c for c in res["gap_before"] if c != "overall"),
                key=lambda c: res["gap_before"][c])
    assert worst in ("tie_rod_force_left", "tie_rod_force_right")
    assert np.isfinite(res["gap_before"]["overall"])
