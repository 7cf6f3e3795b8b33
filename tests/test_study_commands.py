"""The sweep and population commands: acceptance (SIGKILL + resume, Dask), JSON contract."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from study_helpers import ROOT, cli, rows_equal

from nibble_drake.cli import main

SWEEP = ["sweep", "--model", "standin-2dof", "--speeds-mph", "60:85:1", "--imbalance-g",
         "10:40:10"]


@pytest.fixture(scope="module")
def serial_reference():
    p = cli(*SWEEP, "--json")
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_sweep_killed_halfway_resumes_only_missing_and_equals_serial(tmp_path,
                                                                     serial_reference):
    out = tmp_path / "D"
    slow = ["--standin-delay-s", "0.05"]
    proc = subprocess.Popen([sys.executable, "-m", "nibble_drake.cli", *SWEEP, *slow,
                             "--jobs", "2", "--out", str(out), "--json"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and len(list(out.glob("cases/*.json"))) < 52:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    before = len(list(out.glob("cases/*.json")))
    assert 40 <= before < 104
    p = cli(*SWEEP, *slow, "--jobs", "2", "--resume", str(out), "--json")
    assert p.returncode == 0, p.stderr
    resumed = json.loads(p.stdout)
    assert resumed["n_computed"] == 104 - before and resumed["n_done"] == 104
    rows_equal(resumed["results"], serial_reference["results"])
    assert resumed["peaks"] == serial_reference["peaks"]
    assert Path(resumed["plots"][0]).stat().st_size > 5000


def test_sweep_on_dask_local_cluster_equals_serial(serial_reference):
    pytest.importorskip("distributed")
    p = cli(*SWEEP, "--executor", "dask", "--json")
    assert p.returncode == 0, p.stderr
    rows_equal(json.loads(p.stdout)["results"], serial_reference["results"])


def test_sweep_peaks_and_json_contract(serial_reference):
    peaks = {p["imbalance_g"]: p for p in serial_reference["peaks"]}
    # The stand-in is linear in imbalance: peaks scale with it, at the same speed.
    assert peaks[40.0]["peak"] == pytest.approx(4 * peaks[10.0]["peak"], rel=1e-12)
    assert {p["speed_of_peak_mph"] for p in peaks.values()} == {75.0}
    assert serial_reference["n_cases"] == 104 and serial_reference["response"] == \
        "sw_accel_deg_s2"


def test_population_json_keys_and_fraction(tmp_path):
    p = cli("population", "--model", "standin-2dof", "--imbalance-mean-g", "15",
            "--imbalance-sd-g", "6", "--n", "300", "--speeds-mph", "70:80:1", "--out",
            str(tmp_path / "P"), "--json")
    assert p.returncode == 0, p.stderr
    data = json.loads(p.stdout)
    assert {"fraction_above_threshold", "percentiles", "n"} <= data.keys()
    assert data["n"] == 300 and 0.0 < data["fraction_above_threshold"] < 0.5
    assert data["percentiles"]["p5"] < data["percentiles"]["p50"] < data["percentiles"]["p95"]
    assert Path(data["plots"][0]).stat().st_size > 5000
    # Same draw, resumed: nothing to compute, same answer.
    again = cli("population", "--model", "standin-2dof", "--imbalance-mean-g", "15",
                "--imbalance-sd-g", "6", "--n", "300", "--speeds-mph", "70:80:1",
                "--resume", str(tmp_path / "P"), "--json")
    redo = json.loads(again.stdout)
    assert redo["n_computed"] == 0 and redo["percentiles"] == data["percentiles"]


@pytest.mark.parametrize("argv,needle", [
    (["population", "--method", "bogus", "--imbalance-mean-g", "15", "--imbalance-sd-g", "6",
      "--n", "5"], "--method"),
    (["sweep", "--model", "corner", "--speeds-mph", "75", "--duration-s", "0"],
     "--duration-s"),
    (["population", "--model", "standin-2dof", "--imbalance-mean-g", "15",
      "--imbalance-sd-g", "-6", "--n", "5"], "--imbalance-sd-g"),
    (["population", "--model", "standin-2dof", "--imbalance-mean-g", "15",
      "--imbalance-sd-g", "6", "--n", "0"], "--n"),
    ([*SWEEP, "--jobs", "0"], "--jobs"),
    ([*SWEEP, "--speeds-mph", "85:60:1"], "--speeds-mph"),
    ([*SWEEP, "--resume", "/nonexistent/D"], "nothing to resume"),
    ([*SWEEP, "--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
])
def test_bad_input_is_one_line_exit_2(argv, needle, capsys):
    assert main([*argv, "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1 and needle in captured.err


def test_sweep_refuses_to_resume_a_different_grid(tmp_path):
    out = tmp_path / "G"
    assert main([*SWEEP, "--out", str(out), "--json"]) == 0
    assert main(["sweep", "--model", "standin-2dof", "--speeds-mph", "60:80:1",
                 "--imbalance-g", "10:40:10", "--resume", str(out), "--json"]) == 2


def test_long_sweep_reports_progress_with_eta_on_stderr_only():
    p = cli("sweep", "--model", "standin-2dof", "--speeds-mph", "60:85:1", "--imbalance-g",
            "10,20,30", "--standin-delay-s", "0.04", "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["n_done"] == 78  # stdout: exactly one JSON object
    progress = [line for line in p.stderr.splitlines() if line.startswith("sweep: ")]
    assert progress and "ETA" in progress[0] and progress[-1].endswith("done")
