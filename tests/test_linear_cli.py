"""``nibble-drake modes | frf | campbell``: JSON contract and input errors."""

import json
import subprocess
import sys

import numpy as np
import pytest


def run(*argv):
    p = subprocess.run([sys.executable, "-m", "nibble_drake.cli", *argv],
                       capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


def test_modes_json(tmp_path):
    rc, out, _ = run("modes", "--speed-mph", "75", "--json", "--out", str(tmp_path))
    assert rc == 0
    data = json.loads(out)
    assert data["modes"]
    for m in data["modes"]:
        assert {"frequency_hz", "damping_ratio", "label", "energy_fractions"} <= set(m)
        assert set(m["energy_fractions"]) == {"tire", "suspension", "steering", "friction"}
    assert any(m["is_penalty"] for m in data["modes"])
    # the friction at the 28 g amplitude softens the steering mode below its stuck value
    assert data["steering_mode"]["frequency_hz"] < data["stuck_steering_mode"]["frequency_hz"]
    assert (tmp_path / "modes.csv").exists()


def test_frf_json_and_peak():
    rc, out, _ = run("frf", "--input", "tie_rod_force", "--output", "sw_accel",
                     "--freq-hz", "1:30:0.05", "--json")
    assert rc == 0
    data = json.loads(out)
    assert set(("frequencies_hz", "magnitude", "phase_deg", "units")) <= set(data)
    f = np.array(data["frequencies_hz"])
    assert f.size == 581 and f[0] == 1.0 and f[-1] == pytest.approx(30.0)
    assert data["units"] == "rad/s^2 / N"
    assert len(data["magnitude"]) == f.size == len(data["phase_deg"])


def test_campbell_json_crossings():
    rc, out, _ = run("campbell", "--speeds-mph", "60:90:10", "--json")
    assert rc == 0
    data = json.loads(out)
    assert data["crossings"]
    for c in data["crossings"]:
        assert {"mode", "order", "speed_mph", "frequency_hz"} <= set(c)
        assert 60.0 <= c["speed_mph"] <= 90.0


@pytest.mark.parametrize("argv,option", [
    (("frf", "--input", "torque", "--output", "sw_accel"), "--input"),
    (("frf", "--input", "tie_rod_force", "--output", "sw_jerk"), "--output"),
    (("frf", "--input", "tie_rod_force", "--output", "sw_accel", "--freq-hz", "5:1:1"),
     "--freq-hz"),
    (("modes", "--speed-mph", "fast"), "--speed-mph"),
    (("campbell", "--speeds-mph", "50"), "--speeds-mph"),
])
def test_bad_input_exits_2_with_one_line(argv, option):
    rc, out, err = run(*argv, "--json")
    assert rc == 2
    assert out == ""
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("INFO")]
    assert len(lines) == 1 and option in lines[0]
