"""Issue-10 acceptance on the vehicle itself (not the stand-in): the front-axle sweep
60-85 mph x 10-40 g by harmonic balance, killed with SIGKILL halfway and resumed, and on
a two-worker Dask LocalCluster, equals an uninterrupted serial run to 1e-12."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from study_helpers import ROOT, cli, rows_equal

SWEEP = ["sweep", "--speeds-mph", "60:85:1", "--imbalance-g", "10:40:10",
         "--method", "periodic"]
N_CASES = 26 * 4


@pytest.fixture(scope="module")
def serial_reference():
    p = cli(*SWEEP, "--json")
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_vehicle_sweep_is_physical(serial_reference):
    """Harmonic-balance front axle: the response grows with the wheel weight faster than in
    proportion (the friction breaks loose and brings the steering mode down from its stuck
    24 Hz into the order-1 band), and 30 g crosses 400 deg/s^2."""
    res = serial_reference
    assert res["n_cases"] == N_CASES and res["n_failed"] == 0
    assert res["model"] == "axle" and res["method"] == "periodic"
    peaks = {p["imbalance_g"]: p["peak"] for p in res["peaks"]}
    assert peaks[10.0] < peaks[20.0] < peaks[30.0] < peaks[40.0]
    assert peaks[40.0] > 4.4 * peaks[10.0]  # not linear: softening friction
    assert peaks[30.0] > 400.0


def test_vehicle_sweep_killed_halfway_resumes_only_missing(tmp_path, serial_reference):
    out = tmp_path / "D"
    proc = subprocess.Popen([sys.executable, "-m", "nibble_drake.cli", *SWEEP, "--jobs", "2",
                             "--out", str(out), "--json"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and len(list(out.glob("cases/*.json"))) < N_CASES // 2:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    before = len(list(out.glob("cases/*.json")))
    assert N_CASES // 3 <= before < N_CASES
    p = cli(*SWEEP, "--jobs", "2", "--resume", str(out), "--json")
    assert p.returncode == 0, p.stderr
    resumed = json.loads(p.stdout)
    assert resumed["n_computed"] == N_CASES - before and resumed["n_done"] == N_CASES
    rows_equal(resumed["results"], serial_reference["results"])
    assert resumed["peaks"] == serial_reference["peaks"]


def test_vehicle_sweep_on_dask_equals_serial(serial_reference):
    pytest.importorskip("distributed")
    p = cli(*SWEEP, "--executor", "dask", "--json")
    assert p.returncode == 0, p.stderr
    rows_equal(json.loads(p.stdout)["results"], serial_reference["results"])
