"""``nibble-drake tire-hsu``: the JSON contract, sweeps, plots and bad input."""

import json
import subprocess
import sys

import pytest

from nibble_drake.cli import main


def run(*argv):
    p = subprocess.run([sys.executable, "-m", "nibble_drake.cli", *argv],
                       capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


def test_tire_hsu_single_speed_json_contract():
    rc, out, err = run("tire-hsu", "--speed-mph", "75", "--imbalance-g", "28", "--json")
    assert rc == 0, err
    data = json.loads(out)  # exactly one JSON object on stdout
    for key in ("speed_mph", "t1h_N", "r1h_N", "t2h_N", "r2h_N"):
        assert isinstance(data[key], float)
    assert data["speed_mph"] == 75.0
    omega = 75 * 0.44704 / 0.38195
    assert data["t1h_N"] == pytest.approx(0.028 * 0.2286 * omega ** 2, rel=1e-2)
    assert data["r1h_N"] == pytest.approx(data["t1h_N"], rel=1e-2)
    assert data["t2h_N"] < 1e-3 * data["t1h_N"]


def test_tire_hsu_sweep_gives_lists_and_plots(tmp_path, capsys):
    rc = main(["tire-hsu", "--speeds-mph", "70:80:10", "--tread-imbalance-g", "20",
               "--runout-mm", "0.3", "--json", "--out", str(tmp_path)])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert data["speed_mph"] == [70.0, 80.0]
    for key in ("t1h_N", "r1h_N", "t2h_N", "r2h_N"):
        assert isinstance(data[key], list) and len(data[key]) == 2
    assert all(t > 0 for t in data["t1h_N"])
    assert data["t1h_N"][1] > data["t1h_N"][0]  # the tread mass grows with speed
    assert (tmp_path / "tire_hsu.png").stat().st_size > 1000
    assert (tmp_path / "tire_hsu.csv").read_text().count("\n") == 3


def test_tire_hsu_split_reports_each_source(capsys):
    rc = main(["tire-hsu", "--speed-mph", "75", "--imbalance-g", "20", "--runout-mm", "0.5",
               "--split", "--json"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    parts = data["contributions"]
    omega = 75 * 0.44704 / 0.38195
    assert parts["rim_mass"]["t1h_N"] == pytest.approx(0.020 * 0.2286 * omega ** 2, rel=1e-3)
    assert parts["tread_mass"]["t1h_N"] == pytest.approx(0.0, abs=1e-9)
    assert parts["runout"]["r1h_N"] > 10.0


@pytest.mark.parametrize("argv,option", [
    (["--speed-mph", "-5"], "--speed-mph"),
    (["--speed-mph", "fast"], "--speed-mph"),
    (["--speed-mph", "75", "--imbalance-g", "-3"], "--imbalance-g"),
    (["--speed-mph", "75", "--runout-mm", "abc"], "--runout-mm"),
    (["--speeds-mph", "20:10:5"], "--speeds-mph"),
    (["--speed-mph", "75", "--stiffness-variation-2h", "1.5"], "--stiffness-variation-2h"),
])
def test_tire_hsu_bad_input_is_one_line_exit_2(argv, option):
    rc, out, err = run("tire-hsu", *argv, "--json")
    assert rc == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and option in lines[0] and "Traceback" not in err


def test_tire_hsu_needs_exactly_one_speed_option():
    rc, _, err = run("tire-hsu", "--speed-mph", "70", "--speeds-mph", "60,70")
    assert rc == 2 and "Traceback" not in err
    rc, _, err = run("tire-hsu")
    assert rc == 2 and "Traceback" not in err
