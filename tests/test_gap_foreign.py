"""The diagnosis on foreign runs: files written by hand in the documented format only.

Nothing here uses ``synth-measured`` or ``write_run``: every run is a JSON written with
``json`` beside a CSV written as text or a ``.mat`` written with ``scipy.io.savemat`` (one
variable per channel, or the ControlDesk recorder struct), in the units, sample rates,
durations and channel subsets another lab might use: both wheels weighted (phasing 0 and
180 deg, the wheel-angle marks at an arbitrary offset), a right-wheel weight alone with
only ``wheel_angle_right``, no wheel angle at all, modal runs with and without the
``shaker_force`` channel, no tie-rod gauge. The signals are the nominal linear forward
model (the truth of a "nominal" data set) plus noise and small gain errors.
"""

import json
import math

import numpy as np
import pytest
from scipy import io as sio

from nibble_drake.analysis.gap.fit.diagnose import diagnose
from nibble_drake.analysis.gap.fit.locate import GAP_FLOOR
from nibble_drake.analysis.gap.io.runs import Imbalance, Run, Shaker, load_run, load_runs
from nibble_drake.analysis.gap.model.effects import EFFECTS
from nibble_drake.analysis.gap.model.forward import ForwardModel, PhaseReference
from nibble_drake.systems.sensors import CHANNEL_SENSORS, sensor_model
from nibble_drake.units import MPH_TO_MPS

# file unit -> factor to SI
FACTOR = {"deg/s^2": math.pi / 180, "rad/s^2": 1.0, "deg/s": math.pi / 180,
          "rev/min": 2 * math.pi / 60, "rad/s": 1.0, "N": 1.0, "kN": 1e3, "lbf": 4.4482216152605,
          "m/s^2": 1.0, "g": 9.80665, "rad": 1.0, "deg": math.pi / 180}

ALL_UNITS = {"sw_angular_acceleration": "rad/s^2", "sw_angular_rate": "deg/s",
             "pinion_angular_rate": "rev/min", "tie_rod_force_left": "kN",
             "tie_rod_force_right": "lbf", "rack_acceleration": "g",
             "rack_housing_acceleration": "g", "knuckle_yaw_rate": "rad/s",
             "uca_acceleration_x": "m/s^2", "lca_acceleration_x": "g"}


@pytest.fixture(scope="module")
def forward(vehicle):
    return ForwardModel(vehicle)


def _signals(forward, meta, reference, theta, units, rng, effects=()):
    """Channel columns (file units) of the model's prediction on the angle history."""
    pred = forward.predict(meta, effects=effects, reference=reference)
    cols = {}
    for c, unit in units.items():
        y = np.real(pred[c][1] * np.exp(1j * theta)) + np.real(pred[c][2] * np.exp(2j * theta))
        noise = sensor_model(CHANNEL_SENSORS[c], forward.sensors)[3]  # the sensor's own
        y = y * (1 + rng.normal(0, 0.005)) + rng.normal(0, noise, theta.size)
        cols[c] = y / FACTOR[unit]
    return cols


def _write(stem, meta_json, time, cols, units, fmt="csv"):
    meta_json = {"format": "nibble-run/1", **meta_json,
                 "channels": {c: units[c] for c in cols}}
    if fmt == "csv":
        names = list(cols)[::-1]
        lines = ["# exported by hand", ",".join(["time_s", *names])]
        lines += [",".join([f"{t:.7f}"] + [f"{cols[n][i]:.10g}" for n in names])
                  for i, t in enumerate(time)]
        stem.with_suffix(".csv").write_text("\r\n".join(lines) + "\r\n")
    elif fmt == "mat":  # flat: one variable per channel, MATLAB's 'Time'
        sio.savemat(stem.with_suffix(".mat"), {"Time": time.reshape(-1, 1),
                                               **{c: v.reshape(-1, 1) for c, v in cols.items()}})
    else:  # the ControlDesk recorder struct X/Y with model paths as names
        ys = np.zeros((1, len(cols)), dtype=[("Name", "O"), ("Data", "O")])
        for k, (c, v) in enumerate(cols.items()):
            ys[0, k] = (f"Model Root/Sensors/{c}", v.reshape(1, -1))
        xs = np.zeros((1, 1), dtype=[("Name", "O"), ("Data", "O")])
        xs[0, 0] = ("Time", time.reshape(1, -1))
        rec = np.zeros((1, 1), dtype=[("X", "O"), ("Y", "O")])
        rec[0, 0] = (xs, ys)
        sio.savemat(stem.with_suffix(".mat"), {"exp_017": rec})
    stem.with_suffix(".json").write_text(json.dumps(meta_json, indent=1))


def road_run(tmp, name, forward, *, speed, weights, rng, rate=1000.0, duration=3.0,
             angles=("left", "right"), units=None, fmt="csv", effects=(), test="road"):
    """A road/shop run: ``weights`` = [(wheel, grams, deg)], wheel-angle marks offset."""
    vehicle = forward.vehicle
    units = dict(units or ALL_UNITS)
    true = speed * (1 + rng.uniform(-0.003, 0.003))
    f_w = true * MPH_TO_MPS / (2 * math.pi * vehicle.tire.rolling_radius)
    t = 12.5 + np.arange(int(duration * rate)) / rate  # the logger's clock, not 0
    theta_l = 2 * math.pi * f_w * (t - t[0]) + rng.uniform(0, 6)
    offset = rng.uniform(0, 2 * math.pi)
    meta = Run(name=name, test=test, sample_rate_hz=rate, time=np.arange(2.0), channels={},
               speed_mph=speed, imbalance=[Imbalance(*w) for w in weights])
    ref = PhaseReference(frequency_hz=f_w, side="left", offset_rad=offset)
    cols = _signals(forward, meta, ref, theta_l, units, rng, effects)
    if "left" in angles:
        cols["wheel_angle_left"] = theta_l / FACTOR["rad"]
        units["wheel_angle_left"] = "rad"
    if "right" in angles:
        cols["wheel_angle_right"] = (theta_l + offset) / FACTOR["deg"]
        units["wheel_angle_right"] = "deg"
    _write(tmp / name, {"test": test, "speed_mph": speed, "sample_rate_hz": rate,
                        "imbalance": [{"wheel": w, "mass_g": m, "angle_deg": a}
                                      for w, m, a in weights]}, t, cols, units, fmt)
    return tmp / f"{name}.json"


def modal_run(tmp, name, forward, *, freq, force, rng, rate=2048.0, duration=4.0,
              with_force=True, units=None, fmt="csv", effects=(), rig=None):
    """A modal run: shaker at the outer tie-rod end at ``freq``, vehicle standing, on the
    test setup ``rig`` (None: the default, no key written)."""
    units = dict(units or ALL_UNITS)
    t = np.arange(int(duration * rate)) / rate
    theta = 2 * math.pi * freq * t
    phase0 = rng.uniform(-math.pi, math.pi)
    meta = Run(name=name, test="modal", sample_rate_hz=rate, time=np.arange(2.0), channels={},
               shaker=Shaker(force, freq), rig=rig)
    ref = PhaseReference(frequency_hz=freq, side=None, offset_rad=None,
                         shaker_force=force * np.exp(1j * phase0))
    cols = _signals(forward, meta, ref, theta, units, rng, effects)
    if with_force:
        h = forward.sensor_response(CHANNEL_SENSORS["shaker_force"], forward.sensors, freq)
        cols["shaker_force"] = (np.real(h * ref.shaker_force * np.exp(1j * theta))
                                + rng.normal(0, 0.2, t.size)) / FACTOR["lbf"]
        units["shaker_force"] = "lbf"
    _write(tmp / name, {"test": "modal", "sample_rate_hz": rate,
                        "shaker": {"force_amplitude_N": force, "frequency_hz": freq},
                        **({"rig": rig} if rig else {})},
           t, cols, units, fmt)
    return tmp / f"{name}.json"


def _mixed_directory(tmp, forward, rng, effects=()):
    """The documented variety in one directory."""
    no_tie_rod = {c: u for c, u in ALL_UNITS.items() if not c.startswith("tie_rod")}
    kw = {"effects": effects, "rng": rng}
    for k, (speed, phase) in enumerate(((56.0, 180.0), (61.0, 180.0), (66.0, 0.0),
                                        (69.0, 180.0), (73.0, 90.0), (77.0, 180.0),
                                        (81.0, 180.0))):
        road_run(tmp, f"both_{k}", forward, speed=speed, rate=1000.0 if k % 2 else 500.0,
                 duration=3.0 if k % 3 else 6.0,
                 weights=[("left", 28.0, 30.0 * k), ("right", 28.0, 30.0 * k + phase)],
                 fmt=("csv", "mat", "struct")[k % 3], **kw)
    road_run(tmp, "right_only", forward, speed=71.0, weights=[("right", 40.0, 200.0)],
             angles=("right",), **kw)
    road_run(tmp, "no_gauges", forward, speed=64.0, weights=[("left", 30.0, 10.0)],
             units=no_tie_rod, **kw)
    road_run(tmp, "one_angle", forward, speed=75.0, angles=("left",),
             weights=[("left", 28.0, 0.0), ("right", 28.0, 180.0)], **kw)
    road_run(tmp, "no_angle", forward, speed=79.0, angles=(),
             weights=[("left", 30.0, 45.0)], **kw)
    for k, f in enumerate((11.0, 12.5, 13.5, 14.5, 16.0)):
        modal_run(tmp, f"modal_{k}", forward, freq=f, force=120.0, with_force=k != 2,
                  fmt="mat" if k == 4 else "csv", **kw)
    (tmp / "notes.json").write_text(json.dumps({"what": "not a run"}))  # skipped


def test_hand_written_files_load_in_si(tmp_path, forward):
    """The .mat variants and the odd units read back to the same SI values as the CSV."""
    rng = np.random.default_rng(0)
    for fmt in ("csv", "mat", "struct"):
        road_run(tmp_path, f"r_{fmt}", forward, speed=70.0, weights=[("left", 28.0, 0.0)],
                 rng=np.random.default_rng(1), fmt=fmt)
    runs = [load_run(tmp_path / f"r_{fmt}.json") for fmt in ("csv", "mat", "struct")]
    for r in runs[1:]:
        for c, v in runs[0].channels.items():
            assert np.allclose(r.channels[c], v, rtol=1e-8, atol=1e-9 * np.abs(v).max()), c
    pred = forward.predict(runs[0])
    # kN in the file, N in the run; within the noise/gain error of the synthesis
    amp = np.std(runs[0].channels["tie_rod_force_left"]) * math.sqrt(2)
    assert amp == pytest.approx(abs(pred["tie_rod_force_left"][1]), rel=0.05)
    del rng


def test_nominal_mixed_directory_shows_no_gap(tmp_path, vehicle, forward):
    """Both-wheel runs (0/90/180 deg phasing), a right-wheel run with only the right angle,
    no tie-rod gauges, one angle for two weights, no angle, modal runs with and without the
    shaker force, CSV/MAT/ControlDesk struct, 500-2048 Hz, 3-6 s: the nominal truth is
    diagnosed as no effect with a gap below the floor on every channel."""
    _mixed_directory(tmp_path, forward, np.random.default_rng(11))
    runs = load_runs(tmp_path)
    assert len(runs) == 16
    res = diagnose(runs, vehicle=vehicle, forward=forward,
                   effects=["steering_dissipation", "strain_gauge_gain", "sensor_filter"])
    assert sorted(res["runs"]) == sorted(r.name for r in runs)  # none skipped
    assert res["effects"] == ["unexplained"]
    assert not res["significant_gap"]
    assert res["gap_before"]["overall"] < 0.5 * GAP_FLOOR
    for c, g in res["gap_before"].items():
        assert g < GAP_FLOOR, c
    assert "tie_rod_force_right" in res["gap_before"]
    assert res["location"]["subsystem"] == "none"
    psd = res["location"]["psd_bands"]["channels"]
    assert not any(v["significant"] for v in psd.values())


def test_phases_without_a_reference_are_fitted_not_assumed(tmp_path, vehicle, forward):
    """One wheel angle for weights on both wheels, or none at all: a wrong assumption (the
    other wheel at offset 0) would leave a large gap; fitting the offset/phase leaves none.
    With both angles the offset is measured."""
    rng = np.random.default_rng(5)
    paths = [road_run(tmp_path, f"r{k}", forward, speed=s, angles=a,
                      weights=[("left", 28.0, 0.0), ("right", 28.0, 150.0)], rng=rng)
             for k, (s, a) in enumerate(((62.0, ("right",)), (70.0, ()),
                                         (76.0, ("left", "right"))))]
    res = diagnose(load_runs(paths), vehicle=vehicle, forward=forward,
                   effects=["strain_gauge_gain"])
    assert res["gap_before"]["overall"] < 0.5 * GAP_FLOOR
    assert any("phase is fitted" in w for w in res["warnings"])
    # the same records read as if the right mark coincided with the left one: a real gap
    from nibble_drake.analysis.gap.fit.features import run_features
    from nibble_drake.analysis.gap.fit.locate import log_ratios

    run = load_run(paths[2])
    feat = run_features(run, vehicle)
    feat.reference = PhaseReference(frequency_hz=feat.wheel_hz, side="left", offset_rad=0.0)
    wrong = log_ratios([feat], [forward.predict(run, reference=feat.reference)])[0]
    assert max(abs(v[0]) for v in wrong.values()) > 3 * GAP_FLOOR


def test_planted_effects_found_on_foreign_runs_with_modal_runs(tmp_path, vehicle, forward):
    """Steering dissipation and both tie-rod gauges x1.8 planted in the same foreign
    directory: both named, parameters recovered, modal runs in both folds and in the
    location (their band)."""
    truth = [(EFFECTS["steering_dissipation"], {"rack_damping_Ns_per_m": 6000.0}),
             (EFFECTS["strain_gauge_gain"], {"gain": 1.8})]
    _mixed_directory(tmp_path, forward, np.random.default_rng(12), effects=truth)
    res = diagnose(load_runs(tmp_path), vehicle=vehicle, forward=forward,
                   effects=["steering_dissipation", "strain_gauge_gain", "sensor_filter",
                            "driver_hands"])
    assert sorted(res["effects"]) == ["steering_dissipation", "strain_gauge_gain"]
    assert res["parameters"]["strain_gauge_gain"]["gain"] == pytest.approx(1.8, rel=0.05)
    assert res["parameters"]["steering_dissipation"]["rack_damping_Ns_per_m"] == \
        pytest.approx(6000.0, rel=0.2)
    assert res["shrink_fraction"] > 0.7
    gaps = {g["effect"]: g for g in res["location"]["gaps"]}
    assert set(gaps["strain_gauge_gain"]["channels"]) == {"tie_rod_force_left",
                                                          "tie_rod_force_right"}
    assert "sw_angular_acceleration" in gaps["steering_dissipation"]["channels"]
    assert not gaps["steering_dissipation"]["all_speeds"]
    # The location's link is the left tie rod's (road runs); on the default modal rig that
    # rod is off its knuckle and carries nothing, so the modal runs show the gauge gap on
    # the right (shaker's) rod: in the effect's modal band.
    assert gaps["strain_gauge_gain"]["modal_band_hz"][0] == pytest.approx(11.0, abs=0.1)
    assert all(any(n.startswith("modal") for n in fold) for fold in res["folds"])


@pytest.mark.parametrize("rig", ["axle", None])
def test_modal_runs_alone_locate_a_steering_gap_in_band(tmp_path, vehicle, forward, rig):
    """Modal runs only (no wheel rotation): the dissipation is found from the shaker FRF and
    its band is the resonance region of the rig: on the standing axle (``rig: axle``)
    within the nominal's half-power band, from its lowest run; on the isolated steering (the
    default), whose resonance is broad and which the rack damper acts on directly, at least
    those."""
    rng = np.random.default_rng(3)
    truth = [(EFFECTS["steering_dissipation"], {"rack_damping_Ns_per_m": 6000.0})]
    for k, f in enumerate(np.arange(10.0, 18.5, 1.0)):
        modal_run(tmp_path, f"m{k}", forward, freq=float(f), force=100.0, rng=rng,
                  effects=truth, rig=rig)
    res = diagnose(load_runs(tmp_path), vehicle=vehicle, forward=forward,
                   effects=["steering_dissipation", "strain_gauge_gain"])
    assert res["effects"] == ["steering_dissipation"]
    assert res["location"]["speeds_mph"] == []
    # The resonance region of the rig (axle: below): the half-power band of the nominal
    # model's SW acceleration per shaker force (100 N), on a 0.1 Hz grid independent of
    # the runs; measured peak 10.45 Hz, half-power band 9.5-13.4 Hz. The dissipation's
    # band is the shaker frequencies inside it (10, 11, 12, 13 Hz of the 10-18 Hz runs):
    # measured [10.001, 12.999] Hz; tolerance 0.05 Hz (the runs' frequency estimate).
    grid = np.arange(8.0, 20.0, 0.1)
    frf = []
    for f in grid:
        meta = Run(name="x", test="modal", sample_rate_hz=2048.0, time=np.arange(2.0),
                   channels={}, shaker=Shaker(100.0, float(f)), rig=rig)
        ref = PhaseReference(frequency_hz=float(f), side=None, offset_rad=None,
                             shaker_force=100.0 + 0j)
        frf.append(abs(forward.predict(meta, reference=ref)["sw_angular_acceleration"][1]))
    frf = np.array(frf)
    half = grid[frf >= frf.max() / math.sqrt(2)]
    inside = [f for f in np.arange(10.0, 18.5, 1.0) if half.min() <= f <= half.max()]
    band = res["location"]["gaps"][0]["band_hz"]
    assert res["location"]["gaps"][0]["effect"] == "steering_dissipation"
    if rig == "axle":  # with the friction refitted at the effect (the default since issue
        # 17) the band narrows to the runs nearest the peak: measured [10.001, 10.999] Hz
        # (frozen friction: exactly the half-power band's runs, [10.001, 12.999])
        assert band[0] == pytest.approx(min(inside), abs=0.05)
        assert min(inside) - 0.05 <= band[1] <= max(inside) + 0.05
    else:  # measured band [10.0, 18.0]; the nominal: peak 11.5 Hz, half power 10.2-19.9 Hz
        assert band[0] <= min(inside) + 0.05 and band[1] >= max(inside) - 0.05
    mr = res["location"]["modal_resonance"]
    assert 10.0 < mr["simulated_hz"] < 15.5  # the 100 N shaker lets the Iwan mesh slip
