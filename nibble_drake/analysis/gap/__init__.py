"""Sim-to-real diagnosis: measured-run IO (``runs``), features, localisation, fitting.

This room holds the gap between the model and measured runs: reading and writing runs
(:mod:`~.runs`, :mod:`~.readers`, :mod:`~.channels`), synthetic runs (:mod:`~.synth`), the
forward model (:mod:`~.forward`), features, localisation, effects, the vehicle's build
tolerance (:mod:`~.tolerance`), the diagnosis and its report and check. It may import
the foundation modules, :mod:`nibble_drake.systems`, :mod:`nibble_drake.diagrams` and
the analysis rooms ``signals``, ``linear``, ``periodic``, ``time_domain``,
``identification`` (the modal test's rig) and ``studies``; only the commands (and the
benchmarks) use it. The names below are the measured-run API of :mod:`~.runs`.
"""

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
