"""Sim-to-real diagnosis: measured-run IO (``runs``), features, localisation, fitting."""

from nibble_drake.analysis.gap.runs import (
    CHANNELS,
    FORMAT,
    Imbalance,
    Run,
    RunFileError,
    Shaker,
    load_run,
    load_runs,
    write_run,
)

__all__ = [
    "CHANNELS",
    "FORMAT",
    "Imbalance",
    "Run",
    "RunFileError",
    "Shaker",
    "load_run",
    "load_runs",
    "write_run",
]
