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
    # The peak: the grid's largest magnitude ...
    peak, mag = data["peak"], np.array(data["magnitude"])
    k = int(np.argmax(mag))
    assert peak["frequency_hz"] == f[k] and peak["magnitude"] == mag[k]
    # ... against an independent path: the same linearised corner (75 mph, stuck) by modal
    # superposition H(s) = sum_i C v_i (w_i^T B) / (s - lambda_i) + D, on a 0.5 mHz grid.
    import math

    from nibble_drake.analysis.linear import vehicle as vl
    from nibble_drake.units import mph_to_mps
    from nibble_drake.vehicle import load_vehicle

    vlm = vl.linearize_vehicle(load_vehicle(), model="corner", speed=mph_to_mps(75.0))
    A, B, C, D = vlm.matrices(peak["frequency_hz"])
    i, o = vlm.base.input_index("tie_rod_force"), vlm.base.output_index("sw_accel")
    lam, V = np.linalg.eig(A)
    cv, wb = C[o] @ V, np.linalg.solve(V, B[:, i])

    def modal(hz):
        return abs(cv @ (wb / (2j * math.pi * hz - lam)) + D[o, i])

    fine = np.arange(peak["frequency_hz"] - 0.1, peak["frequency_hz"] + 0.1, 5e-4)
    h = np.array([modal(x) for x in fine])
    # measured reported 1.966659 vs modal 1.966659 at 23.75 Hz (6.6e-14); tolerance 1e-9
    assert peak["magnitude"] == pytest.approx(modal(peak["frequency_hz"]), rel=1e-9)
    # measured fine peak 23.766 Hz, 1.967420: the 0.05 Hz grid's 23.75 Hz is 0.016 Hz off
    # and 0.039 % low; tolerances half the grid step and 0.1 %
    assert abs(peak["frequency_hz"] - fine[np.argmax(h)]) <= 0.025
    assert peak["magnitude"] == pytest.approx(h.max(), rel=1e-3) and peak["magnitude"] <= h.max()
    # and it is the steering-wheel torsion mode (measured 23.739 Hz, zeta 0.024: 0.011 Hz)
    assert abs(peak["frequency_hz"] - vl.steering_mode(vlm.modes()).frequency_hz) < 0.05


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
