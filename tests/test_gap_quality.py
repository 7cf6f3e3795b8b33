"""Model-free data-quality checks of measured runs (analysis/gap/io/quality.py): clean runs
give no warning; each planted data mistake is named (kind, channel, span); ``runs check``
and ``diagnose`` carry them."""

import json
import math

import numpy as np
import pytest

from nibble_drake.analysis.gap.checks.synth import synth_runs, write_synth
from nibble_drake.analysis.gap.fit.diagnose import diagnosis_of
from nibble_drake.analysis.gap.io.quality import KINDS, data_quality, format_warning
from nibble_drake.analysis.gap.io.runs import Imbalance, Run, Shaker, load_run, load_runs, write_run
from nibble_drake.analysis.gap.model.forward import ForwardModel
from nibble_drake.cli import main

MODAL = "modal:12:66.7,modal:14:66.7"
SW = "sw_angular_acceleration"


@pytest.fixture(scope="module")
def stuck(vehicle):
    """The forward model with the friction stuck (linear: fast)."""
    return ForwardModel(vehicle, friction="stuck")


@pytest.fixture(scope="module")
def clean_dirs(vehicle, stuck, tmp_path_factory):
    """Two seeds x 12 road runs and two modal runs, written by write_synth."""
    dirs = []
    for seed, spec in ((11, "12"), (12, "12"), (13, MODAL)):
        runs, truth = synth_runs(effect="none", seed=seed, runs=spec, vehicle=vehicle,
                                 forward=stuck)
        d = tmp_path_factory.mktemp(f"clean{seed}")
        write_synth(runs, truth, d)
        dirs.append(d)
    return dirs


@pytest.fixture(scope="module")
def road(vehicle, stuck):
    """Clean in-memory road runs (seed 5), to plant faults in (copy first)."""
    runs, _ = synth_runs(effect="none", seed=5, runs="12", vehicle=vehicle, forward=stuck)
    return runs


def _copy(run, **changes):
    fields = dict(name=run.name, test=run.test, sample_rate_hz=run.sample_rate_hz,
                  time=np.array(run.time), channels={k: np.array(v) for k, v in
                                                     run.channels.items()},
                  units=dict(run.units), speed_mph=run.speed_mph, imbalance=list(run.imbalance),
                  shaker=run.shaker, rig=run.rig)
    fields.update(changes)
    return Run(**fields)


def _only(warnings, kind, channel):
    """The one warning of ``kind`` on ``channel``, and nothing else in ``warnings``."""
    assert [(w["kind"], w["channel"]) for w in warnings] == [(kind, channel)], warnings
    return warnings[0]


def _clipped(run, fraction=0.6):
    """``run`` with its SW acceleration clipped at +-fraction of its peak (both sides)."""
    out = _copy(run)
    y = out.channels[SW]
    peak = float(np.max(np.abs(y)))
    out.channels[SW] = np.clip(y, -fraction * peak, fraction * peak)
    return out, fraction * peak


# ------------------------------------------------------------------- clean runs
def test_clean_synthetic_runs_give_no_warning(clean_dirs, vehicle):
    runs = [r for d in clean_dirs for r in load_runs(d)]
    assert len(runs) == 26 and sum(r.test == "modal" for r in runs) == 2
    for r in runs:
        assert data_quality(r) == [], r.name  # the built-in tire's radius (runs check)
        assert data_quality(r, rolling_radius=vehicle.tire.rolling_radius) == [], r.name
        no_angle = _copy(r, channels={k: v for k, v in r.channels.items()
                                      if not k.startswith("wheel_angle")})
        assert data_quality(no_angle) == [], r.name  # wheel frequency from the speed


def test_clean_runs_through_runs_check_json(clean_dirs, capsys):
    for d in clean_dirs:
        assert main(["runs", "check", str(d), "--json"]) == 0
        data = json.loads(capsys.readouterr().out)
        assert data["ok"] is True and data["warnings"] == []
        assert data["count"] >= 2 and all(r["quality"] == [] for r in data["runs"])


@pytest.mark.parametrize("test, hz", [("shop", 2.0), ("road", 15.0), ("modal", 5.0)])
def test_noise_free_and_quantised_signals_give_no_warning(test, hz):
    """Noise-free sines (their peaks are smooth, not flat) and a coarsely quantised one
    (every level repeats: no pile-up at the top)."""
    fs = 1000.0
    t = np.arange(0.0, 8.0, 1 / fs)
    theta = 2 * math.pi * hz * t + 0.3
    quantum = 0.05
    channels = {SW: 7.0 * np.cos(theta + 0.5) + 0.4 * np.cos(2 * theta),
                "tie_rod_force_left": 120.0 * np.cos(theta - 2.0),
                "pinion_angular_rate": quantum * np.round(0.6 * np.sin(theta) / quantum)}
    kw = dict(shaker=Shaker(100.0, hz)) if test == "modal" else \
        dict(speed_mph=hz * 2 * math.pi * 0.38195 / 0.44704, imbalance=[Imbalance("left", 28, 0)])
    if test != "modal":
        channels["wheel_angle_left"] = theta
    run = Run(name="sine", test=test, sample_rate_hz=fs, time=t, channels=channels, **kw)
    assert data_quality(run) == []


# ------------------------------------------------------------------ planted faults
def test_clipping_names_the_channel_the_level_and_the_flat_tops(road, tmp_path):
    run, level = _clipped(road[3])
    js = write_run(run, tmp_path / run.name)  # through the file: deg/s^2 and back
    warnings = data_quality(load_run(js))
    assert [(w["kind"], w["channel"], w["side"]) for w in warnings] == [
        ("clipping", SW, "high"), ("clipping", SW, "low")]
    t, y = run.time, run.channels[SW]
    for w, at in zip(warnings, (y >= level * (1 - 1e-9), y <= -level * (1 - 1e-9)), strict=True):
        idx = np.flatnonzero(at)
        assert w["span_s"] == pytest.approx([t[idx[0]], t[idx[-1]]])
        assert w["level"] == pytest.approx(level if w["side"] == "high" else -level)
        assert w["fraction"] == pytest.approx(idx.size / t.size)
        assert 0.1 < w["fraction"] < 0.4 and w["count"] >= 30 and len(w["spans_s"]) == 20
        assert f"{math.degrees(w['level']):.4g} deg/s^2" in w["detail"]


def test_a_stretch_of_zeros_is_a_dropout_with_its_span(road):
    run = _copy(road[4])
    run.channels["tie_rod_force_left"][1000:1300] = 0.0  # 0.3 s
    w = _only(data_quality(run), "dropout", "tie_rod_force_left")
    assert w["span_s"] == pytest.approx([1.0, 1.299], abs=3e-3)
    assert w["detail"].startswith("zero for 0.3") and w["unit"] == "N"
    run.channels["tie_rod_force_left"][1000:1300] = 12.5  # a stuck value
    w = _only(data_quality(run), "dropout", "tie_rod_force_left")
    assert w["span_s"] == pytest.approx([1.0, 1.299], abs=3e-3)
    assert "stuck at 12.5 N" in w["detail"]


def test_a_single_spike_is_named_at_its_sample(road):
    run = _copy(road[5])
    y = run.channels["pinion_angular_rate"]
    y[1500] += 2.0 * np.max(np.abs(y))
    w = _only(data_quality(run), "spike", "pinion_angular_rate")
    assert w["span_s"] == [run.time[1500], run.time[1500]] and w["count"] == 1
    assert "1 isolated spike" in w["detail"] and "deg/s" in w["detail"]


def test_time_gap_and_jitter(road):
    base = road[6]
    keep = np.r_[0:1200, 1220:base.time.size]  # 20 samples cut out (a NaN gap, cut)
    run = _copy(base, time=base.time[keep],
                channels={k: v[keep] for k, v in base.channels.items()})
    w = _only(data_quality(run), "time", "time_s")
    assert w["problem"] == "gap" and w["span_s"] == pytest.approx([1.199, 1.22])
    assert "about 20 samples missing" in w["detail"]
    rng = np.random.default_rng(0)
    jittered = _copy(base, time=base.time + rng.uniform(-2e-4, 2e-4, base.time.size))
    w = _only(data_quality(jittered), "time", "time_s")
    assert w["problem"] == "jitter" and 0.2 < w["jitter_max"] < 0.4
    assert w["span_s"][0] < 0.1 and w["span_s"][1] > 2.9


def test_a_wheel_angle_stepping_backwards(road):
    run = _copy(road[7])
    run.channels["wheel_angle_left"][2000:] -= 0.2  # < half a revolution: the reader takes it
    w = _only(data_quality(run), "wheel_angle", "wheel_angle_left")
    assert w["span_s"] == [run.time[1999], run.time[2000]] and w["backward_steps"] == 1
    assert "steps backwards once" in w["detail"]


def test_a_channel_without_order_content(road):
    run = _copy(road[8])
    rng = np.random.default_rng(3)
    run.channels["sw_angular_rate"] = rng.normal(0.0, 0.002, run.time.size)  # noise only
    w = _only(data_quality(run), "no_order_content", "sw_angular_rate")
    assert w["span_s"] is None and w["snr_power"] < 10
    run.imbalance = []  # no wheel weight: no line expected, nothing said
    assert data_quality(run) == []


def test_nan_in_memory_is_a_dropout(road):
    run = _copy(road[9])
    run.channels["lca_acceleration_y"][100:130] = np.nan
    w = _only(data_quality(run), "dropout", "lca_acceleration_y")
    assert w["span_s"] == pytest.approx([0.1, 0.129]) and w["nonfinite"] == 30


# ------------------------------------------------------------------- the commands
def test_runs_check_prints_the_warning_line_and_exits_0(road, tmp_path, capsys):
    run, level = _clipped(road[3])
    write_run(run, tmp_path / run.name)
    write_run(road[2], tmp_path / road[2].name)
    assert main(["runs", "check", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    expected = format_warning(data_quality(load_run(tmp_path / "run03.json"))[0])
    assert f"  warning: {expected}\n" in out + "\n"
    line = next(ln for ln in out.splitlines() if "clipping" in ln)
    assert line.startswith(f"  warning: clipping in {SW} ") and " s (flat at " in line
    assert f"flat at {math.degrees(level):.4g} deg/s^2 on " in line
    assert main(["runs", "check", str(tmp_path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["ok"] is True
    assert [(w["kind"], w["run"], w["channel"]) for w in data["warnings"]] == [
        ("clipping", "run03", SW)] * 2
    assert all(len(w["span_s"]) == 2 and w["kind"] in KINDS for w in data["warnings"])
    by_run = {r["name"]: r["quality"] for r in data["runs"]}
    assert by_run["run02"] == [] and by_run["run03"] == data["warnings"]


def test_diagnose_reports_data_quality(road, vehicle, stuck):
    clean = diagnosis_of(road, vehicle=vehicle, forward=stuck,
                         effects=["strain_gauge_gain"]).result
    assert clean["data_quality"] == []
    assert not any(w.startswith("data quality:") for w in clean["warnings"])
    runs = list(road)
    runs[3], _ = _clipped(road[3])
    res = diagnosis_of(runs, vehicle=vehicle, forward=stuck, effects=["strain_gauge_gain"]).result
    assert [(w["kind"], w["run"], w["channel"]) for w in res["data_quality"]] == [
        ("clipping", "run03", SW)] * 2
    assert all(w["span_s"] is not None for w in res["data_quality"])
    text = [w for w in res["warnings"] if w.startswith("data quality:")]
    assert len(text) == 2 and all(t.startswith(f"data quality: clipping in run03 {SW} ")
                                  for t in text)
