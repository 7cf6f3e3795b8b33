"""Shared helpers of the study-command tests: run the CLI, compare result rows."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def cli(*argv, timeout=600):
    """Run ``python -m nibble_drake.cli ARGV`` from the repository root, capturing output."""
    return subprocess.run([sys.executable, "-m", "nibble_drake.cli", *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def rows_equal(a, b):
    """Result rows equal key by key, floats to 1e-12 relative (per-case wall times, a
    measurement of the run rather than a result, are skipped)."""
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        assert ra.keys() == rb.keys()
        for k, v in ra.items():
            if k.endswith("wall_time_s"):
                continue
            if isinstance(v, float):
                assert v == pytest.approx(rb[k], rel=1e-12, abs=0.0), k
            else:
                assert v == rb[k], k
