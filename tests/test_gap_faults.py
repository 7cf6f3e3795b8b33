"""Measurement faults named, corrected, and a real cause still found beside them (issue 28).

Synthetic road runs (the forward model with the friction stuck, for speed; the
synthesis's scatter and noise) with one data mistake applied to the logged channels:
the fault is named with its channel and evidence, the diagnosis runs on the corrected
data, and a physical effect beside the fault is found as without it. On clean runs and
on a library effect alone no fault is named (the negative controls).
"""

import math

import numpy as np
import pytest

from nibble_drake.analysis.gap.checks.synth import synth_runs
from nibble_drake.analysis.gap.fit.diagnose import diagnose
from nibble_drake.analysis.gap.fit.faults import confusions
from nibble_drake.analysis.gap.model.forward import ForwardModel

RUNS = "8"
EFFECTS = ["steering_dissipation", "strain_gauge_gain", "sensor_filter"]
LBF = 4.4482216152605


@pytest.fixture(scope="module")
def stuck(vehicle):
    return ForwardModel(vehicle, friction="stuck")


def _diagnose(vehicle, stuck, effect, mutate=None, seed=3):
    runs, _ = synth_runs(effect=effect, seed=seed, runs=RUNS, vehicle=vehicle, forward=stuck)
    for r in runs:
        if mutate is not None:
            mutate(r)
    return diagnose(runs, vehicle=vehicle, forward=stuck, effects=EFFECTS, seed=seed)


def _reverse(channel):
    def mutate(run):
        run.channels[channel] = -run.channels[channel]
    return mutate


def _scale(channels, k):
    def mutate(run):
        for c in channels:
            run.channels[c] = run.channels[c] * k
    return mutate


def _swap(a, b):
    def mutate(run):
        run.channels[a], run.channels[b] = run.channels[b], run.channels[a]
    return mutate


def _faults(res):
    return [(f["fault"], f["channel"]) for f in res["measurement_faults"]]


def test_unit_confusions_are_the_documented_factors():
    got = dict(confusions("force"))
    assert got["lbf labelled N"] == pytest.approx(1 / LBF)
    assert got["N labelled lbf"] == pytest.approx(LBF)
    assert dict(confusions("angular_acceleration"))["deg/s^2 labelled rad/s^2"] == \
        pytest.approx(180 / math.pi)
    assert dict(confusions("acceleration"))["g labelled m/s^2"] == pytest.approx(1 / 9.80665)
    for dim in ("force", "angular_acceleration", "angular_rate", "acceleration"):
        assert all(abs(math.log(r)) > math.log(4) for _, r in confusions(dim))


@pytest.mark.parametrize("effect", ["none", "steering_dissipation"])
def test_clean_runs_name_no_fault(vehicle, stuck, effect):
    res = _diagnose(vehicle, stuck, effect)
    assert res["measurement_faults"] == []
    assert res["effects"] == (["unexplained"] if effect == "none" else [effect])


def test_a_reversed_gauge_is_named_corrected_and_hides_no_real_cause(vehicle, stuck):
    clean = _diagnose(vehicle, stuck, "steering_dissipation")
    res = _diagnose(vehicle, stuck, "steering_dissipation", _reverse("tie_rod_force_right"))
    assert _faults(res) == [("polarity", "tie_rod_force_right")]
    fault = res["measurement_faults"][0]
    assert abs(fault["phase_off_deg"] - 180) < 20 and len(fault["runs"]) == int(RUNS)
    assert fault["gap_before"] > 2.5 and fault["gap_after"] < 0.5
    assert res["effects"] == ["steering_dissipation"]  # the damping, found beside it
    assert res["location"]["subsystem"] == "steering"
    got = res["parameters"]["steering_dissipation"]["rack_damping_Ns_per_m"]
    want = clean["parameters"]["steering_dissipation"]["rack_damping_Ns_per_m"]
    assert got == pytest.approx(want, rel=1e-6)  # the corrected data are the clean data
    assert res["gap_after"]["overall"] == pytest.approx(clean["gap_after"]["overall"], abs=1e-6)
    assert any("tie_rod_force_right looks reversed" in w and "corrected" in w
               for w in res["warnings"])


def test_tie_rods_in_lbf_labelled_n_are_named_with_the_factor(vehicle, stuck):
    res = _diagnose(vehicle, stuck, "none", _scale(["tie_rod_force_left",
                                                    "tie_rod_force_right"], 1 / LBF))
    assert sorted(_faults(res)) == [("unit", "tie_rod_force_left"),
                                    ("unit", "tie_rod_force_right")]
    for f in res["measurement_faults"]:
        assert f["confusion"] == "lbf labelled N" and f["factor"] == pytest.approx(LBF)
    assert res["effects"] == ["unexplained"] and not res["significant_gap"]


def test_sw_acceleration_in_deg_read_as_rad_beside_a_gauge_gain(vehicle, stuck):
    res = _diagnose(vehicle, stuck, "strain_gauge_gain",
                    _scale(["sw_angular_acceleration"], 180 / np.pi))
    assert _faults(res) == [("unit", "sw_angular_acceleration")]
    assert res["measurement_faults"][0]["confusion"] == "deg/s^2 labelled rad/s^2"
    assert res["effects"] == ["strain_gauge_gain"]
    assert res["parameters"]["strain_gauge_gain"]["gain"] == pytest.approx(2.0, rel=0.1)


def test_swapped_tie_rod_channels_are_named_and_exchanged(vehicle, stuck):
    res = _diagnose(vehicle, stuck, "steering_dissipation",
                    _swap("tie_rod_force_left", "tie_rod_force_right"))
    assert _faults(res) == [("swap", "tie_rod_force_left+tie_rod_force_right")]
    assert res["measurement_faults"][0]["channels"] == ["tie_rod_force_left",
                                                        "tie_rod_force_right"]
    assert res["effects"] == ["steering_dissipation"]


def test_a_daq_delay_is_named_where_no_effect_explains_it(vehicle, stuck):
    """The outside-the-library DAQ delay (10 ms) stays "unexplained" as an effect, and is
    now named as a measurement fault; a library sensor filter is not called a delay."""
    res = _diagnose(vehicle, stuck, "daq_delay")
    assert res["effects"] == ["unexplained"]
    (fault,) = res["measurement_faults"]
    assert fault["fault"] == "delay" and fault["delay_s"] == pytest.approx(0.010, rel=0.1)
    assert "not corrected" in " ".join(res["warnings"])
    filt = _diagnose(vehicle, stuck, "sensor_filter")
    assert filt["effects"] == ["sensor_filter"] and filt["measurement_faults"] == []


def test_the_verdict_says_what_looks_wrong_and_what_was_done(vehicle, stuck, tmp_path):
    from nibble_drake.analysis.gap.report.verdict import verdict_lines
    from nibble_drake.commands.gap import diagnose_text

    res = _diagnose(vehicle, stuck, "steering_dissipation", _reverse("tie_rod_force_right"))
    first = verdict_lines(res)[0]
    assert first.startswith("tie_rod_force_right looks reversed (")
    assert "deg off the model on 8 of 8 runs" in first
    assert first.endswith("corrected (sign reversed); the diagnosis below is on the "
                          "corrected data")
    text = diagnose_text(res)
    assert text[0] == first and text[1].startswith("where:")


def _apply(fault, seed=3):
    """A mutate-all function applying a synthesis fault (checks/faults.py) to the runs."""
    from nibble_drake.analysis.gap.checks.faults import apply_faults

    def diagnose_with(vehicle, stuck, effect):
        runs, _ = synth_runs(effect=effect, seed=seed, runs=RUNS, vehicle=vehicle,
                             forward=stuck)
        runs, records = apply_faults(runs, fault, np.random.default_rng(seed))
        return diagnose(runs, vehicle=vehicle, forward=stuck, effects=EFFECTS,
                        seed=seed), records[0]
    return diagnose_with


@pytest.mark.parametrize("fault", ["dropout:sw_angular_acceleration",
                                   "clipping:sw_angular_acceleration"])
def test_dropouts_and_clipping_are_set_aside_and_hide_no_real_cause(vehicle, stuck, fault):
    """Issue 28: a stretch of zeros in the SW accelerometer on two runs, or the accelerometer
    clipped at 0.6 x its peak on the faster half of the runs, beside the extra damping:
    before, "unexplained" (the biased SW phasors of those runs); now the data checks' finding
    is a measurement fault, the channel is set aside on exactly those runs, and the damping is
    found at the size found on the clean runs (within 1 %) with the clean runs' gap left.
    Measured (seed 3): clean 6138.5 N s/m, gap after 0; set aside 6138.4 / 6136.3, gap 0;
    not set aside (the negative control) 6105 / 6642 N s/m, gap 0.014 / 0.055."""
    clean = _diagnose(vehicle, stuck, "steering_dissipation")
    res, truth = _apply(fault)(vehicle, stuck, "steering_dissipation")
    kind = fault.split(":")[0]
    (named,) = [f for f in res["measurement_faults"] if f["fault"] == kind]
    assert named["channel"] == "sw_angular_acceleration"
    assert sorted(named["runs"]) == sorted(truth["runs"])
    assert named["correction"].startswith("set aside on")
    assert res["effects"] == ["steering_dissipation"]
    got = res["parameters"]["steering_dissipation"]["rack_damping_Ns_per_m"]
    want = clean["parameters"]["steering_dissipation"]["rack_damping_Ns_per_m"]
    assert got == pytest.approx(want, rel=0.01)
    assert res["gap_after"]["overall"] <= clean["gap_after"]["overall"] + 0.005
    assert any("sw_angular_acceleration " + ("drops out" if kind == "dropout" else "clips")
               in w and "does not use it there" in w for w in res["warnings"])
