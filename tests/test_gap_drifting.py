"""Measured runs with drift (issue 29): two wheels rolling at their own rates, read and
diagnosed wheel by wheel.

A run whose wheel angles drift apart (one tire deflated: its effective rolling radius is
smaller) has no fixed offset between the two wheels' marks; its channels beat. The
features decompose each channel into the two wheels' orders (two-reference tracking) and
the forward model predicts each wheel's response alone at its own wheel frequency.
"""

import dataclasses as dc
import json
import math

import numpy as np
import pytest

from nibble_drake.analysis.gap.checks.synth import drifting_duration, synth_runs
from nibble_drake.analysis.gap.fit.diagnose import diagnose
from nibble_drake.analysis.gap.fit.features import (
    DRIFT_SPLIT_RAD,
    angle_drift,
    features_of,
    run_features,
)
from nibble_drake.analysis.gap.fit.two_reference import two_reference_fit
from nibble_drake.analysis.gap.io.runs import RunFileError, load_run, write_run
from nibble_drake.analysis.gap.io.specs import parse_runs, spec_run
from nibble_drake.analysis.gap.model.forward import ForwardModel, PhaseReference
from nibble_drake.cli import main
from nibble_drake.errors import InputError
from nibble_drake.systems.sensors import CHANNEL_SENSORS
from nibble_drake.systems.tire import pressure as tire_pressure
from nibble_drake.units import MPH_TO_MPS, kpa_to_pa

P0_KPA = 241.3165  # the reference pressure, 35 psi
LOW = 0.7 * P0_KPA  # the deflated right tire of the acceptance runs (70 %)
SW = "sw_angular_acceleration"


def _drift_spec(speeds=(62, 70, 78), angles=(0, 180, 90), right_kpa=LOW):
    return ",".join(f"road:{s}:L28@0+R28@{a}:kpa={P0_KPA:g}/{right_kpa:g}"
                    for s, a in zip(speeds, angles, strict=True))


# ------------------------------------------------------------------ two-reference fit
def test_two_reference_fit_separates_two_wheels_over_a_beat_and_says_when_it_cannot():
    """Two order-1 lines at 13.00 and 13.08 Hz (beat 0.08 Hz) on one channel: over 13 s
    (a beat) each is found to 1e-3 of its amplitude and 1 mrad of its phase; over 2 s (a
    sixth of a beat) the references are coherent (|mean e^{i dtheta}| > 0.9) and the
    standard errors are several times those of the long record's, per second of data."""
    rng = np.random.default_rng(1)
    fs, fl, fr = 1000.0, 13.0, 13.08
    a_l, a_r = 3.0 * np.exp(0.4j), 2.0 * np.exp(-1.1j)

    def fit(duration):
        t = np.arange(int(duration * fs)) / fs
        th_l, th_r = 2 * np.pi * fl * t, 2 * np.pi * fr * t + 0.7
        y = np.real(a_l * np.exp(1j * th_l) + a_r * np.exp(1j * th_r)) + \
            rng.normal(0.0, 0.05, t.size)
        return two_reference_fit(t, y, th_l, th_r, orders=(1, 2)), t.size

    long, n_long = fit(13.0)
    assert long.coherence < 0.05
    assert abs(long.left[1] / a_l - 1) < 1e-3 and abs(long.right[1] / a_r - 1) < 1e-3
    assert long.wheel_hz["left"] == pytest.approx(fl, rel=1e-9)
    assert long.wheel_hz["right"] == pytest.approx(fr, rel=1e-9)
    assert long.left_se[1] == pytest.approx(0.05 * math.sqrt(2 / n_long), rel=0.1)
    short, n_short = fit(2.0)
    assert short.coherence > 0.9
    inflation = short.left_se[1] / (long.left_se[1] * math.sqrt(n_long / n_short))
    assert inflation > 3.0


# ------------------------------------------------------------------ grammar, metadata
def test_runs_spec_takes_a_pressure_per_side_in_kpa():
    one, two = parse_runs("road:75:L28@0+R28@0:kpa=241.3/168.9,shop:60:28:0:KPA=200/210")
    assert one.pressure == (kpa_to_pa(241.3), kpa_to_pa(168.9))
    assert two.pressure == (2e5, 2.1e5) and two.weights == (("left", 28.0, 0.0),)
    assert one.spec() == "road:75:L28@0+R28@0:kpa=241.3/168.9"
    assert parse_runs(one.spec()) == [one]
    assert spec_run(one).tire_pressure == {"left": kpa_to_pa(241.3),
                                           "right": kpa_to_pa(168.9)}
    assert parse_runs("road:75:28:0")[0].pressure is None
    for bad, needle in (("road:75:28:0:kpa=241", "kpa=LEFT/RIGHT"),
                        ("road:75:28:0:kpa=241/abc", "'abc'"),
                        ("road:75:28:0:kpa=20/241", "50-1500 kPa")):
        with pytest.raises(InputError, match=needle):
            parse_runs(bad)


def test_synth_measured_refuses_a_pressure_the_vehicle_law_refuses(tmp_path, capsys):
    """60 kPa is a valid number but below 0.3 x the reference (72 kPa): exit 2, one line
    naming --runs and the item."""
    item = "road:70:L28@0+R28@0:kpa=241.3/60"
    code = main(["synth-measured", "--effect", "none", "--seed", "1", "--runs",
                 f"road:60:28:0,{item}", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "--runs" in err[0] and item in err[0] and "0.3-2 x the reference" in err[0]
    assert not (tmp_path / "o").exists()


def _tiny_run(**kw):
    from nibble_drake.analysis.gap.io.runs import Imbalance, Run

    t = np.arange(200) / 100.0
    return Run(name="r", test=kw.pop("test", "road"), sample_rate_hz=100.0, time=t,
               channels={SW: np.sin(2 * np.pi * 12 * t)}, speed_mph=60.0,
               imbalance=[Imbalance("left", 28.0, 0.0)], **kw)


def test_tire_pressure_metadata_round_trip_and_errors(tmp_path):
    run = _tiny_run(tire_pressure={"left": kpa_to_pa(241.3), "right": kpa_to_pa(170.0)})
    js = write_run(run, tmp_path / "r")
    meta = json.loads(js.read_text())
    assert meta["tire_pressure_kpa"] == {"left": 241.3, "right": 170.0}
    back = load_run(js)
    assert back.tire_pressure == {"left": pytest.approx(241300.0),
                                  "right": pytest.approx(170000.0)}
    assert not back.warnings  # a known key, not an "ignored unknown metadata key"
    assert load_run(write_run(_tiny_run(), tmp_path / "plain")).tire_pressure is None
    for value, needle in (({"left": 241.3}, "tire_pressure_kpa: missing key 'right'"),
                          ({"left": 241.3, "right": -1}, "tire_pressure_kpa.right: expected "
                                                         "a value > 0"),
                          ({"left": 2413, "right": 240}, "tire_pressure_kpa.left: expected "
                                                         "50-1500 kPa"),
                          ({"left": 240, "right": 240, "rear": 1}, "unknown key 'rear'"),
                          (240, "tire_pressure_kpa: expected a JSON object")):
        meta2 = dict(meta, tire_pressure_kpa=value)
        js.write_text(json.dumps(meta2))
        with pytest.raises(RunFileError, match="r.json: tire_pressure_kpa") as e:
            load_run(js)
        assert needle in str(e.value)


# ------------------------------------------------------------------ forward model
def test_forward_model_takes_the_run_pressures_and_predicts_a_wheel_alone(vehicle):
    """At the reference pressures the prediction is the nominal's exactly; a right tire at
    70 % predicts, for the right wheel's weight alone at its own wheel frequency, the SW
    acceleration of the drifting axle's fast path (drifting_axle_envelope's ``alone``,
    harmonic balance of that wheel alone) through the SW sensor model, to 1e-6."""
    from nibble_drake.analysis.linear.vehicle.drifting import drifting_axle_envelope

    fm = ForwardModel(vehicle)
    plain = spec_run(parse_runs("road:70:L28@0+R28@90")[0])
    same = spec_run(parse_runs(f"road:70:L28@0+R28@90:kpa={P0_KPA}/{P0_KPA}")[0])
    ref = PhaseReference(frequency_hz=12.5, side="left", offset_rad=0.3)
    a, b = fm.predict(plain, reference=ref), fm.predict(same, reference=ref)
    assert all(a[c][k] == b[c][k] for c in a for k in (1, 2))
    low = spec_run(parse_runs(f"road:70:L28@0+R28@90:kpa={P0_KPA}/{LOW}")[0])
    v_low = fm.run_vehicle(low)
    assert v_low.tire.inflation_pressure.right == pytest.approx(kpa_to_pa(LOW))
    speed = 70 * MPH_TO_MPS
    env = drifting_axle_envelope(v_low, speed=speed, left_g=28.0, right_g=28.0,
                                 right_angle_rad=math.radians(90), phases=8)
    for side in ("left", "right"):
        f = tire_pressure.wheel_hz(v_low, side, speed)
        alone = PhaseReference(frequency_hz=f, side=side, offset_rad=0.0, alone=True)
        p = fm.predict(low, reference=alone, channels=[SW])[SW][1]
        h = fm.sensor_response(CHANNEL_SENSORS[SW], fm.sensors, f)
        assert abs(p / h / env.alone[side] - 1) < 1e-6, side
    assert env.wheel_hz["right"] > env.wheel_hz["left"]  # the deflated tire turns faster


# ------------------------------------------------------------------ synthetic runs
def test_a_drifting_synthetic_run_diverges_at_the_beat_and_is_read_wheel_by_wheel(vehicle):
    """Right tire at 70 % at 70 mph: the logged angles diverge at 2 pi x the beat of the
    pressure law (to 1 %, speed wander included), the record covers a beat after the 0.5 s
    settling, the metadata carries the pressures; the diagnosis reads it as two features,
    each wheel at its own frequency, whose order-1 phasors are the forward model's alone
    predictions within 3 % (no build scatter; each channel keeps its 1 % gain scatter). A
    run without drift is read as before, as one."""
    spec = f"road:70:L28@0+R28@90:kpa={P0_KPA}/{LOW},road:70:L28@0+R28@90"
    (run, plain), _ = synth_runs(effect="none", seed=4, runs=spec, vehicle=vehicle,
                                 scatter=0.0)
    fm = ForwardModel(vehicle)
    v_low = fm.run_vehicle(run)
    beat = tire_pressure.beat_hz(v_low, 70 * MPH_TO_MPS)
    assert run.tire_pressure["right"] == pytest.approx(kpa_to_pa(LOW))
    d = run.channels["wheel_angle_right"] - run.channels["wheel_angle_left"]
    rate = np.polyfit(run.time, d, 1)[0]
    assert rate == pytest.approx(2 * np.pi * beat, rel=0.01)  # the true speed within 0.4 mph
    true_beat = rate / (2 * np.pi)
    assert run.duration_s >= 0.5 + 1 / true_beat - 0.01  # a beat after the settling
    assert run.duration_s == pytest.approx(drifting_duration(3.0, true_beat), abs=0.51)
    assert angle_drift(run) > DRIFT_SPLIT_RAD
    feats = features_of(run, vehicle)
    assert [f.name for f in feats] == [f"{run.name}:left", f"{run.name}:right"]
    for f in feats:
        assert f.reference.alone and f.reference.side == f.wheel
        assert f.wheel_hz == pytest.approx(tire_pressure.wheel_hz(v_low, f.wheel,
                                                                  70 * MPH_TO_MPS), rel=0.01)
        pred = fm.predict(run, reference=f.reference)
        for c in (SW, "tie_rod_force_left", "tie_rod_force_right", "pinion_angular_rate"):
            assert abs(f.phasors[c][1] / pred[c][1] - 1) < 0.03, (f.name, c)
    # no drift: one feature, exactly today's
    assert angle_drift(plain) < 1e-9
    (one,) = features_of(plain, vehicle)
    ref = run_features(plain, vehicle)
    assert one.wheel is None and one.name == plain.name
    assert all(one.phasors[c][k] == ref.phasors[c][k] for c in ref.phasors for k in (1, 2))


def test_a_short_drift_is_read_with_the_mean_offset_as_before(vehicle):
    """A record shorter than half a beat (3 s at a 98 % tire: drift ~0.1 rad) is not split:
    the two-reference least squares could not tell the wheels apart there."""
    (run,), _ = synth_runs(effect="none", seed=2, runs="road:70:L28@0+R28@0", vehicle=vehicle)
    d = dc.replace(run, channels=dict(run.channels))
    d.channels["wheel_angle_right"] = d.channels["wheel_angle_right"] * 1.002
    assert 0 < angle_drift(d) < DRIFT_SPLIT_RAD
    (f,) = features_of(d, vehicle)
    assert f.wheel is None and not f.reference.alone


_EFFECTS = ["steering_dissipation", "strain_gauge_gain"]


def test_diagnose_drifting_runs_nominal_no_gap_and_rack_damping_named(vehicle):
    """Acceptance (fast form, two candidate effects): three road runs with the right tire
    at 70 % (62-78 mph, both rims weighted at three phasings, records of a beat, 13-16 s,
    seed 3): from the nominal truth no significant gap (measured overall 0.092; the same
    runs without the deflated tire 0.082); with extra rack damping (steering_dissipation at
    its typical size, 6000 N s/m) it is named, as on the same runs without drift, with the
    same damping within 5 % (measured 7499 and 7616 N s/m: both biased alike by the build
    scatter of the truth) and the gap shrunk below 0.06 (measured 0.213 -> 0.049; without
    drift 0.223 -> 0.024)."""
    drift = _drift_spec()
    locked = ",".join(item.split(":kpa")[0] for item in drift.split(","))
    runs, _ = synth_runs(effect="none", seed=3, runs=drift, vehicle=vehicle)
    assert all(angle_drift(r) > 2 * math.pi for r in runs)  # a full beat each
    nominal = diagnose(runs, vehicle=vehicle, effects=_EFFECTS)
    assert not nominal["significant_gap"] and nominal["effects"] == ["unexplained"]
    assert len(nominal["runs"]) == 6  # two per run
    found = {}
    for label, spec in (("drift", drift), ("locked", locked)):
        runs, _ = synth_runs(effect="steering_dissipation", seed=3, runs=spec,
                             vehicle=vehicle)
        res = diagnose(runs, vehicle=vehicle, effects=_EFFECTS)
        assert res["significant_gap"] and res["effects"] == ["steering_dissipation"], label
        assert res["gap_after"]["overall"] < 0.06 < 0.15 < res["gap_before"]["overall"]
        found[label] = res["parameters"]["steering_dissipation"]["rack_damping_Ns_per_m"]
    assert found["drift"] == pytest.approx(found["locked"], rel=0.05)


@pytest.mark.slow
def test_diagnose_drifting_runs_whole_library_as_without_drift(vehicle):
    """Acceptance with the whole library: six road runs 55-80 mph, right tire at 70 % (one
    at 75 %), both rims weighted at six phasings, seed 3. Nominal truth: no significant gap
    (measured overall 0.091; the same runs with both tires at 35 psi 0.084). Extra rack
    damping: ``steering_dissipation`` named (held-out 0.029, shrink 0.86), as on the runs
    without drift (0.035, 0.84). Measured ~75 s on the 2-core runner."""
    kpa = [LOW] * 3 + [0.75 * P0_KPA] + [LOW] * 2
    speeds, angles = (60, 65, 70, 75, 80, 55), (0, 180, 90, 0, 270, 180)
    drift = ",".join(f"road:{s}:L28@0+R28@{a}:kpa={P0_KPA:g}/{p:g}"
                     for s, a, p in zip(speeds, angles, kpa, strict=True))
    locked = ",".join(f"road:{s}:L28@0+R28@{a}" for s, a in zip(speeds, angles, strict=True))
    runs, _ = synth_runs(effect="none", seed=3, runs=drift, vehicle=vehicle)
    nominal = diagnose(runs, vehicle=vehicle)
    assert not nominal["significant_gap"]
    assert nominal["gap_before"]["overall"] < 0.12
    named = {}
    for label, spec in (("drift", drift), ("locked", locked)):
        runs, _ = synth_runs(effect="steering_dissipation", seed=3, runs=spec, vehicle=vehicle)
        res = diagnose(runs, vehicle=vehicle)
        named[label] = res["effects"]
        assert res["significant_gap"]
        assert res["ranking"][0]["effect"] == "steering_dissipation"
        assert res["ranking"][0]["heldout_gap_after"] < 0.05
    assert named["drift"] == named["locked"] == ["steering_dissipation"]
