"""``nibble-drake runs check|orders`` and the measured-data documentation."""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from nibble_drake.analysis.gap.io.runs import CHANNELS, UNITS, Imbalance, Run, Shaker, write_run
from nibble_drake.cli import main
from nibble_drake.params import TireParams
from nibble_drake.systems.sensors import apply_sensor, frequency_response
from nibble_drake.units import mph_to_mps, wheel_frequency_hz

DOC = Path(__file__).resolve().parents[1] / "docs" / "measured-data.md"
FS = 1000.0


def _road_run(tmp_path, *, with_angle, name="road"):
    t = np.arange(0.0, 6.0, 1 / FS)
    wheel_hz = wheel_frequency_hz(mph_to_mps(75.0), TireParams().rolling_radius)
    theta = 2 * math.pi * wheel_hz * t + 0.3
    channels = {"sw_angular_acceleration": np.deg2rad(350.0) * np.cos(theta + 0.5)
                + np.deg2rad(40.0) * np.cos(2 * theta - 1.0),
                "tie_rod_force_left": 120.0 * np.cos(theta - 2.0)}
    if with_angle:
        channels["wheel_angle_left"] = theta
    run = Run(name=name, test="road", sample_rate_hz=FS, time=t, channels=channels,
              units={"sw_angular_acceleration": "deg/s^2", "wheel_angle_left": "deg"},
              speed_mph=75.0, imbalance=[Imbalance("left", 28.0, 0.0)])
    return write_run(run, tmp_path / name)


@pytest.mark.parametrize("with_angle", [True, False])
def test_orders_command_recovers_amplitudes_and_phases(tmp_path, capsys, with_angle):
    js = _road_run(tmp_path, with_angle=with_angle)
    assert main(["runs", "orders", str(js), "--settle-s", "1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    (run,) = data["runs"]
    sw = run["channels"]["sw_angular_acceleration"]
    assert sw["unit"] == "rad/s^2"
    assert sw["order1_amplitude"] == pytest.approx(np.deg2rad(350.0), rel=1e-6)
    assert sw["order2_amplitude"] == pytest.approx(np.deg2rad(40.0), rel=1e-5)
    tr = run["channels"]["tie_rod_force_left"]
    assert tr["order1_amplitude"] == pytest.approx(120.0, rel=1e-6)
    # phase relative to wheel angle 0: the angle channel starts at 0.3 rad, the
    # time reference (speed only) at t = 0
    expected = 0.5 if with_angle else 0.8
    assert (sw["order1_phase_deg"] - math.degrees(expected) + 180) % 360 - 180 \
        == pytest.approx(0.0, abs=1e-3)
    assert run["method"] == ("angle" if with_angle else "time")


def test_orders_command_modal_uses_shaker_frequency(tmp_path, capsys):
    t = np.arange(0.0, 4.0, 1 / FS)
    force = 100.0 * np.cos(2 * math.pi * 14.0 * t)
    # what a strain gauge would log: filtered by the 2nd-order 50 Hz low pass
    gauge = apply_sensor(t, 0.8 * force, "strain_gauge")
    run = Run(name="modal", test="modal", sample_rate_hz=FS, time=t,
              channels={"shaker_force": force, "tie_rod_force_left": gauge},
              shaker=Shaker(100.0, 14.0))
    js = write_run(run, tmp_path / "modal.json")
    assert main(["runs", "orders", str(js), "--settle-s", "0.5", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)["runs"][0]
    assert data["method"] == "shaker"
    h = frequency_response("strain_gauge", None, [14.0])[0]
    assert data["channels"]["shaker_force"]["amplitude"] == pytest.approx(100.0, rel=1e-9)
    assert data["channels"]["tie_rod_force_left"]["amplitude"] == \
        pytest.approx(80.0 * abs(h), rel=1e-6)
    assert data["channels"]["tie_rod_force_left"]["phase_deg"] == \
        pytest.approx(np.angle(h, deg=True), abs=1e-4)


def test_check_command_json_and_human(tmp_path, capsys):
    _road_run(tmp_path, with_angle=True, name="a")
    _road_run(tmp_path, with_angle=False, name="b")
    assert main(["runs", "check", str(tmp_path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["ok"] is True and data["count"] == 2
    assert data["runs"][0]["channels"]["wheel_angle_left"] == "deg"
    assert data["runs"][1]["samples"] == 6000
    assert main(["runs", "check", str(tmp_path / "a.csv")]) == 0
    assert "a.csv: ok (road, 3 channels" in capsys.readouterr().out


def test_bad_run_exits_2_with_one_line_naming_the_file(tmp_path):
    js = _road_run(tmp_path, with_angle=False)
    meta = json.loads(js.read_text())
    meta["sample_rate_hz"] = 2000
    js.write_text(json.dumps(meta))
    p = subprocess.run([sys.executable, "-m", "nibble_drake.cli", "runs", "check", str(js),
                        "--json"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "road.csv" in lines[0] and "sample_rate_hz" in lines[0]
    assert "Traceback" not in p.stderr


def test_bad_settle_option(tmp_path, capsys):
    js = _road_run(tmp_path, with_angle=False)
    assert main(["runs", "orders", str(js), "--settle-s", "-1"]) == 2
    assert main(["runs", "orders", str(js), "--settle-s", "100"]) == 2
    err = capsys.readouterr().err
    assert "--settle-s" in err and "settle_s" in err and "road.csv" in err


# ------------------------------------------------------------ the document
def test_doc_lists_every_channel_and_unit():
    text = DOC.read_text()
    for name in CHANNELS:
        assert f"`{name}`" in text, name
    table = text.split("| quantity | accepted units")[1].split("\n\n")[0]
    for dim, units in UNITS.items():
        if dim == "length":  # no channel has a length (yet)
            continue
        row = next(line for line in table.splitlines()
                   if line.startswith(f"| {dim.replace('_', ' ')} |"))
        for unit in units:
            assert re.search(rf"`{re.escape(unit)}`", row, re.I), (dim, unit)


def test_doc_worked_example_loads(tmp_path):
    text = DOC.read_text()
    example = text.split("## 5. Worked example")[1]
    meta = json.loads(example.split("```json")[1].split("```")[0])
    csv_block = example.split("`road_75mph_left28g.csv`")[1].split("```")[1]
    header = csv_block.strip().splitlines()[0]
    names = header.split(",")[1:]
    assert set(names) == set(meta["channels"])
    t = np.arange(0.0, 1.0, 1 / meta["sample_rate_hz"])
    rows = [",".join([repr(float(ti))] + ["0.5"] * len(names)) for ti in t]
    (tmp_path / "road_75mph_left28g.json").write_text(json.dumps(meta))
    (tmp_path / "road_75mph_left28g.csv").write_text(header + "\n" + "\n".join(rows))
    from nibble_drake.analysis.gap.io.runs import load_run

    run = load_run(tmp_path / "road_75mph_left28g.json")
    assert run.channels["sw_angular_acceleration"][0] == pytest.approx(np.deg2rad(0.5))
    assert run.imbalance[0].mass_g == 28
