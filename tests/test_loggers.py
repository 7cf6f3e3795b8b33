"""Logger files read directly (issue 27): MDF4 / MDF 3 / TDMS through a channel map.

The files are written by the libraries themselves (asammdf's ``MDF.append`` of
``Signal``s at several rates, npTDMS's ``TdmsWriter``) from a run also written as CSV
(``tests/logger_helpers.py``, the converter's inverse); read back through the toolkit,
the order-1 phasors equal the CSV's to 1e-9 (same rate). Bad files and maps exit 2 with
one line. The slow tests at the end are the issue's acceptance: ``diagnose`` on a
synthetic campaign as CSV, MF4 and TDMS (same rate and tie rods at half the rate) and the
``runs convert`` round trip.
"""

import json
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

_REASON = 'the optional extra mdf is not installed (pip install -e ".[mdf]")'
pytest.importorskip("asammdf", reason=_REASON)
pytest.importorskip("nptdms", reason=_REASON)

from logger_helpers import (  # noqa: E402 - after the skips
    BUS_CHANNELS,
    LOGGER_NAMES,
    TIE_RODS,
    channel_map_doc,
    write_logger_campaign,
    write_logger_run,
    write_map,
    write_mdf,
)

from nibble_drake.analysis.gap.io.loggers import read_logger, resample  # noqa: E402
from nibble_drake.analysis.gap.io.mapping import load_map, parse_map  # noqa: E402
from nibble_drake.analysis.gap.io.runs import (  # noqa: E402
    Imbalance,
    Run,
    RunFileError,
    load_run,
    load_runs,
    write_run,
)
from nibble_drake.analysis.signals import order_amplitudes  # noqa: E402
from nibble_drake.cli import main  # noqa: E402
from nibble_drake.errors import InputError  # noqa: E402

FS = 1000.0
WHEEL_HZ = 11.3


def _road_run(name="run00", seconds=3.0, noise=0.0, seed=0):
    """A small road run (SI) in the units a campaign logs: order 1 and 2 on every channel."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, 1 / FS)
    theta = 2 * math.pi * WHEEL_HZ * t + 0.4
    channels = {
        "wheel_angle_left": theta,
        "wheel_angle_right": theta + 1.1,
        "sw_angular_acceleration": np.deg2rad(300.0) * np.cos(theta + 0.5)
        + np.deg2rad(30.0) * np.cos(2 * theta - 1.0),
        "sw_angular_rate": np.deg2rad(4.0) * np.cos(theta - 1.07),
        "tie_rod_force_left": 150.0 * np.cos(theta - 2.0) + 12.0 * np.cos(2 * theta),
        "tie_rod_force_right": -90.0 * np.cos(theta - 0.3),
        "knuckle_yaw_rate": np.deg2rad(2.0) * np.cos(theta + 2.2),
    }
    for ch in channels:
        if noise and not ch.startswith("wheel_angle"):
            channels[ch] = channels[ch] + noise * np.std(channels[ch]) * rng.normal(size=t.size)
    units = {"wheel_angle_left": "rad", "wheel_angle_right": "rad",
             "sw_angular_acceleration": "deg/s^2", "sw_angular_rate": "deg/s",
             "tie_rod_force_left": "N", "tie_rod_force_right": "N",
             "knuckle_yaw_rate": "deg/s"}
    return Run(name=name, test="road", sample_rate_hz=FS, time=t, channels=channels,
               units=units, speed_mph=55.0, imbalance=[Imbalance("left", 28.0, 0.0)],
               data_set="logger-test")


def _csv_and_logger(tmp_path, fmt, **kwargs):
    """(the run as read from CSV, the same run as read from the logger file)."""
    csv_dir, log_dir = tmp_path / "csv", tmp_path / fmt
    csv_dir.mkdir()
    log_dir.mkdir()
    csv_run = load_run(write_run(_road_run(), csv_dir / "run00"))
    js = write_logger_run(csv_run, log_dir, fmt, **kwargs)
    cmap = write_map(log_dir / "map.yaml", csv_run.channels)
    return csv_run, load_run(js, load_map(cmap)), js, cmap


def _phasors(run):
    """Order-1 phasor (SI, cosine phase against wheel_angle_left) of every channel."""
    out = {}
    for ch, values in run.channels.items():
        if ch.startswith("wheel_angle"):
            continue
        fit = order_amplitudes(run.time, values, wheel_angle=run.channels["wheel_angle_left"],
                               orders=(1, 2), settle_s=0.5)
        out[ch] = fit[1].amplitude * np.exp(1j * fit[1].phase_rad)
    return out


def _max_rel(a, b):
    return max(abs(a[k] - b[k]) / abs(a[k]) for k in a)


def _one_line_exit_2(argv, capsys, *needles):
    """``main(argv)`` exits 2 with one line on stderr containing every needle."""
    rc = main([*argv, "--json"])
    captured = capsys.readouterr()
    assert rc == 2, captured.err
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


# ---------------------------------------------------------------- same rate: identical
@pytest.mark.parametrize("fmt,kwargs", [("mf4", {}), ("mdf3", {}), ("tdms", {}),
                                        ("tdms", {"time_channel": True}),
                                        ("mf4", {"keep_rate": False})],
                         ids=["mf4", "mdf3", "tdms-waveform", "tdms-time-channel",
                              "mf4-no-rate-key"])
def test_logger_file_reads_like_the_csv(tmp_path, fmt, kwargs):
    csv_run, run, _, _ = _csv_and_logger(tmp_path, fmt, **kwargs)
    assert run.source.suffix == {"mf4": ".mf4", "mdf3": ".mdf", "tdms": ".tdms"}[fmt]
    assert set(run.channels) == set(csv_run.channels)
    assert run.sample_rate_hz == pytest.approx(FS, rel=1e-12)
    assert _max_rel(_phasors(csv_run), _phasors(run)) < 1e-9
    # the wrapped 0-360 deg encoder angle comes back unwrapped, in SI
    np.testing.assert_allclose(run.channels["wheel_angle_left"],
                               csv_run.channels["wheel_angle_left"], rtol=0, atol=1e-9)
    # units as the logger spells them, canonical; the map's sign and unit applied
    assert run.units["sw_angular_acceleration"] == "deg/s^2"
    assert run.units["tie_rod_force_right"] == "N"
    info = run.logger
    assert info["unmapped"] == list(BUS_CHANNELS)
    assert info["channels"]["tie_rod_force_left"] == LOGGER_NAMES["tie_rod_force_left"]
    assert info["resampled"] == []
    assert info["format"].startswith({"mf4": "MDF 4", "mdf3": "MDF 3", "tdms": "TDMS"}[fmt])
    assert run.warnings == []


def test_without_a_map_the_toolkit_names_are_read(tmp_path):
    run = _road_run()
    t = run.time
    write_mdf(tmp_path / "r.mf4", {"fast": (t, [
        ("sw_angular_acceleration", "rad/s^2", run.channels["sw_angular_acceleration"]),
        ("wheel_angle_left", "rad", run.channels["wheel_angle_left"]),
        ("SomethingElse", "V", np.zeros(t.size))])})
    meta = run.metadata()
    del meta["channels"]
    (tmp_path / "r.json").write_text(json.dumps(meta))
    got = load_run(tmp_path / "r.mf4")
    assert set(got.channels) == {"sw_angular_acceleration", "wheel_angle_left"}
    assert got.logger["unmapped"] == ["SomethingElse"] and got.logger["map"] is None


# ---------------------------------------------------------------- several rates
def test_half_rate_tie_rods_are_resampled_onto_the_fast_time_base(tmp_path):
    csv_run, run, _, _ = _csv_and_logger(tmp_path, "mf4", slow=TIE_RODS)
    info = run.logger
    assert info["resampled"] == list(TIE_RODS)
    assert info["rates_hz"]["tie_rod_force_left"] == pytest.approx(FS / 2)
    assert info["time_base"] == LOGGER_NAMES["wheel_angle_left"]
    # the common span: the slow group ends one fast sample earlier; nothing extrapolated
    assert run.time.size == csv_run.time.size - 1
    np.testing.assert_array_equal(run.time, csv_run.time[:-1])
    # channels on the time base are copied exactly; the tie rods interpolated (PCHIP)
    np.testing.assert_array_equal(run.channels["sw_angular_acceleration"],
                                  csv_run.channels["sw_angular_acceleration"][:-1])
    a, b = _phasors(csv_run), _phasors(run)
    assert abs(a["sw_angular_acceleration"] - b["sw_angular_acceleration"]) / \
        abs(a["sw_angular_acceleration"]) < 1e-3  # one sample fewer in the fit
    for ch in TIE_RODS:
        assert abs(a[ch] - b[ch]) / abs(a[ch]) < 1e-4, ch


@pytest.mark.parametrize("fmt", ["mf4", "tdms"])
def test_wheel_angle_never_interpolated_across_its_wrap(tmp_path, fmt):
    # the encoder angle logged wrapped (0-360 deg) at half the rate: unwrapped first
    csv_run, run, _, _ = _csv_and_logger(tmp_path, fmt, slow=("wheel_angle_left",))
    assert "wheel_angle_left" in run.logger["resampled"]
    truth = csv_run.channels["wheel_angle_left"][:run.time.size]
    assert np.max(np.abs(run.channels["wheel_angle_left"] - truth)) < 1e-9  # it is linear
    assert np.all(np.diff(run.channels["wheel_angle_left"]) > 0)


def test_tdms_groups_started_at_different_instants_are_aligned(tmp_path):
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    t = np.arange(0.0, 2.0, 1e-3)
    start = np.datetime64("2024-05-01T10:00:00.000000", "us")
    x = np.cos(2 * math.pi * 10.0 * t)
    with TdmsWriter(str(tmp_path / "r.tdms")) as w:
        w.write_segment([
            GroupObject("A"), GroupObject("B"),
            ChannelObject("A", "SW", x, properties={
                "unit_string": "rad/s^2", "wf_increment": 1e-3, "wf_start_offset": 0.0,
                "wf_start_time": start}),
            # B started 0.25 s later: its first sample is x at t = 0.25 s
            ChannelObject("B", "TR", 5.0 * x[250:], properties={
                "unit_string": "N", "wf_increment": 1e-3, "wf_start_offset": 0.0,
                "wf_start_time": start + np.timedelta64(250, "ms")})])
    cmap = parse_map({"format": "nibble-map/1", "channels": {
        "SW": "sw_angular_acceleration", "TR": "tie_rod_force_left"}})
    data = read_logger(tmp_path / "r.tdms", cmap)
    assert data.time[0] == pytest.approx(0.25, abs=1e-9)
    np.testing.assert_allclose(data.columns["tie_rod_force_left"],
                               5.0 * data.columns["sw_angular_acceleration"], atol=1e-9)


def test_resample_keeps_flat_tops_flat():
    # PCHIP: no overshoot, a clipped channel stays at its clip level (quality checks)
    t_slow = np.arange(0.0, 1.0, 2e-3)
    t_fast = np.arange(0.0, 1.0, 1e-3)
    clipped = np.clip(3.0 * np.sin(2 * math.pi * 7.0 * t_slow), -2.0, 2.0)
    base, cols, resampled, ref = resample({"a": ("A", t_fast, np.sin(t_fast)),
                                           "b": ("B", t_slow, clipped)})
    assert ref == "a" and resampled == ["b"]
    assert cols["b"].max() == 2.0 and cols["b"].min() == -2.0
    assert np.sum(cols["b"] == 2.0) > 2 * np.sum(clipped == 2.0) - 10


# ---------------------------------------------------------------- the metadata and map
def test_declared_channels_are_checked_against_the_file(tmp_path):
    _, run, js, cmap = _csv_and_logger(tmp_path, "mf4")
    meta = json.loads(js.read_text())
    meta["channels"] = dict(run.units)  # as logged: deg, deg/s^2, ...
    meta["channels"]["tie_rod_force_right"] = "N"  # logged unitless: the JSON may give it
    js.write_text(json.dumps(meta))
    doc = channel_map_doc(run.channels)
    del doc["channels"]["TieRod_R_Force"]["unit"]
    plain = tmp_path / "plain.yaml"
    plain.write_text(json.dumps(doc))  # JSON is YAML
    assert load_run(js, load_map(plain)).units == run.units  # agrees: fine
    meta["channels"]["sw_angular_acceleration"] = "rad/s^2"
    js.write_text(json.dumps(meta))
    with pytest.raises(RunFileError, match="contradicts run00.json channels"):
        load_run(js, load_map(cmap))
    del meta["channels"]["sw_angular_acceleration"]
    js.write_text(json.dumps(meta))
    with pytest.raises(RunFileError, match="'sw_angular_acceleration' is in the file but "
                                           "not declared"):
        load_run(js, load_map(cmap))


def test_map_unit_overrides_the_file_with_a_warning(tmp_path):
    t = np.arange(0.0, 1.0, 1e-3)
    write_mdf(tmp_path / "r.mf4", {"fast": (t, [("F", "kN", np.full(t.size, 2.0)),
                                                ("S", "rad/s^2", np.cos(t))])})
    cmap = parse_map({"format": "nibble-map/1", "channels": {
        "F": {"channel": "tie_rod_force_left", "unit": "N", "sign": -1},
        "S": "sw_angular_acceleration"}})
    data = read_logger(tmp_path / "r.mf4", cmap)
    assert data.units["tie_rod_force_left"] == "N"
    np.testing.assert_array_equal(data.columns["tie_rod_force_left"], -2.0)
    assert any("overrides the file's 'kN'" in w for w in data.warnings)


@pytest.mark.parametrize("text,needle", [
    ("format: nibble-map/1\nchannels:\n  A: sw_acceleration\n", "unknown channel"),
    ("format: nibble-map/2\nchannels:\n  A: shaker_force\n", "format: expected nibble-map/1"),
    ("format: nibble-map/1\nchannels:\n  A: {channel: shaker_force, sign: 2}\n",
     "channels.A.sign: expected 1 or -1"),
    ("format: nibble-map/1\nchannels:\n  A: {channel: shaker_force, unit: V}\n",
     "unknown unit 'V' for a force"),
    ("format: nibble-map/1\nchannels:\n  A: shaker_force\n  B: shaker_force\n",
     "is already mapped from 'A'"),
    ("format: nibble-map/1\nchannels:\n  A: shaker_force\n  A: tie_rod_force_left\n",
     "duplicate key 'A'"),
    ("format: nibble-map/1\nchanels:\n  A: shaker_force\n", "unknown key 'chanels'"),
    ("format: nibble-map/1\nchannels: [\n", "not valid YAML at line"),
    ("", "got an empty file"),
])
def test_bad_map_is_one_line_naming_map_and_key(tmp_path, capsys, text, needle):
    js = write_run(_road_run(), tmp_path / "run00")
    (tmp_path / "map.yaml").write_text(text)
    line = _one_line_exit_2(["runs", "check", str(js), "--map", str(tmp_path / "map.yaml")],
                            capsys, needle)
    assert line.startswith("--map ") or "map.yaml" in line


# ---------------------------------------------------------------- bad files: exit 2
def test_truncated_mf4_is_one_line(tmp_path, capsys):
    _, _, js, cmap = _csv_and_logger(tmp_path, "mf4")
    data = js.with_suffix(".mf4")
    raw = data.read_bytes()
    data.write_bytes(raw[:len(raw) // 2])
    _one_line_exit_2(["runs", "check", str(js), "--map", str(cmap)], capsys,
                     "run00.mf4", "not a readable MDF file", "truncated")


def test_truncated_tdms_is_one_line(tmp_path, capsys):
    _, _, js, cmap = _csv_and_logger(tmp_path, "tdms")
    data = js.with_suffix(".tdms")
    raw = data.read_bytes()
    data.write_bytes(raw[:int(len(raw) * 0.7)])
    _one_line_exit_2(["runs", "check", str(js), "--map", str(cmap)], capsys,
                     "run00.tdms", "truncated")


def test_not_an_mdf_file_is_one_line(tmp_path, capsys):
    (tmp_path / "r.mf4").write_bytes(b"hello, not an MDF file\n" * 20)
    (tmp_path / "r.json").write_text(json.dumps({"format": "nibble-run/1", "test": "road",
                                                 "speed_mph": 50}))
    _one_line_exit_2(["runs", "check", str(tmp_path / "r.json")], capsys,
                     "r.mf4", "not a readable MDF file")


@pytest.mark.parametrize("fmt", ["mf4", "tdms"])
def test_channel_without_unit_is_one_line(tmp_path, capsys, fmt):
    _, _, js, _ = _csv_and_logger(tmp_path, fmt)
    cmap = tmp_path / "plain.yaml"  # no unit for TieRod_R_Force, which the file lacks
    cmap.write_text("format: nibble-map/1\nchannels:\n  SW_Acc: sw_angular_acceleration\n"
                    "  TieRod_R_Force: {channel: tie_rod_force_right, sign: -1}\n")
    _one_line_exit_2(["runs", "check", str(js), "--map", str(cmap)], capsys,
                     f"run00.{fmt}", "TieRod_R_Force", "no unit in the file")


def test_unknown_unit_in_the_file_is_one_line_never_a_silent_factor(tmp_path, capsys):
    t = np.arange(0.0, 1.0, 1e-3)
    write_mdf(tmp_path / "r.mf4", {"fast": (t, [("SW_Acc", "V", np.cos(t))])})
    (tmp_path / "r.json").write_text(json.dumps({"format": "nibble-run/1", "test": "road",
                                                 "speed_mph": 50}))
    (tmp_path / "m.yaml").write_text("format: nibble-map/1\nchannels:\n"
                                     "  SW_Acc: sw_angular_acceleration\n")
    _one_line_exit_2(["runs", "check", str(tmp_path / "r.json"), "--map",
                      str(tmp_path / "m.yaml")], capsys,
                     "SW_Acc", "unknown unit 'V' for an angular acceleration")


def test_map_naming_a_missing_channel_is_one_line(tmp_path, capsys):
    _, _, js, _ = _csv_and_logger(tmp_path, "mf4")
    cmap = tmp_path / "typo.yaml"
    cmap.write_text("format: nibble-map/1\nchannels:\n  SW_Accel: sw_angular_acceleration\n")
    _one_line_exit_2(["runs", "check", str(js), "--map", str(cmap)], capsys,
                     "run00.mf4", "'SW_Accel', which is not in the file",
                     "did you mean 'SW_Acc'")
    # optional: true lets a run's file lack it
    cmap.write_text("format: nibble-map/1\nchannels:\n  SW_Acc: sw_angular_acceleration\n"
                    "  Shaker_LoadCell: {channel: shaker_force, optional: true}\n")
    assert set(load_run(js, load_map(cmap)).channels) == {"sw_angular_acceleration"}


def test_missing_library_names_the_extra(tmp_path, monkeypatch):
    _, _, js, cmap = _csv_and_logger(tmp_path, "mf4")
    monkeypatch.setitem(sys.modules, "asammdf", None)  # import asammdf -> ImportError
    with pytest.raises(InputError, match=r'needs asammdf, the optional extra mdf: pip '
                                         r'install -e "\.\[mdf\]"'):
        load_run(js, load_map(cmap))


# ---------------------------------------------------------------- the commands
def test_runs_check_lists_the_unmapped_channels(tmp_path, capsys):
    _, _, js, cmap = _csv_and_logger(tmp_path, "mf4", slow=TIE_RODS)
    assert main(["runs", "check", str(js.parent), "--map", str(cmap), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    (run,) = data["runs"]
    assert run["unmapped_channels"] == list(BUS_CHANNELS)
    assert run["logger"]["resampled"] == list(TIE_RODS)
    assert main(["runs", "check", str(js), "--map", str(cmap)]) == 0
    text = capsys.readouterr().out
    assert "run00.mf4: ok (road, 7 channels" in text
    assert "unmapped logger channels (2): Vehicle_Speed, Battery_Voltage" in text
    assert "resampled onto the time base of WheelAngle_L" in text


def test_runs_orders_with_a_map_matches_the_csv(tmp_path, capsys):
    csv_run, _, js, cmap = _csv_and_logger(tmp_path, "tdms")
    assert main(["runs", "orders", str(csv_run.source), "--json"]) == 0
    a = json.loads(capsys.readouterr().out)["runs"][0]["channels"]
    assert main(["runs", "orders", str(js), "--map", str(cmap), "--json"]) == 0
    b = json.loads(capsys.readouterr().out)["runs"][0]["channels"]
    for ch in a:
        assert b[ch]["order1_amplitude"] == pytest.approx(a[ch]["order1_amplitude"],
                                                          rel=1e-9)


def test_convert_round_trip_and_nothing_left_on_error(tmp_path, capsys):
    src = tmp_path / "src"
    src.mkdir()
    for i in range(2):
        csv_run = load_run(write_run(_road_run(f"run{i:02d}", seed=i, noise=0.05),
                                     tmp_path / f"run{i:02d}"))
        write_logger_run(csv_run, src, "mf4", slow=TIE_RODS)
    cmap = write_map(tmp_path / "map.yaml", csv_run.channels)
    out = tmp_path / "archive"
    assert main(["runs", "convert", str(src), "--map", str(cmap), "--out", str(out),
                 "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["count"] == 2 and res["runs"][0]["unmapped_channels"] == list(BUS_CHANNELS)
    assert sorted(p.name for p in out.iterdir()) == ["run00.csv", "run00.json", "run01.csv",
                                                     "run01.json"]
    direct = load_runs(src, load_map(cmap))
    converted = load_runs(out)  # no map, no extra needed
    for a, b in zip(direct, converted, strict=True):
        np.testing.assert_array_equal(a.time, b.time)
        assert a.units == b.units and a.data_set == b.data_set
        for ch in a.channels:
            np.testing.assert_allclose(b.channels[ch], a.channels[ch], rtol=1e-15,
                                       atol=1e-12)
    # a non-empty --out is refused; a bad run leaves no directory, no temporary files
    _one_line_exit_2(["runs", "convert", str(src), "--map", str(cmap), "--out", str(out)],
                     capsys, "--out", "not empty")
    raw = (src / "run01.mf4").read_bytes()
    (src / "run01.mf4").write_bytes(raw[:len(raw) // 3])
    before = sorted(p.name for p in tmp_path.iterdir())
    _one_line_exit_2(["runs", "convert", str(src), "--map", str(cmap), "--out",
                      str(tmp_path / "new")], capsys, "run01.mf4")
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_diagnose_refuses_a_bad_map_before_any_work(tmp_path, capsys):
    _one_line_exit_2(["diagnose", str(tmp_path), "--map", str(tmp_path / "nope.yaml")],
                     capsys, "--map", "no such file")


# ---------------------------------------------------------------- acceptance (slow)
ACCEPTANCE_EFFECT = "steering_dissipation+strain_gauge_gain"


def _cli(*argv, out=None):
    """Run nibble-drake in a subprocess; its JSON result (written to ``out``)."""
    env = {**os.environ, "NIBBLE_DRAKE_QUIET": "1"}
    p = subprocess.run([sys.executable, "-m", "nibble_drake.cli", *argv, "--json"],
                       capture_output=True, text=True, env=env, timeout=1800)
    assert p.returncode == 0, p.stderr[-2000:]
    if out is not None:
        Path(out).write_text(p.stdout)
    return json.loads(p.stdout)


def _parameters(result):
    return {f"{e}.{k}": v for e, ps in result["parameters"].items() for k, v in ps.items()}


def _location(result):
    """``location`` without ``gaps[*].peak_speed_mph``: a gauge gain's gap is the same at
    every speed, so its peak speed is a tie that rounding (1e-16) breaks either way."""
    loc = json.loads(json.dumps(result["location"]))
    for gap in loc.get("gaps", []):
        gap.pop("peak_speed_mph", None)
    return loc


def _max_param_rel(a, b):
    pa, pb = _parameters(a), _parameters(b)
    assert set(pa) == set(pb)
    return max(abs(pa[k] - pb[k]) / abs(pa[k]) for k in pa)


@pytest.fixture(scope="module")
def acceptance(tmp_path_factory):
    """synth-measured (seed 7) as CSV, MF4 and TDMS (same rate and half-rate tie rods),
    the MF4 converted back to nibble-run/1; ``diagnose`` on each (two at a time)."""
    root = tmp_path_factory.mktemp("acceptance")
    _cli("synth-measured", "--effect", ACCEPTANCE_EFFECT, "--seed", "7", "--out",
         str(root / "csv"))
    sets = {"csv": (root / "csv", None)}
    for fmt in ("mf4", "tdms"):
        for slow, label in (((), fmt), (TIE_RODS, f"{fmt}_half")):
            sets[label] = (root / label, write_logger_campaign(root / "csv", root / label,
                                                               fmt, slow=slow))
    _cli("runs", "convert", str(root / "mf4"), "--map", str(sets["mf4"][1]), "--out",
         str(root / "converted"))
    sets["converted"] = (root / "converted", None)

    def diagnose(label):
        directory, cmap = sets[label]
        extra = [] if cmap is None else ["--map", str(cmap)]
        return label, _cli("diagnose", str(directory), *extra,
                           out=root / f"{label}.diagnosis.json")

    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(pool.map(diagnose, list(sets)))


@pytest.mark.slow
@pytest.mark.parametrize("label", ["mf4", "tdms"])
def test_acceptance_logger_files_diagnose_like_the_csv(acceptance, label):
    a, b = acceptance["csv"], acceptance[label]
    assert a["effects"] == ["strain_gauge_gain", "steering_dissipation"]
    assert b["effects"] == a["effects"]
    assert _max_param_rel(a, b) < 1e-6
    assert b["gap_before"] == a["gap_before"] and b["gap_after"] == a["gap_after"]
    assert _location(b) == _location(a)


@pytest.mark.slow
@pytest.mark.parametrize("label", ["mf4_half", "tdms_half"])
def test_acceptance_half_rate_tie_rods(acceptance, label):
    a, b = acceptance["csv"], acceptance[label]
    assert b["effects"] == a["effects"]
    assert _max_param_rel(a, b) < 0.01


@pytest.mark.slow
def test_acceptance_convert_round_trip(acceptance):
    a, b = acceptance["mf4"], acceptance["converted"]
    assert b["effects"] == a["effects"]
    assert _max_param_rel(a, b) < 1e-9
    assert b["gap_before"] == a["gap_before"] and b["gap_after"] == a["gap_after"]
