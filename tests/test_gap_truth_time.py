"""``diagnose-check --truth time`` (issue 17): truths from the Drake time domain of the axle.

Regular tests: the case list holds only effects with a time-domain form; each such form
(a change of the Vehicle, analysis/gap/truth_time.py ``realise``) equals the forward
model's effect on the linear model (two independent paths: the changed vehicle through the
Drake build and linearisation vs the effect's hook on the nominal core); the CLI option.
Slow: the Acceptance case (extra hydraulic damping, Iwan friction) and the 12-case check.
"""

import math

import numpy as np
import pytest

from nibble_drake.analysis.gap.checks.synth import truth_values
from nibble_drake.analysis.gap.checks.truth_time import (
    REALISATION,
    TIME_CYCLE,
    TIME_EFFECTS,
    realise,
    time_case_list,
)
from nibble_drake.analysis.gap.io.runs import Imbalance, Run
from nibble_drake.analysis.gap.model.effects import EFFECTS
from nibble_drake.analysis.gap.model.forward import MODEL_OUTPUTS, ForwardModel, linearise_core
from nibble_drake.cli import main
from nibble_drake.errors import InputError
from nibble_drake.units import MPH_TO_MPS

SPEED = 68.0  # mph, near the nibble resonance


def _meta(speed=SPEED):
    return Run(name="m", test="road", sample_rate_hz=1000.0, time=np.arange(2.0), channels={},
               speed_mph=speed, imbalance=[Imbalance("left", 28.0, 0.0)])


def _rel(a, b):
    """Largest channel difference of two order-1 predictions, relative to each channel."""
    return max(abs(a[c][1] - b[c][1]) / abs(b[c][1]) for c in b)


def test_time_case_list_cycles_only_realisable_effects():
    cases = time_case_list(12, seed=4)
    names = [c["effect"] for c in cases]
    assert set(names) == set(TIME_CYCLE) and names.count("none") == 2
    assert set(TIME_EFFECTS) <= set(EFFECTS) and set(REALISATION) == set(TIME_CYCLE)
    assert all(0.7 <= c["magnitude"] <= 1.3 for c in cases)


def test_realise_changes_the_vehicle_and_refuses_effects_without_a_time_form(vehicle):
    for name in TIME_EFFECTS:
        v2, gain = realise(vehicle, name, truth_values(EFFECTS[name], 1.0))
        assert v2 != vehicle or gain != 1.0, name
    assert realise(vehicle, "none", {}) == (vehicle, 1.0)
    for name in set(EFFECTS) - set(TIME_EFFECTS):  # negative control
        with pytest.raises(InputError, match="no time-domain form"):
            realise(vehicle, name, truth_values(EFFECTS[name], 1.0))


@pytest.mark.parametrize("name", ["steering_dissipation", "driver_hands"])
def test_steering_realisation_equals_the_effect_on_the_linear_model(vehicle, name):
    """The changed vehicle, linearised (Drake build), vs ``Effect.linear`` on the nominal
    core: the FRF of every diagnosis channel at 10-16 Hz within 1 % of that channel's
    largest response, where the effect itself moves it by more than 10 % (negative
    control). ``steering_dissipation`` is realised as extra rack-housing (hydraulic)
    damping, the effect is a rack-to-ground damper: the same on every channel but the
    housing's acceleration (the damper's reaction on the housing; below the use threshold
    on road runs, docs/gap.md), which is left out."""
    eff = EFFECTS[name]
    vals = truth_values(eff, 1.0)
    speed = SPEED * MPH_TO_MPS
    core = linearise_core(vehicle, speed=speed, condition="road")
    mod = eff.linear(core, vals)
    ref = linearise_core(realise(vehicle, name, vals)[0], speed=speed, condition="road")
    rows = [core.output(out) for c, out in MODEL_OUTPUTS.items()
            if not (name == "steering_dissipation" and c == "rack_housing_acceleration")]
    freqs = (10.0, 12.0, 14.0, 16.0)
    H1 = np.array([mod.frf(f)[rows, :2] for f in freqs])
    H2 = np.array([ref.frf(f)[rows, :2] for f in freqs])
    H0 = np.array([core.frf(f)[rows, :2] for f in freqs])
    scale = np.abs(H2).max(axis=(0, 2))[None, :, None]
    assert (np.abs(H1 - H2) / scale).max() < 0.01
    assert (np.abs(H0 - H2) / scale).max() > 0.10


@pytest.mark.parametrize("name", ["tire_lateral_force", "sensor_filter", "strain_gauge_gain"])
def test_vehicle_and_sensor_realisations_equal_the_forward_effect(vehicle, name):
    """The forward model of the changed vehicle (its own linearisation / sensor layer;
    the gauge gain on the nominal prediction) vs the nominal forward model with the
    effect (grid-interpolated re-linearisation, moved filters, post-gain): equal order-1
    phasors, where the effect changes them (negative control). Stuck friction: the
    comparison is of the structure, not of the friction state."""
    eff = EFFECTS[name]
    vals = truth_values(eff, 1.0)
    v2, gain = realise(vehicle, name, vals)
    nominal = ForwardModel(vehicle, friction="stuck")
    with_effect = nominal.predict(_meta(), effects=[(eff, vals)])
    truth = ForwardModel(v2, friction="stuck").predict(_meta())
    for c in ("tie_rod_force_left", "tie_rod_force_right"):
        truth[c] = {k: gain * p for k, p in truth[c].items()}
    # the effect's grid node (2.5) is the truth's value: interpolation exact there
    assert _rel(with_effect, truth) < 1e-6
    assert _rel(nominal.predict(_meta()), truth) > 0.05


def test_gauge_gain_before_the_sensor_is_the_gain_after(vehicle):
    """The time truth scales the true tie-rod force before its sensor model; the forward
    effect scales the measured phasor: the same for the linear sensor."""
    from nibble_drake.systems.sensors import CHANNEL_SENSORS, apply_sensor

    t = np.arange(1500) / 1000.0
    y = 300.0 * np.sin(2 * math.pi * 11.0 * t) + 40.0 * np.cos(2 * math.pi * 22.0 * t)
    kind = CHANNEL_SENSORS["tie_rod_force_left"]
    a = apply_sensor(t, 1.9 * y, kind, vehicle.sensors)
    b = 1.9 * apply_sensor(t, y, kind, vehicle.sensors)
    assert np.max(np.abs(a - b)) < 1e-9 * np.max(np.abs(b))


@pytest.mark.parametrize("argv, needle", [
    (["--truth", "bogus"], "--truth"),
    (["--truth", "time", "--runs", "modal:14:66.7"], "--runs"),
    (["--truth", "time", "--runs", "road:60:L28@0,modal:14:66.7"], "--runs"),
    (["--truth", ""], "--truth"),
])
def test_truth_option_bad_values_and_conflicts_exit_2(capsys, argv, needle):
    code = main(["diagnose-check", "--cases", "1", "--seed", "1", *argv])
    assert code == 2
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and cap.out == ""


def test_truth_model_is_the_default_and_modal_runs_stay_allowed_there(vehicle):
    """``--truth model`` (default) keeps the forward-model check; the modal refusal is
    the time truth's only (negative control of the conflict)."""
    from nibble_drake.analysis.gap.checks.truth_time import check_time_runs
    from nibble_drake.analysis.gap.io.specs import parse_runs
    from nibble_drake.cli import build_parser

    args = build_parser().parse_args(["diagnose-check", "--cases", "1", "--seed", "1"])
    assert args.truth == "model"
    check_time_runs(parse_runs("road:60:L28@0,shop:40:R20@90"))
    with pytest.raises(InputError, match="--runs"):
        check_time_runs(parse_runs("modal:14:66.7"))


@pytest.mark.slow
def test_time_truth_with_extra_hydraulic_damping_is_named_and_shrinks(tmp_path, vehicle):
    """Acceptance (issue 17): 12 road runs from the Drake time domain of the axle with the
    Iwan friction and the hydraulic damping raised by 6000 N s/m; written, key deleted,
    reloaded, diagnosed with the friction refitted at every trial: steering_dissipation
    named alone at about its size, and the held-out gap left is the nominal's own floor
    (the same runs of the nominal vehicle: no effect named, their gap is the model-form
    error; docs/gap.md). Measured with the gaps net of the measurement noise (session 6):
    shrink 0.881, gap 0.158 -> 0.0188, rack damping 6092 N s/m, the nominal's floor
    0.0186 (raw rms, before: shrink 0.747, 0.1625 -> 0.0411, floor 0.0400, most of it the
    noise of the channels admitted at 10x their noise). Negative control: with the
    friction frozen at the nominal's state the dissipation alone does not reach that floor
    (held-out gap 0.0555, shrink 0.65; raw: 0.066, 0.59)."""
    from nibble_drake.analysis.gap.checks.synth import write_synth
    from nibble_drake.analysis.gap.checks.truth_time import time_truth_runs
    from nibble_drake.analysis.gap.fit.diagnose import diagnose
    from nibble_drake.analysis.gap.io.runs import load_runs

    out = {}
    for effect in ("steering_dissipation", "none"):
        case = {"effect": effect, "magnitude": 1.0, "seed": 11, "angle_deg": 0.0}
        runs, truth = time_truth_runs(case, vehicle, "12", record_s=1.5, workers=2)
        d = tmp_path / effect
        write_synth(runs, truth, d)
        (d / "truth.json").unlink()
        out[effect] = load_runs(d)
    refit = ForwardModel(vehicle, refit_friction=True)
    nominal = diagnose(out["none"], vehicle=vehicle, forward=refit, seed=11)
    assert nominal["effects"] == ["unexplained"]
    floor = nominal["gap_before"]["overall"]
    res = diagnose(out["steering_dissipation"], vehicle=vehicle, forward=refit, seed=11)
    assert res["effects"] == ["steering_dissipation"]
    c = res["parameters"]["steering_dissipation"]["rack_damping_Ns_per_m"]
    assert c == pytest.approx(6000.0, rel=0.10)
    before = res["gap_before"]["overall"]
    assert before > 3 * floor
    assert res["gap_after"]["overall"] <= 1.1 * floor
    assert res["shrink_fraction"] >= 0.75  # the line
    frozen = diagnose(out["steering_dissipation"], vehicle=vehicle, forward=ForwardModel(
        vehicle, refit_friction=False), effects=["steering_dissipation"], seed=11)
    assert frozen["gap_after"]["overall"] > 1.5 * floor


@pytest.mark.slow
def test_time_truth_check_accuracy():
    """Acceptance (issue 17): ``diagnose-check --truth time --cases 12``: accuracy >= 0.85,
    no false alarm (docs/gap.md has the measured scores and wall time)."""
    from nibble_drake.analysis.gap.checks.truth_time import diagnose_check_time
    from nibble_drake.vehicle import load_vehicle

    res = diagnose_check_time(cases=12, seed=1, vehicle=load_vehicle(), workers=2)
    assert res["accuracy"] >= 0.85
    assert res["false_alarm_rate"] == 0.0
    assert {r["truth"] for r in res["cases"]} == set(TIME_CYCLE)




@pytest.mark.slow
def test_time_truth_extra_damping_beside_both_gauges_x2_names_both(vehicle):
    """Acceptance (issue 28): the thesis's own hypothesis on runs from the Drake time domain
    (8 road runs, Iwan friction, hydraulic damping + 6000 N s/m and both tie-rod gauges
    reading x2): both named, the held-out shrink >= 0.75, the sizes near the truth's.
    Measured (seeds 11, 12, 13): both named, shrink 0.965 / 1.000 / 0.934, gain 1.999 /
    2.013 / 2.006, rack damping 6172 / 6159 / 6113 N s/m. Whether a second effect is
    looked for is now the bootstrap test of the gap left (fit/diagnose.py ``gap_left``),
    not the fixed floor of 0.08 that hid the damping under the gain's 0.079 in the issue's
    trial. The nominal truths' no-effect control is in the damping test above."""
    from nibble_drake.analysis.gap.checks.truth_time import diagnose_time_case, time_truth_runs

    case = {"effect": "steering_dissipation+strain_gauge_gain", "magnitude": 1.0, "seed": 11,
            "angle_deg": 0.0}
    runs, truth = time_truth_runs(case, vehicle, "8", workers=2)
    assert truth["effects"] == ["steering_dissipation", "strain_gauge_gain"]
    rec = diagnose_time_case(case, runs, vehicle, ForwardModel(vehicle, refit_friction=True))
    assert sorted(rec["named"]) == ["steering_dissipation", "strain_gauge_gain"]
    assert rec["shrink_fraction"] >= 0.75
    assert rec["parameters"]["strain_gauge_gain"]["gain"] == pytest.approx(2.0, rel=0.05)
    assert rec["parameters"]["steering_dissipation"]["rack_damping_Ns_per_m"] == \
        pytest.approx(6000.0, rel=0.10)


def test_a_time_truth_of_none_is_outside_the_library_and_joined_effects_are_both(vehicle):
    """The truth dict of a case (scored by ``check.score``): ``none`` is no library effect
    (a correct diagnosis says "unexplained"), one effect as before, ``a+b`` both realised
    (the gauge gain multiplied, the damping added) with each effect's values."""
    from nibble_drake.analysis.gap.checks import truth_time
    from nibble_drake.analysis.gap.checks.check import score

    def truth(effect):
        return truth_time._truth({"effect": effect, "magnitude": 1.0, "seed": 1,
                                  "angle_deg": 0.0}, vehicle)

    _, gain, none = truth("none")
    assert (none["in_library"], none["effects"], none["subsystem"], gain) == \
        (False, [], "none", 1.0)
    rec = {"truth": "none", "truth_subsystem": "none", "in_library": none["in_library"],
           "magnitude": 1.0, "named": ["unexplained"], "subsystem": "steering",
           "shrink_fraction": 0.0, "gap_before": 0.01, "gap_after": 0.01}
    assert score([rec])["accuracy"] == 1.0
    _, _, one = truth("steering_dissipation")
    assert one["in_library"] and one["effects"] == ["steering_dissipation"]
    assert one["parameters"] == {"steering_dissipation": {"rack_damping_Ns_per_m": 6000.0}}
    both_vehicle, gain, both = truth("steering_dissipation+strain_gauge_gain")
    assert both["effects"] == ["steering_dissipation", "strain_gauge_gain"] and gain == 2.0
    assert both_vehicle.steering.hydraulic_damping == pytest.approx(
        vehicle.steering.hydraulic_damping + 6000.0)
