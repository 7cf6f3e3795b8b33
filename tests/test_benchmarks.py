"""Smoke test of the benchmark harness (quick mode, one tiny case)."""

import json
import subprocess
import sys
from pathlib import Path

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
    # Either the placeholder (module missing) or the real comparison.
    assert sweep.get("status") == "not available" or (
        "periodic" in sweep and sweep["time_domain_checks"][0]["time_sw_accel_order1_dps2"] > 0)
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
