"""Smoke test of the benchmark harness (quick mode, one tiny case)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_quick_benchmark_prints_one_json_object_and_a_table(tmp_path):
    md = tmp_path / "results.md"
    proc = subprocess.run([sys.executable, "-m", "benchmarks.run", "--quick", "--json",
                           "--cases", "peer,sweep", "--markdown", str(md)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)  # exactly one object, nothing else on stdout
    assert doc["quick"] is True and set(doc["cases"]) == {"baseline", "peer", "sweep"}
    peer = doc["cases"]["peer"]
    row = peer["runs"]["1e-06"]
    # Both solvers were measured in this run and both are close to the tight oracle.
    assert row["rig_wall_s"] > 0 and row["scipy_wall_s"] > 0
    assert row["rig_error"] < 1e-3 and row["scipy_error"] < 1e-3
    assert abs(peer["wall_ratio_rig_over_scipy"] - row["rig_wall_s"] / row["scipy_wall_s"]) \
        < 1e-12
    assert peer["peak_rss_mb"] > 50 and doc["cases"]["baseline"]["peak_rss_mb"] > 50
    sweep = doc["cases"]["sweep"]
    # The real comparison (the sweep case has no placeholder): the harmonic balance
    # against the time domain at 75 mph (quick mode's one check), within the case's 5 %.
    assert "status" not in sweep
    (check,) = sweep["time_domain_checks"]
    assert check["speed_mph"] == 75.0 and check["time_sw_accel_order1_dps2"] > 0
    assert check["rel_diff"] == pytest.approx(
        check["periodic_sw_accel_order1_dps2"] / check["time_sw_accel_order1_dps2"] - 1.0,
        abs=1e-12)
    assert sweep["max_rel_diff_periodic_vs_time"] == abs(check["rel_diff"])
    assert abs(check["rel_diff"]) <= 0.05  # measured +0.71 % (1299.0 vs 1289.9 deg/s^2)
    # the study path's shared linearisation = the per-speed one (measured 6.7e-14)
    assert sweep["periodic"]["shared_max_rel_diff"] < 1e-9
    text = md.read_text()
    assert text.startswith("# Benchmark results (quick)")
    table = [ln for ln in text.splitlines() if ln.startswith("|")]
    assert table[0].startswith("| case | figure | value | baseline |")
    assert all(ln.count("|") == table[0].count("|") for ln in table)
    assert any(ln.startswith("| peer |") for ln in table)


def test_unknown_case_is_rejected_with_exit_2():
    proc = subprocess.run([sys.executable, "-m", "benchmarks.run", "--cases", "nope"],
                          cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "--cases" in proc.stderr
