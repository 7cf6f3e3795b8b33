"""The gap diagnosis: where, which, how far, on runs written by hand in the documented format.

The runs here are written with plain ``json``/text (not ``write_run``), in units
other than SI and another column order, so the diagnosis is shown to rely on
the documented format (docs/measured-data.md) only.
"""

import json
import math

import numpy as np
import pytest

from nibble_drake.analysis.gap.fit.diagnose import diagnose, ranked_channels
from nibble_drake.analysis.gap.io.runs import Imbalance, Run, load_runs
from nibble_drake.analysis.gap.model.effects import EFFECTS
from nibble_drake.analysis.gap.model.forward import ForwardModel
from nibble_drake.errors import InputError

_FILE_UNITS = {"sw_angular_acceleration": ("deg/s^2", math.pi / 180),
               "sw_angular_rate": ("deg/s", math.pi / 180),
               "pinion_angular_rate": ("rpm", 2 * math.pi / 60),
               "knuckle_yaw_rate": ("deg/s", math.pi / 180),
               "tie_rod_force_left": ("lbf", 4.4482216152605),
               "rack_acceleration": ("g", 9.80665),
               "uca_acceleration_x": ("m/s^2", 1.0), "uca_acceleration_y": ("m/s^2", 1.0),
               "lca_acceleration_x": ("m/s^2", 1.0), "lca_acceleration_y": ("m/s^2", 1.0)}


@pytest.fixture(scope="module")
def forward(vehicle):
    return ForwardModel(vehicle)


def _write_hand_runs(tmp, forward, truth, *, speeds, seed, angle=30.0, mass=30.0):
    """Runs written by hand: JSON metadata + CSV, noise, a 0.3 % speed error."""
    rng = np.random.default_rng(seed)
    vehicle = forward.vehicle
    for k, speed in enumerate(speeds):
        true = speed * (1 + rng.uniform(-0.003, 0.003))
        meta = Run(name="x", test="road", sample_rate_hz=500.0, time=np.arange(2.0),
                   channels={}, speed_mph=speed, imbalance=[Imbalance("left", mass, angle)])
        f_w = true * 0.44704 / (2 * math.pi * vehicle.tire.rolling_radius)
        meta.wheel_hz_measured = f_w
        pred = forward.predict(meta, effects=truth)
        t = np.arange(0, 3.0, 1 / 500.0)
        theta = 2 * math.pi * f_w * t + 0.4
        cols = {"wheel_angle_left": theta}
        for c, (_, factor) in _FILE_UNITS.items():
            y = np.real(pred[c][1] * np.exp(1j * theta)) + np.real(pred[c][2]
                                                                   * np.exp(2j * theta))
            y = y * (1 + rng.normal(0, 0.01)) + rng.normal(0, 0.01 * abs(pred[c][1]), t.size)
            cols[c] = y / factor
        names = list(reversed(list(cols)))  # another column order than the model's
        stem = tmp / f"hand_{k:02d}"
        lines = ["time_s," + ",".join(names)]
        lines += [",".join([f"{ti:.6f}"] + [f"{cols[n][i]:.9g}" for n in names])
                  for i, ti in enumerate(t)]
        stem.with_suffix(".csv").write_text("\n".join(lines) + "\n")
        units = {n: (_FILE_UNITS[n][0] if n in _FILE_UNITS else "rad") for n in names}
        stem.with_suffix(".json").write_text(json.dumps({
            "format": "nibble-run/1", "test": "road", "speed_mph": speed,
            "imbalance": [{"wheel": "left", "mass_g": mass, "angle_deg": angle}],
            "sample_rate_hz": 500, "channels": units, "notes": "hand-written"}))
    return load_runs(tmp)


SPEEDS = (52.0, 60.0, 66.0, 71.0, 76.0, 82.0)


def test_planted_strain_gauge_gain_is_found(tmp_path, vehicle, forward):
    eff = EFFECTS["strain_gauge_gain"]
    runs = _write_hand_runs(tmp_path, forward, [(eff, {"gain": 1.7})], speeds=SPEEDS, seed=3)
    res = diagnose(runs, vehicle=vehicle, forward=forward)
    assert res["effects"] == ["strain_gauge_gain"]
    assert res["parameters"]["strain_gauge_gain"]["gain"] == pytest.approx(1.7, rel=0.05)
    assert res["location"]["subsystem"] == "sensor"
    assert res["location"]["channels"][0] == "tie_rod_force_left"
    assert res["shrink_fraction"] > 0.7
    assert res["gap_after"]["tie_rod_force_left"] < 0.2 * res["gap_before"]["tie_rod_force_left"]


def test_none_control_is_unexplained(tmp_path, vehicle, forward):
    runs = _write_hand_runs(tmp_path, forward, [], speeds=SPEEDS, seed=4)
    res = diagnose(runs, vehicle=vehicle, forward=forward)
    assert res["effects"] == ["unexplained"]
    assert res["shrink_fraction"] == 0.0
    assert res["gap_before"]["overall"] < 0.08


def test_thesis_case_dissipation_and_gauge_gain_both_named_and_located(tmp_path, vehicle,
                                                                       forward):
    """Thesis ch. 7: SW acceleration too high near resonance (missing dissipation) and the
    tie-rod force half the measured (gauge gain ~2): both located and named. Friction
    stuck, so that "resonance" is the linear structure's (the peak per unit centrifugal
    force); with the Iwan operating state see docs/gap.md (thesis case)."""
    forward = ForwardModel(vehicle, friction="stuck")
    truth = [(EFFECTS["steering_dissipation"], {"rack_damping_Ns_per_m": 5000.0}),
             (EFFECTS["strain_gauge_gain"], {"gain": 2.0})]
    runs = _write_hand_runs(tmp_path, forward, truth, speeds=SPEEDS, seed=5)
    res = diagnose(runs, vehicle=vehicle, forward=forward)
    assert sorted(res["effects"]) == ["steering_dissipation", "strain_gauge_gain"]
    gaps = {g["effect"]: g for g in res["location"]["gaps"]}
    gauge, diss = gaps["strain_gauge_gain"], gaps["steering_dissipation"]
    assert gauge["channels"] == ["tie_rod_force_left"] and gauge["all_speeds"]
    assert "sw_angular_acceleration" in diss["channels"]
    # nominal SW-acceleration resonance (per unit centrifugal force ~ speed^2)
    sw = [abs(forward.predict(r)["sw_angular_acceleration"][1]) / r.speed_mph**2
          for r in runs]
    resonance = runs[int(np.argmax(sw))].speed_mph
    assert abs(diss["peak_speed_mph"] - resonance) <= 8.0
    assert not diss["all_speeds"]
    assert res["parameters"]["strain_gauge_gain"]["gain"] == pytest.approx(2.0, rel=0.05)
    assert res["shrink_fraction"] > 0.7


def test_diagnose_needs_usable_runs(tmp_path, vehicle, forward):
    runs = _write_hand_runs(tmp_path, forward, [], speeds=(60.0,), seed=1)
    with pytest.raises(InputError, match="at least 2"):
        diagnose(runs, vehicle=vehicle, forward=forward)


@pytest.mark.slow
def test_time_domain_runs_of_the_nominal_vehicle_show_no_gap(tmp_path, vehicle, forward):
    """The pipeline on Drake time-domain data (sensors + noise): the nominal vehicle
    with stuck friction is what the model is, so no significant gap and no effect."""
    from nibble_drake.analysis.gap.checks.truth_time import time_domain_runs
    from nibble_drake.analysis.gap.io.runs import write_run

    runs = time_domain_runs(vehicle=vehicle, speeds_mph=(62.0, 72.0, 80.0), duration_s=2.5,
                            settle_s=1.5, seed=2)
    for r in runs:
        write_run(r, tmp_path / r.name)
    stuck = ForwardModel(vehicle, friction="stuck")  # the runs' linear (stuck) friction
    res = diagnose(load_runs(tmp_path), vehicle=vehicle, forward=stuck)
    assert res["effects"] == ["unexplained"]
    assert res["gap_before"]["sw_angular_acceleration"] < 0.05
    assert res["gap_before"]["tie_rod_force_left"] < 0.05


def test_sensor_layer_skips_a_run_with_no_usable_channel():
    """A run whose channels are all below the use threshold (a small weight at low speed)
    has no log ratios; the sensor test reads the others (it raised on the empty run)."""
    from nibble_drake.analysis.gap.fit.locate import _sensor_layer

    gain = 0.5 + 0j  # every channel 1.65 x at every speed: the excitation, not a sensor
    full = {"tie_rod_force_left": (gain, 0j), "tie_rod_force_right": (gain, 0j)}
    assert _sensor_layer([full, {}, full], [10.0, 7.0, 12.0]) == "excitation"
    # every channel late by 2 ms (phase -2 pi f tau, no amplitude change): the logging
    delay = [{c: (-2j * math.pi * f * 2e-3, 0j) for c in full} for f in (10.0, 12.0)]
    assert _sensor_layer([delay[0], {}, delay[1]], [10.0, 7.0, 12.0]) == "sensor"


def test_channels_a_rigid_link_moves_alike_keep_the_model_order():
    """Equal sizes to 1e-9 (pinion, rack and right tie rod under one rack effect) rank in
    the model's channel order whichever way a file format's rounding tips them; a real
    difference still ranks by size."""
    for eps in (1e-12, -1e-12):
        sizes = {"sw": 0.48, "pinion": 0.2433, "tie_rod_right": 0.2433 * (1 + eps),
                 "rack": 0.2433 * (1 - eps), "tie_rod_left": 0.10}
        assert ranked_channels(sizes) == ["sw", "pinion", "tie_rod_right", "rack",
                                          "tie_rod_left"]
    sizes = {"pinion": 0.2433, "tie_rod_right": 0.2433 * (1 + 1e-6)}
    assert ranked_channels(sizes) == ["tie_rod_right", "pinion"]
