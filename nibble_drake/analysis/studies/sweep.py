"""Studies as independent cases: case ids, pluggable executors, a resumable result store.

A *study* (speed sweep, sensitivity, tolerance search, tire population, diagnosis fit) is a
list of independent :class:`Case` objects, each a flat dict of parameters, evaluated by one
*case function* named by an importable ``"module:function"`` path, so that spawned worker
processes and Dask workers can import it. The case function is called as
``fn(**case.params, **study.fixed)`` and returns a dict ``{name: number}`` (finite floats,
ints, bools, strings, or lists of finite numbers).

Executors (:func:`make_executor`): :class:`SerialExecutor`, :class:`ProcessExecutor`
(``concurrent.futures.ProcessPoolExecutor`` with the ``spawn`` context; pydrake and ``fork``
do not mix safely because Drake may hold threads and locks at fork time) and
:class:`DaskExecutor` (``distributed``; a two-worker ``LocalCluster`` when no scheduler
address is given). Results arrive as cases finish.

:class:`ResultStore` keeps one JSON file per case (``cases/<id>.json``, written atomically
via a temporary file and ``os.replace``) plus a ``study.json`` manifest and an on-demand
``results.csv`` summary; see ``docs/studies.md`` for the format and the resume rules.

:func:`run_study` ties them together and returns the records in case order. The pieces live
in :mod:`~nibble_drake.analysis.studies.cases`, :mod:`~nibble_drake.analysis.studies.executors` and
:mod:`~nibble_drake.analysis.studies.store` and are re-exported here.

Run ``python -m nibble_drake.analysis.studies.sweep --help`` for a generic driver that sweeps any
importable case function over a product grid.
"""

import argparse
import dataclasses
import json
import math
import sys
import time

from nibble_drake.analysis.studies.cases import (  # noqa: F401 - re-exported: the public API
    STORE_FORMAT,
    Case,
    Study,
    canonical_json,
    import_function,
    product_cases,
    source_hash,
    vehicle_hash,
)
from nibble_drake.analysis.studies.executors import (  # noqa: F401 - re-exported
    EXECUTORS,
    KILL_GRACE_S,
    STATUS_DONE,
    STATUS_FAILED,
    STATUS_TIMEOUT,
    CaseTimeout,
    DaskExecutor,
    ProcessExecutor,
    SerialExecutor,
    check_result,
    make_executor,
    run_case,
)
from nibble_drake.analysis.studies.store import ResultStore  # noqa: F401 - re-exported
from nibble_drake.errors import InputError

# --------------------------------------------------------------------------------------
# Running a study


@dataclasses.dataclass
class StudyOutcome:
    """What :func:`run_study` returns.

    Attributes:
        records: one stored record per case, in case order (``status``, ``result``,
            ``error``, ``params``, ``wall_time_s``).
        computed: number of cases evaluated in this call (the rest came from the store).
        wall_time_s: wall time of this call.
    """

    records: list
    computed: int
    wall_time_s: float

    @property
    def failed(self):
        """Records whose status is not ``done``."""
        return [r for r in self.records if r["status"] != STATUS_DONE]

    def results(self):
        """The result dicts in case order (None for failed cases)."""
        return [r["result"] for r in self.records]

    def summary(self):
        """Counts for a command's JSON output."""
        return {"n_cases": len(self.records), "n_done": len(self.records) - len(self.failed),
                "n_failed": len(self.failed), "n_computed": self.computed,
                "failures": [{"id": r["id"], "params": r["params"], "status": r["status"],
                              "error": r["error"]} for r in self.failed[:20]]}


def run_study(study, executor=None, store=None, *, progress=None, resume=False,
              rerun_failed=False, timeout_s=None):
    """Run the cases of ``study`` that are not already stored; return a :class:`StudyOutcome`.

    Args:
        study: the :class:`Study`.
        executor: from :func:`make_executor` (serial when None). Not closed here.
        store: a :class:`ResultStore`, or None to keep results in memory only.
        progress: ``callable(done, total)`` called after each case (and once at the start);
            ``done`` counts stored cases too.
        resume: reuse ``store``'s results for this study (manifest must match).
        rerun_failed: on resume, also rerun cases stored as failed or timed out.
        timeout_s: per-case wall-time limit (None: unlimited).
    """
    start = time.perf_counter()
    executor = executor or SerialExecutor()
    if timeout_s is not None and not (timeout_s > 0 and math.isfinite(timeout_s)):
        raise InputError(f"--case-timeout-s: expected a positive number, got {timeout_s}")
    import_function(study.case_function)  # fail early and clearly in this process
    records = {}
    if store is not None:
        store.open(study, resume=resume)
    try:
        if store is not None and resume:
            records = _stored_records(study, store, rerun_failed)
        todo = [c for c in study.cases if c.id not in records]
        total = len(study.cases)
        if progress:
            progress(len(records), total)
        computed = 0
        for case, record in executor.run(study, todo, timeout_s=timeout_s):
            if store is not None:
                records[case.id] = store.write(case, record)
            else:
                records[case.id] = {"id": case.id, "params": case.to_json(), **record}
            computed += 1
            if progress:
                progress(len(records), total)
        if store is not None:
            store.write_csv(study.cases)
    finally:
        if store is not None:
            store.close()
    ordered = [records[c.id] for c in study.cases]
    return StudyOutcome(ordered, computed, time.perf_counter() - start)


def _stored_records(study, store, rerun_failed):
    """``{case id: record}`` of the stored cases that a resume keeps."""
    records = {}
    for case in study.cases:
        rec = store.read(case)
        if rec is not None and (rec["status"] == STATUS_DONE or not rerun_failed):
            records[case.id] = rec
    return records


def stderr_progress(label, *, stream=None, min_interval_s=1.0, quiet_for_s=2.0):
    """A ``progress(done, total)`` callback printing ``label: done/total, ETA`` to stderr.

    Silent for the first ``quiet_for_s`` seconds (short commands print nothing), then at
    most once per ``min_interval_s``, and always at the end. The ETA uses the rate of the
    cases finished in this run (stored cases of a resumed run do not count).
    """
    state = {"t0": None, "done0": 0, "last": -math.inf, "printed": False}

    def report(done, total):
        out = stream or sys.stderr
        now = time.monotonic()
        if state["t0"] is None:
            state["t0"], state["done0"] = now, done
        elapsed = now - state["t0"]
        finished = done >= total
        if elapsed < quiet_for_s and not (finished and state["printed"]):
            return
        if not finished and now - state["last"] < min_interval_s:
            return
        state["last"], state["printed"] = now, True
        rate = (done - state["done0"]) / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else math.inf
        eta_text = "done" if finished else (f"ETA {_fmt_s(eta)}" if math.isfinite(eta)
                                            else "ETA ?")
        pct = 100.0 * done / total if total else 100.0
        out.write(f"{label}: {done}/{total} cases ({pct:.0f}%), elapsed {_fmt_s(elapsed)}, "
                  f"{eta_text}\n")
        out.flush()

    return report


def _fmt_s(seconds):
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"


def wall_clock_monitor(budget_s, *, start=None):
    """A Drake ``Simulator.set_monitor`` callback that fails the simulation after ``budget_s``.

    Ends a stuck or crawling integration (absurd stiffness, say) in bounded time with a
    clear error: ``AdvanceTo`` then raises, and :func:`run_case` records the message.
    """
    from pydrake.systems.framework import EventStatus

    t0 = time.monotonic() if start is None else start

    def monitor(root_context):
        if time.monotonic() - t0 > budget_s:
            return EventStatus.Failed(None, f"wall-clock budget of {budget_s:g} s exceeded "
                                            f"at simulated t = {root_context.get_time():.6g} s")
        return EventStatus.DidNothing()

    return monitor


# --------------------------------------------------------------------------------------
# Generic driver: python -m nibble_drake.analysis.studies.sweep


def add_study_options(parser):
    """Add the executor/store options every study command shares.

    ``--jobs N``, ``--executor serial|process|dask``, ``--scheduler ADDRESS``,
    ``--out DIR``, ``--resume DIR``, ``--rerun-failed``, ``--case-timeout-s S``.
    """
    from nibble_drake.parsing import integer_type, number_type, path_type

    parser.add_argument("--jobs", type=integer_type("--jobs", minimum=1, maximum=256), default=1,
                        metavar="N",
                        help="worker processes (a local process pool when N > 1)")
    parser.add_argument("--executor", choices=EXECUTORS, default="serial",
                        help="serial, local process pool, or Dask distributed")
    parser.add_argument("--scheduler", metavar="ADDRESS", default=None,
                        type=path_type("--scheduler"),
                        help="Dask scheduler address or scheduler JSON file "
                             "(default: a local two-worker cluster)")
    parser.add_argument("--out", metavar="DIR", default=None, type=path_type("--out"),
                        help="result store directory for a new study")
    parser.add_argument("--resume", metavar="DIR", default=None, type=path_type("--resume"),
                        help="finish the study in DIR: run only cases not yet stored")
    parser.add_argument("--rerun-failed", action="store_true",
                        help="with --resume, also rerun failed and timed-out cases")
    parser.add_argument("--case-timeout-s", default=None, metavar="S",
                        type=number_type("--case-timeout-s", value=True, positive=True),
                        help="wall-time limit per case (failed as 'timeout' beyond it)")


def run_study_from_args(study, args, *, label=None):
    """Run ``study`` with the options of :func:`add_study_options`; returns the outcome."""
    if args.out is not None and args.resume is not None:
        raise InputError("--resume: give either --out DIR (new study) or --resume DIR")
    if args.rerun_failed and args.resume is None:
        raise InputError("--rerun-failed: only with --resume DIR")
    directory = args.resume if args.resume is not None else args.out
    store = None
    if directory is not None:
        store = ResultStore(directory, option="--resume" if args.resume else "--out")
        store.check(study, resume=args.resume is not None)  # before starting any cluster
    missing = len(study.cases)
    if store is not None and args.resume is not None:
        missing -= len(_stored_records(study, store, args.rerun_failed))
    if missing == 0 and args.executor == "dask":  # nothing to run: start no cluster
        executor = SerialExecutor()
    else:  # (a process pool starts its workers only when a case is submitted)
        executor = make_executor(args.executor, args.jobs, args.scheduler)
    try:
        return run_study(study, executor, store, resume=args.resume is not None,
                         rerun_failed=args.rerun_failed, timeout_s=args.case_timeout_s,
                         progress=stderr_progress(label or study.name))
    finally:
        executor.close()


def _parse_assignments(items, option, *, grid):
    from nibble_drake.parsing import parse_grid

    out = {}
    for item in items or []:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise InputError(f"{option}: expected NAME=VALUE, got {item!r}")
        if grid:
            out[name] = [float(v) for v in parse_grid(text, f"{option} {name}")]
        else:
            try:
                out[name] = json.loads(text)
            except json.JSONDecodeError:
                out[name] = text
    return out


def main(argv=None):
    """Sweep an importable case function over a product grid (a generic study driver)."""
    parser = argparse.ArgumentParser(
        prog="python -m nibble_drake.analysis.studies.sweep", description=main.__doc__)
    parser.add_argument("--case-function", required=True, metavar="MODULE:FUNCTION")
    parser.add_argument("--grid", action="append", metavar="NAME=SPEC",
                        help="a grid axis, SPEC as start:stop:step, a,b,c or a number")
    parser.add_argument("--fixed", action="append", metavar="NAME=JSON",
                        help="a keyword argument shared by all cases (JSON value)")
    parser.add_argument("--name", default="sweep", help="study name")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    add_study_options(parser)
    args = parser.parse_args(argv)
    try:
        grid = _parse_assignments(args.grid, "--grid", grid=True)
        fixed = _parse_assignments(args.fixed, "--fixed", grid=False)
        study = Study(args.name, args.case_function, product_cases(grid), fixed=fixed,
                      meta={"grid": grid})
        outcome = run_study_from_args(study, args)
    except InputError as e:
        sys.stderr.write(f"{parser.prog}: error: {e}\n")
        return 2
    payload = {**outcome.summary(), "results": outcome.results()}
    if args.json:
        sys.stdout.write(json.dumps(payload, allow_nan=False) + "\n")
    else:
        s = outcome.summary()
        sys.stdout.write(f"{s['n_done']}/{s['n_cases']} cases done, {s['n_failed']} failed, "
                         f"{s['n_computed']} computed now\n")
    return 0


__all__ = ["Case", "Study", "ResultStore", "StudyOutcome", "SerialExecutor", "ProcessExecutor",
           "DaskExecutor", "make_executor", "run_study", "run_case", "product_cases",
           "stderr_progress", "wall_clock_monitor", "add_study_options", "run_study_from_args",
           "vehicle_hash", "canonical_json", "check_result"]


if __name__ == "__main__":
    sys.exit(main())
