"""The nibble-run/1 measured-data format: round trips, units, every error rule."""

import json
import math

import numpy as np
import pytest
from scipy import io as sio

from nibble_drake.analysis.gap.io.runs import (
    CHANNELS,
    FORMAT,
    Imbalance,
    Run,
    RunFileError,
    Shaker,
    load_run,
    load_runs,
    normalise_unit,
    write_run,
)
from nibble_drake.errors import InputError

RATE = 500.0


def _meta(**changes):
    meta = {
        "format": FORMAT,
        "test": "road",
        "speed_mph": 75,
        "imbalance": [{"wheel": "left", "mass_g": 28.0, "angle_deg": 90.0}],
        "sample_rate_hz": RATE,
        "channels": {"sw_angular_acceleration": "deg/s^2", "tie_rod_force_left": "lbf",
                     "wheel_angle_left": "rad"},
        "vehicle": "2004 Ford F-150",
        "notes": "hand-written test run",
    }
    for key, value in changes.items():
        if value is _DROP:
            meta.pop(key, None)
        else:
            meta[key] = value
    return meta


_DROP = object()


def _table(n=200):
    t = np.arange(n) / RATE
    return t, {"sw_angular_acceleration": 300.0 * np.cos(2 * math.pi * 13.8 * t),
               "tie_rod_force_left": 20.0 * np.sin(2 * math.pi * 13.8 * t),
               "wheel_angle_left": 2 * math.pi * 13.8 * t}


def _csv_text(t, cols, header=None):
    names = list(cols)
    header = header or ",".join(["time_s", *names])
    rows = [",".join(repr(float(v)) for v in [t[i], *(cols[n][i] for n in names)])
            for i in range(t.size)]
    return header + "\n" + "\n".join(rows) + "\n"


def _write(tmp_path, meta=None, csv_text=None, name="run1"):
    meta = _meta() if meta is None else meta
    if csv_text is None:
        csv_text = _csv_text(*_table())
    (tmp_path / f"{name}.json").write_text(meta if isinstance(meta, str) else json.dumps(meta))
    (tmp_path / f"{name}.csv").write_text(csv_text)
    return tmp_path / f"{name}.json"


# ------------------------------------------------------------------ good runs
def test_load_hand_written_run_converts_to_si(tmp_path):
    path = _write(tmp_path)
    run = load_run(path)
    t, cols = _table()
    assert run.name == "run1" and run.test == "road" and run.speed_mph == 75
    assert run.speed_mps == pytest.approx(75 * 0.44704)
    assert run.imbalance == [Imbalance("left", 28.0, 90.0)]
    assert run.imbalance[0].mass_kg == pytest.approx(0.028)
    assert run.imbalance[0].angle_rad == pytest.approx(math.pi / 2)
    np.testing.assert_allclose(run.time, t)
    np.testing.assert_allclose(run.channel("sw_angular_acceleration"),
                               np.deg2rad(cols["sw_angular_acceleration"]), rtol=1e-15)
    np.testing.assert_allclose(run.channel("tie_rod_force_left"),
                               4.4482216152605 * cols["tie_rod_force_left"], rtol=1e-15)
    assert run.vehicle == "2004 Ford F-150" and run.notes == "hand-written test run"
    assert run.warnings == []
    # the same run, opened through its data file
    assert load_run(tmp_path / "run1.csv").name == "run1"
    with pytest.raises(RunFileError, match="no channel 'shaker_force'"):
        run.channel("shaker_force")


@pytest.mark.parametrize("fmt", ["csv", "mat"])
def test_round_trip_write_load(tmp_path, fmt):
    t = np.arange(1000) / 1000.0
    rng = np.random.default_rng(0)
    channels = {name: rng.normal(size=t.size) for name in CHANNELS}
    channels["wheel_angle_left"] = 80.0 * t + 0.1 * channels["wheel_angle_left"]
    channels["wheel_angle_right"] = 81.0 * t
    channels["shaker_force"] = 50.0 * np.cos(2 * math.pi * 14.0 * t + channels["shaker_force"])
    units = {"sw_angular_acceleration": "deg/s^2", "sw_angular_rate": "deg/s",
             "tie_rod_force_right": "kN", "rack_acceleration": "g",
             "wheel_angle_right": "deg"}
    run = Run(name="all", test="modal", sample_rate_hz=1000.0, time=t, channels=channels,
              units=dict(units), shaker=Shaker(50.0, 14.0),
              imbalance=[Imbalance("right", 10.0, -45.0)], notes="round trip",
              vehicle={"steering": {"sw_inertia": 0.07}})
    js = write_run(run, tmp_path / "all", data_format=fmt)
    assert js == tmp_path / "all.json"
    assert (tmp_path / f"all.{fmt}").exists()
    back = load_run(js)
    assert back.test == "modal" and back.shaker == Shaker(50.0, 14.0)
    assert back.speed_mph is None and back.imbalance == run.imbalance
    assert back.vehicle == run.vehicle and back.notes == "round trip"
    for name in CHANNELS:
        np.testing.assert_allclose(back.channels[name], channels[name], rtol=1e-14,
                                   atol=1e-300)
        assert back.units[name] == units.get(name, run.units[name])
    meta = json.loads(js.read_text())
    assert meta["channels"]["rack_acceleration"] == "g"
    assert meta["channels"]["uca_acceleration_x"] == "m/s^2"  # SI default
    # no temporary files left behind
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["all.json", f"all.{fmt}"])


def test_writing_other_format_removes_stale_data_file(tmp_path):
    t, cols = _table()
    run = Run(name="x", test="shop", sample_rate_hz=RATE, time=t, channels=cols, speed_mph=70)
    write_run(run, tmp_path / "x.csv")
    write_run(run, tmp_path / "x.mat")
    assert not (tmp_path / "x.csv").exists()
    assert load_run(tmp_path / "x.json").source.suffix == ".mat"


def test_tolerant_reader(tmp_path):
    t, cols = _table()
    # other column order, quoted header names, CRLF, BOM, comments, blank lines,
    # trailing commas, unit spellings, numbers as strings, unknown metadata keys,
    # wheel case
    names = ["wheel_angle_left", "tie_rod_force_left", "sw_angular_acceleration"]
    header = '"wheel_angle_left", tie_rod_force_left ,time_s,sw_angular_acceleration'
    rows = [",".join(repr(float(v)) for v in
                     [cols[names[0]][i], cols[names[1]][i], t[i], cols[names[2]][i]])
            for i in range(t.size)]
    text = "# exported by hand\r\n" + header + ",\r\n\r\n" + ",\r\n".join(rows) + ",\r\n"
    meta = _meta(speed_mph="75", test="Road",
                 imbalance=[{"wheel": "LEFT", "mass_g": "28", "angle_deg": 0, "side": 1}],
                 channels={"sw_angular_acceleration": "°/s²", "tie_rod_force_left": "LBF",
                           "wheel_angle_left": "radians"},
                 operator="A. N. Other")
    (tmp_path / "r.json").write_bytes(b"\xef\xbb\xbf" + json.dumps(meta).encode())
    (tmp_path / "r.csv").write_text(text)
    run = load_run(tmp_path / "r.json")
    assert run.test == "road" and run.speed_mph == 75 and run.imbalance[0].wheel == "left"
    np.testing.assert_allclose(run.channels["sw_angular_acceleration"],
                               np.deg2rad(cols["sw_angular_acceleration"]))
    assert run.extra == {"operator": "A. N. Other"}
    assert any("operator" in w for w in run.warnings)
    assert any("side" in w for w in run.warnings)


@pytest.mark.parametrize("spelling,expected", [
    ("deg/s^2", "deg/s^2"), ("Deg/Sec²", "deg/s^2"), ("deg/s/s", "deg/s^2"),
    ("deg s^-2", "deg/s^2"), ("m/s2", "m/s^2"), ("m/s**2", "m/s^2"), ("°/s", "deg/s"),
    ("degrees", "deg"), ("kN", "kn"), ("Newton", "n"),
])
def test_unit_spellings(spelling, expected):
    assert normalise_unit(spelling) == expected


def test_mat_controldesk_like_and_struct(tmp_path):
    t, cols = _table()
    meta = _meta()
    (tmp_path / "flat.json").write_text(json.dumps(meta))
    sio.savemat(tmp_path / "flat.mat", {"Time": t[None, :],  # row vector, other name
                                        **{k: v[:, None] for k, v in cols.items()}})
    flat = load_run(tmp_path / "flat.mat")
    np.testing.assert_allclose(flat.time, t)
    # ControlDesk recorder struct: X.Data time, Y(k).Name / Y(k).Data
    y = np.zeros((1, len(cols)), dtype=[("Name", object), ("Data", object)])
    for i, (k, v) in enumerate(cols.items()):
        y[0, i] = (f"Model Root/Sensors/{k}", v)
    x = np.zeros((1, 1), dtype=[("Name", object), ("Data", object)])
    x[0, 0] = ("Time", t)
    rec = {"X": x, "Y": y}
    (tmp_path / "cd.json").write_text(json.dumps(meta))
    sio.savemat(tmp_path / "cd.mat", {"exp_001": rec})
    cd = load_run(tmp_path / "cd.json")
    np.testing.assert_allclose(cd.channels["tie_rod_force_left"],
                               flat.channels["tie_rod_force_left"])


def test_load_runs_directories_and_files(tmp_path):
    _write(tmp_path, name="a")
    _write(tmp_path, name="b")
    (tmp_path / "report.json").write_text(json.dumps({"kind": "report"}))  # skipped
    runs = load_runs(tmp_path)
    assert [r.name for r in runs] == ["a", "b"]
    assert [r.name for r in load_runs([tmp_path / "b.csv", tmp_path])] == ["b", "a"]
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(RunFileError, match="no measured runs"):
        load_runs(empty)


# ----------------------------------------------------------------- bad runs
_BAD_META = [
    (_meta(format=_DROP), "missing key 'format'"),
    (_meta(format="nibble-run/2"), "unknown version"),
    (_meta(format="csv"), "format: expected"),
    (_meta(test="track"), "test: expected one of"),
    (_meta(test=_DROP), "missing key 'test'"),
    (_meta(speed_mph=_DROP), "missing key 'speed_mph'"),
    (_meta(speed_mph=-5), "speed_mph: expected a value > 0"),
    (_meta(speed_mph="fast"), "speed_mph: expected a number"),
    (_meta(speed_mph=True), "speed_mph: expected a number"),
    (_meta(test="modal"), "missing key 'shaker'"),
    (_meta(test="modal", shaker={"frequency_hz": 14}), "shaker: missing key"),
    (_meta(test="modal", shaker={"force_amplitude_N": 0, "frequency_hz": 14}),
     "force_amplitude_N: expected a value > 0"),
    (_meta(test="modal", shaker=[1, 2]), "shaker: expected a JSON object"),
    (_meta(imbalance=[{"wheel": "front", "mass_g": 1, "angle_deg": 0}]),
     r"imbalance\[0\].wheel: expected"),
    (_meta(imbalance=[{"wheel": "left", "mass_g": -1, "angle_deg": 0}]),
     r"imbalance\[0\].mass_g: expected a value >= 0"),
    (_meta(imbalance=[{"wheel": "left", "mass_g": 1}]), "missing key 'angle_deg'"),
    (_meta(imbalance={"wheel": "left"}), "imbalance: expected a list"),
    (_meta(imbalance=["left"]), "imbalance\\[0\\]: expected a JSON object"),
    (_meta(sample_rate_hz=_DROP), "missing key 'sample_rate_hz'"),
    (_meta(sample_rate_hz=0), "sample_rate_hz: expected a value > 0"),
    (_meta(sample_rate_hz=RATE * 1.02), "contradicts the time column"),
    (_meta(channels=_DROP), "missing key 'channels'"),
    (_meta(channels={}), "at least one channel"),
    (_meta(channels={"sw_angular_accel": "deg/s^2"}), "unknown channel .*did you mean"),
    (_meta(channels={**_meta()["channels"], "tie_rod_force_left": "furlongs"}),
     "unknown unit 'furlongs' for a force"),
    (_meta(channels={**_meta()["channels"], "tie_rod_force_left": "deg/s"}),
     "unknown unit 'deg/s' for a force"),
    (_meta(channels={**_meta()["channels"], "tie_rod_force_left": 3}),
     "expected a unit string"),
    (_meta(channels={**_meta()["channels"], "shaker_force": "N"}),
     "'shaker_force' declared in run1.json is missing"),
    (_meta(channels={"sw_angular_acceleration": "deg/s^2", "wheel_angle_left": "rad"}),
     "'tie_rod_force_left' is in the data but not declared"),
    (_meta(vehicle=3), "vehicle: expected a string"),
    ("[1, 2]", "expected a JSON object at the top level"),
    ("{\"format\": ", "not valid JSON"),
    ("{\"format\": \"nibble-run/1\", \"format\": \"nibble-run/1\"}", "duplicate key"),
    (json.dumps(_meta()).replace("75", "NaN"), "not valid JSON"),
]


@pytest.mark.parametrize("meta,message", _BAD_META)
def test_bad_metadata(tmp_path, meta, message):
    path = _write(tmp_path, meta=meta)
    with pytest.raises(RunFileError, match=message) as err:
        load_run(path)
    assert str(path.name) in str(err.value) or "run1.csv" in str(err.value)
    assert isinstance(err.value, InputError) and "\n" not in str(err.value)


def _bad_csv(kind):
    t, cols = _table(50)
    text = _csv_text(t, cols)
    lines = text.splitlines()
    if kind == "no time":
        return text.replace("time_s", "clock")
    if kind == "not increasing":
        lines[10], lines[11] = lines[11], lines[10]
        return "\n".join(lines)
    if kind == "repeated time":
        lines[11] = lines[10]
        return "\n".join(lines)
    if kind == "nan":
        return text.replace(lines[20], lines[20].rsplit(",", 1)[0] + ",nan")
    if kind == "inf":
        return text.replace(lines[20], lines[20].rsplit(",", 1)[0] + ",inf")
    if kind == "empty cell":
        return text.replace(lines[20], lines[20].rsplit(",", 1)[0] + ",")
    if kind == "text cell":
        return text.replace(lines[20], lines[20].rsplit(",", 1)[0] + ",abc")
    if kind == "short row":
        return text.replace(lines[20], lines[20].rsplit(",", 1)[0])
    if kind == "unknown channel":
        return text.replace("wheel_angle_left", "wheel_angle_middle")
    if kind == "duplicate column":
        return text.replace("wheel_angle_left", "tie_rod_force_left")
    if kind == "header only":
        return lines[0] + "\n"
    if kind == "empty":
        return ""
    if kind == "one row":
        return "\n".join(lines[:2])
    if kind == "binary":
        return "time_s\x00\x01\x02"
    raise AssertionError(kind)


@pytest.mark.parametrize("kind,message", [
    ("no time", "no time column"),
    ("not increasing", "not strictly increasing at line 12"),
    ("repeated time", "not strictly increasing"),
    ("nan", "'wheel_angle_left': NaN or inf at line 21"),
    ("inf", "NaN or inf at line 21"),
    ("empty cell", "line 21, column 'wheel_angle_left': empty value"),
    ("text cell", "line 21, column 'wheel_angle_left': not a number"),
    ("short row", "line 21: expected 4 values"),
    ("unknown channel", "unknown channel 'wheel_angle_middle'"),
    ("duplicate column", "appears twice"),
    ("header only", "no data rows"),
    ("empty", "empty file"),
    ("one row", "at least 2 samples"),
    ("binary", "not a text CSV"),
])
def test_bad_csv(tmp_path, kind, message):
    path = _write(tmp_path, csv_text=_bad_csv(kind))
    with pytest.raises(RunFileError, match=message) as err:
        load_run(path)
    assert "run1.csv" in str(err.value)


def test_bad_mat_files(tmp_path):
    meta = json.dumps(_meta())
    t, cols = _table()
    cases = {
        "notmat": (b"this is not a mat file" * 10, "not a readable MATLAB"),
        "notime": ({k: v for k, v in cols.items()}, "no time variable"),
        "twotime": ({"time": t, "t": t, **cols}, "more than one time variable"),
        "short": ({"time_s": t, **cols, "tie_rod_force_left": t[:-3]}, "has 197 samples"),
        "matrix": ({"time_s": t, **cols, "tie_rod_force_left": np.ones((4, 50))},
                   "not a vector"),
        "text": ({"time_s": t, **cols, "tie_rod_force_left": "abc"}, "not a real numeric"),
        "unknown": ({"time_s": t, **cols, "speed": t}, "unknown channel 'speed'"),
    }
    for name, (content, message) in cases.items():
        (tmp_path / f"{name}.json").write_text(meta)
        if isinstance(content, bytes):
            (tmp_path / f"{name}.mat").write_bytes(content)
        else:
            sio.savemat(tmp_path / f"{name}.mat", content)
        with pytest.raises(RunFileError, match=message):
            load_run(tmp_path / f"{name}.json")


def test_wrapped_wheel_angle_is_rejected(tmp_path):
    t, cols = _table()
    cols["wheel_angle_left"] = np.mod(cols["wheel_angle_left"], 2 * math.pi)  # 0..2 pi saw
    path = _write(tmp_path, csv_text=_csv_text(t, cols))
    with pytest.raises(RunFileError, match="'wheel_angle_left': jumps by more than half a "
                                           "revolution at line"):
        load_run(path)


@pytest.mark.parametrize("stated_hz,ok", [(14.0, True), (14.1, True), (20.0, False)])
def test_shaker_frequency_must_match_shaker_force(tmp_path, stated_hz, ok):
    t = np.arange(0.0, 2.0, 1 / RATE)
    rng = np.random.default_rng(0)
    force = 80.0 * np.cos(2 * math.pi * 14.0 * t) + rng.normal(0, 5.0, t.size) + 3.0
    meta = _meta(test="modal", speed_mph=_DROP, channels={"shaker_force": "N"},
                 shaker={"force_amplitude_N": 80, "frequency_hz": stated_hz})
    path = _write(tmp_path, meta=meta, csv_text=_csv_text(t, {"shaker_force": force}))
    if ok:
        assert load_run(path).shaker.frequency_hz == stated_hz
    else:
        with pytest.raises(RunFileError, match="shaker.frequency_hz 20 in run1.json "
                                               "contradicts the shaker_force"):
            load_run(path)


def test_bad_paths(tmp_path):
    with pytest.raises(RunFileError, match="no such file"):
        load_run(tmp_path / "missing.json")
    (tmp_path / "lonely.json").write_text(json.dumps(_meta()))
    with pytest.raises(RunFileError, match="no data file"):
        load_run(tmp_path / "lonely.json")
    (tmp_path / "orphan.csv").write_text(_csv_text(*_table()))
    with pytest.raises(RunFileError, match="no metadata file orphan.json"):
        load_run(tmp_path / "orphan.csv")
    with pytest.raises(RunFileError, match="is a directory"):
        load_run(tmp_path)


def test_write_rejects_bad_runs(tmp_path):
    t, cols = _table()
    with pytest.raises(InputError, match="unknown channel"):
        write_run(Run("x", "road", RATE, t, {"speed": t}, speed_mph=1), tmp_path / "x")
    with pytest.raises(InputError, match="strictly increasing"):
        write_run(Run("x", "road", RATE, t[::-1], cols, speed_mph=1), tmp_path / "x")
    with pytest.raises(InputError, match="has 10 samples"):
        write_run(Run("x", "road", RATE, t, {"shaker_force": t[:10]}), tmp_path / "x")
    with pytest.raises(InputError, match="no such directory"):
        write_run(Run("x", "road", RATE, t, cols), tmp_path / "nodir" / "x")
    assert list(tmp_path.iterdir()) == []
