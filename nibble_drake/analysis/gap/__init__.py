"""Sim-to-real diagnosis: the gap between the model and measured runs, in six rooms.

The rooms and the one direction they import in (``tests/test_import_graph.py`` enforces
it; a room imports only the rooms before it, never one after it, and ``report`` and
``plan`` never import each other):

``io`` -> ``model`` -> ``fit`` -> {``report``, ``plan``} -> ``checks``

* :mod:`~.io`: measured runs (the ``nibble-run/1`` format, its channels, units, readers,
  data sets) and the run-spec grammar of planned and synthetic runs;
* :mod:`~.model`: the fast forward model, its effects and parameter effects, the build
  tolerance as a model hook, the friction refit, the unit scale of effect parameters;
* :mod:`~.fit`: features of runs, phase alignment, the gap and its location, the fit's
  weights, the nuisance fit, the parameter screen, intervals and the diagnosis itself
  (:class:`~.fit.diagnose.Diagnosis`, the public result the report and the planner use);
* :mod:`~.report`: the verdict text, figures and the HTML page of a diagnosis;
* :mod:`~.plan`: test planning, which runs separate the candidates a diagnosis leaves;
* :mod:`~.checks`: synthetic truths (forward model and Drake time domain) and the blind
  checks of the diagnosis and of the planner.

No module imports a private name of another. The whole room may import the foundation
modules, :mod:`nibble_drake.systems`, :mod:`nibble_drake.diagrams` and the analysis rooms
``signals``, ``linear``, ``periodic``, ``time_domain``, ``identification`` and
``studies``; only the commands (and the benchmarks) use it. The names below are the
measured-run API of :mod:`~.io.runs`.
"""

from nibble_drake.analysis.gap.io.runs import (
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
