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

:func:`run_study` ties them together and returns the records in case order.

Run ``python -m nibble_drake.analysis.sweep --help`` for a generic driver that sweeps any
importable case function over a product grid.
"""

import argparse
import contextlib
import csv
import dataclasses
import hashlib
import importlib
import inspect
import io
import json
import math
import os
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Mapping
from concurrent import futures
from pathlib import Path

import numpy as np

from nibble_drake.errors import InputError, SimulationError

STORE_FORMAT = "nibble_drake.study/1"
STATUS_DONE = "done"
STATUS_FAILED = "failed"
STATUS_TIMEOUT = "timeout"
# Extra wall time (s) a process/Dask case gets beyond its timeout for the in-worker alarm
# to end it gracefully, before the worker process is killed from outside.
KILL_GRACE_S = 2.0


# --------------------------------------------------------------------------------------
# Cases and studies


def _plain(value, where):
    """``value`` as a plain JSON type (numpy scalars converted); lists become tuples."""
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        value = float(value)
        if not math.isfinite(value):
            raise InputError(f"{where}: must be finite, got {value!r}")
        return value
    if isinstance(value, str) or value is None:
        return value
    if isinstance(value, list | tuple | np.ndarray):
        return tuple(_plain(v, f"{where}[{i}]") for i, v in enumerate(value))
    raise InputError(f"{where}: expected a number, string, bool or list, "
                     f"got {type(value).__name__}")


def _to_json(value):
    """Tuples back to lists for JSON."""
    if isinstance(value, tuple):
        return [_to_json(v) for v in value]
    if isinstance(value, dict):
        return {k: _to_json(v) for k, v in value.items()}
    return value


def canonical_json(obj):
    """Canonical JSON text of ``obj``: sorted keys, no spaces, exact float repr, no NaN."""
    return json.dumps(_to_json(obj), sort_keys=True, separators=(",", ":"), allow_nan=False)


def _digest(obj, n=16):
    return hashlib.sha256(canonical_json(obj).encode()).hexdigest()[:n]


@dataclasses.dataclass(frozen=True)
class Case:
    """One independent evaluation: a flat, hashable set of named parameters.

    Built with :meth:`Case.of` from a dict. Values are finite floats, ints, bools, strings
    or tuples of those, in the units their names say. ``1`` and ``1.0`` are different
    cases (JSON keeps the distinction).
    """

    items: tuple

    @classmethod
    def of(cls, params: Mapping):
        """A case from a dict of parameters (keys are strings)."""
        if not isinstance(params, Mapping):
            raise InputError(f"case: expected a dict of parameters, got {type(params).__name__}")
        items = []
        for key in sorted(params):
            if not isinstance(key, str):
                raise InputError(f"case: parameter names must be strings, got {key!r}")
            items.append((key, _plain(params[key], f"case parameter {key!r}")))
        return cls(tuple(items))

    @property
    def params(self):
        """The parameters as a new dict."""
        return dict(self.items)

    @property
    def id(self):
        """Stable id: the first 16 hex digits of the SHA-256 of the canonical JSON."""
        return _digest(self.params)

    def to_json(self):
        """The parameters as a JSON-ready dict (tuples as lists)."""
        return _to_json(self.params)


def product_cases(grid: Mapping):
    """Cases for the Cartesian product of ``{name: values}``; the first name varies slowest."""
    names = list(grid)
    arrays = [list(np.atleast_1d(np.asarray(grid[n], dtype=object))) for n in names]
    cases = []
    for combo in _product(arrays):
        cases.append(Case.of(dict(zip(names, combo, strict=True))))
    return cases


def _product(arrays):
    if not arrays:
        yield ()
        return
    for head in arrays[0]:
        for tail in _product(arrays[1:]):
            yield (head, *tail)


def import_function(path):
    """The function named ``"package.module:function"``."""
    if not isinstance(path, str) or path.count(":") != 1:
        raise InputError(f"case function: expected 'module:function', got {path!r}")
    module_name, attr = path.split(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise InputError(f"case function {path!r}: cannot import {module_name!r} ({e})") from None
    fn = getattr(module, attr, None)
    if not callable(fn):
        raise InputError(f"case function {path!r}: {module_name!r} has no function {attr!r}")
    return fn


def source_hash(path):
    """SHA-256 (16 hex) of the source file of the case function's module ('' if unknown)."""
    fn = import_function(path)
    try:
        text = inspect.getsource(sys.modules[fn.__module__])
    except (OSError, TypeError):
        return ""
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclasses.dataclass(frozen=True)
class Study:
    """A named set of independent cases and the function that evaluates each.

    Attributes:
        name: what the study is (``"speed_sweep"``, ``"population"``).
        case_function: importable ``"module:function"``; called ``fn(**params, **fixed)``.
        cases: the cases, in the order results are reported.
        fixed: keyword arguments shared by every case (JSON-serialisable; e.g. the vehicle
            as a dict, the settling time).
        meta: extra manifest entries that must match on resume (e.g. the parameter grid,
            a vehicle hash); JSON-serialisable.
        check_code: include the case function's source hash in the manifest, so a study is
            not resumed with changed code.
    """

    name: str
    case_function: str
    cases: tuple
    fixed: Mapping = dataclasses.field(default_factory=dict)
    meta: Mapping = dataclasses.field(default_factory=dict)
    check_code: bool = True

    def __post_init__(self):
        object.__setattr__(self, "cases", tuple(self.cases))
        ids = [c.id for c in self.cases]
        if len(set(ids)) != len(ids):
            raise InputError(f"study {self.name!r}: duplicate cases")
        overlap = {k for c in self.cases for k in c.params} & set(self.fixed)
        if overlap:
            raise InputError(f"study {self.name!r}: {sorted(overlap)} given both per case "
                             "and as fixed arguments")

    def manifest(self):
        """The ``study.json`` content that identifies this study (see docs/studies.md)."""
        import nibble_drake

        return {
            "format": STORE_FORMAT,
            "name": self.name,
            "case_function": self.case_function,
            "fixed_hash": _digest(dict(self.fixed)),
            "meta": _to_json(dict(self.meta)),
            "n_cases": len(self.cases),
            "cases_hash": _digest(sorted(c.id for c in self.cases)),
            "package_version": nibble_drake.__version__,
            "code_hash": source_hash(self.case_function) if self.check_code else "",
        }


def vehicle_hash(vehicle):
    """A 16-hex-digit hash of a vehicle's resolved parameters (for a study's ``meta``)."""
    from nibble_drake.vehicle import vehicle_to_dict

    return _digest(vehicle_to_dict(vehicle))


# --------------------------------------------------------------------------------------
# Running one case (inside a worker)


class CaseTimeout(Exception):
    """A case ran longer than its timeout."""


def check_result(result):
    """Validate a case function's result: a dict of finite numbers/strings; returns it.

    Raises:
        SimulationError: naming the first non-finite or unsupported output.
    """
    if not isinstance(result, Mapping):
        raise SimulationError(f"case function returned {type(result).__name__}, expected a "
                              "dict of outputs")
    clean = {}
    for key, value in result.items():
        try:
            clean[str(key)] = _plain(value, f"output {key!r}")
        except InputError as e:
            raise SimulationError(f"non-finite or unsupported {e}") from None
    return _to_json(clean)


def _alarm(seconds):
    """Arm SIGALRM to raise CaseTimeout after ``seconds`` when possible; returns a disarm."""
    usable = (seconds is not None and hasattr(signal, "setitimer")
              and threading.current_thread() is threading.main_thread())
    if not usable:
        return lambda: None

    def handler(signum, frame):
        raise CaseTimeout(f"case exceeded its {seconds:g} s timeout")

    previous = signal.signal(signal.SIGALRM, handler)
    signal.setitimer(signal.ITIMER_REAL, seconds)

    def disarm():
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)

    return disarm


def run_case(case_function, params, fixed, timeout_s=None):
    """Evaluate one case and return its record (never raises for a failing case).

    The record is ``{"status", "result", "error", "wall_time_s"}``; status is ``"done"``,
    ``"failed"`` (any exception, including non-finite outputs) or ``"timeout"``. In the
    main thread of a process (serial and process executors) a SIGALRM timer stops Python
    code that overruns ``timeout_s``; the process/Dask executors also enforce the
    timeout from outside by killing the worker. A case that returns after ``timeout_s``
    is a timeout too, so every executor gives the same verdict.
    """
    start = time.perf_counter()
    status, result, error = STATUS_DONE, None, None
    disarm = _alarm(timeout_s)
    try:
        fn = import_function(case_function)
        result = check_result(fn(**params, **fixed))
    except CaseTimeout as e:
        status, error = STATUS_TIMEOUT, str(e)
    except Exception as e:  # noqa: BLE001 - a case failure is data, recorded per case
        status = STATUS_FAILED
        first = str(e).splitlines()[0] if str(e) else ""
        kind = "" if isinstance(e, SimulationError) else f"{type(e).__name__}: "
        error = f"{kind}{first}"
    finally:
        disarm()
    wall = time.perf_counter() - start
    if status == STATUS_DONE and timeout_s is not None and wall > timeout_s:
        # Same verdict on every executor, also where no alarm could stop the case.
        status, error = STATUS_TIMEOUT, f"case took {wall:.3g} s, over its {timeout_s:g} s timeout"
    return {"status": status, "result": result if status == STATUS_DONE else None,
            "error": error, "wall_time_s": wall}


def _timeout_record(timeout_s, elapsed):
    return {"status": STATUS_TIMEOUT, "result": None,
            "error": f"case exceeded its {timeout_s:g} s timeout; worker killed",
            "wall_time_s": elapsed}


# --------------------------------------------------------------------------------------
# Executors


class SerialExecutor:
    """Runs cases one after another in this process (timeout: SIGALRM, Python code only)."""

    kind = "serial"

    def run(self, study, cases, *, timeout_s=None) -> Iterator:
        """Yield ``(case, record)`` for each of ``cases`` as it finishes."""
        fixed = dict(study.fixed)
        for case in cases:
            yield case, run_case(study.case_function, case.params, fixed, timeout_s)

    def close(self):
        """Nothing to release."""


class ProcessExecutor:
    """A local pool of ``jobs`` worker processes (``spawn`` context by default).

    At most ``jobs`` cases are in flight, so a case's start is known and its timeout is
    enforced: past ``timeout_s + KILL_GRACE_S`` the pool's processes are killed, the case
    is recorded as a timeout and the other in-flight cases are resubmitted to a new pool.
    """

    kind = "process"

    def __init__(self, jobs, *, context="spawn"):
        if int(jobs) < 1:
            raise InputError(f"--jobs: expected an integer >= 1, got {jobs}")
        self.jobs = int(jobs)
        self.context = context
        self._pool = None

    def _new_pool(self):
        import multiprocessing

        self._pool = futures.ProcessPoolExecutor(
            max_workers=self.jobs, mp_context=multiprocessing.get_context(self.context))
        return self._pool

    def _kill_pool(self):
        pool, self._pool = self._pool, None
        if pool is None:
            return
        # ProcessPoolExecutor has no public way to stop a running call; its worker
        # processes are in the (long-stable) ``_processes`` dict.
        for proc in list((getattr(pool, "_processes", None) or {}).values()):
            proc.kill()
        pool.shutdown(wait=False, cancel_futures=True)

    def run(self, study, cases, *, timeout_s=None) -> Iterator:
        """Yield ``(case, record)`` as cases finish (not in case order)."""
        fixed = dict(study.fixed)
        todo = list(reversed(list(cases)))
        inflight = {}  # future -> (case, start time)
        pool = self._pool or self._new_pool()
        limit = None if timeout_s is None else timeout_s + KILL_GRACE_S
        try:
            while todo or inflight:
                while todo and len(inflight) < self.jobs:
                    case = todo.pop()
                    fut = pool.submit(run_case, study.case_function, case.params, fixed,
                                      timeout_s)
                    inflight[fut] = (case, time.monotonic())
                done, _ = futures.wait(list(inflight), timeout=0.2,
                                       return_when=futures.FIRST_COMPLETED)
                for fut in done:
                    case, start = inflight.pop(fut)
                    try:
                        record = fut.result()
                    except futures.process.BrokenProcessPool:
                        record = {"status": STATUS_FAILED, "result": None,
                                  "error": "worker process died (crash or out of memory)",
                                  "wall_time_s": time.monotonic() - start}
                        self._kill_pool()
                        pool = self._new_pool()
                        todo.extend(c for c, _ in inflight.values())
                        inflight.clear()
                    yield case, record
                now = time.monotonic()
                late = [f for f, (_, s) in inflight.items() if limit and now - s > limit]
                if late:
                    for fut in late:
                        case, start = inflight.pop(fut)
                        yield case, _timeout_record(timeout_s, now - start)
                    self._kill_pool()
                    pool = self._new_pool()
                    todo.extend(c for c, _ in inflight.values())
                    inflight.clear()
        finally:
            if inflight:  # the consumer stopped early or an error occurred
                self._kill_pool()

    def close(self):
        """Shut the pool down."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor:
    """Cases as tasks on a Dask ``distributed`` cluster.

    ``scheduler=None`` starts a ``LocalCluster(n_workers=jobs or 2, threads_per_worker=1,
    processes=True)`` that is closed with the executor; otherwise ``scheduler`` is the
    address of a running scheduler (``tcp://host:8786``) or a scheduler file path. A case
    past ``timeout_s + KILL_GRACE_S`` is cancelled and the worker running it restarted.
    The case function's module must be importable on the workers.
    """

    kind = "dask"

    def __init__(self, scheduler=None, *, n_workers=2):
        try:
            import distributed
        except ImportError:
            raise InputError("--executor dask: the 'distributed' package is not installed "
                             "(pip install 'nibble_drake[dask]')") from None
        self._cluster = None
        if scheduler is None:
            self._cluster = distributed.LocalCluster(
                n_workers=int(n_workers), threads_per_worker=1, processes=True,
                dashboard_address=None)
            self.client = distributed.Client(self._cluster)
        else:
            address = str(scheduler)
            kwargs = ({"scheduler_file": address} if address.endswith(".json")
                      else {"address": address})
            try:
                self.client = distributed.Client(timeout="20s", **kwargs)
            except (OSError, TimeoutError) as e:
                raise InputError(f"--scheduler {address}: cannot connect ({e})") from None

    def run(self, study, cases, *, timeout_s=None) -> Iterator:
        """Yield ``(case, record)`` as cases finish (not in case order)."""
        import distributed

        fixed = dict(study.fixed)
        fixed_future = self.client.scatter(fixed, broadcast=True) if fixed else {}
        pending = {}
        for case in cases:
            fut = self.client.submit(_run_case_dask, study.case_function, case.params,
                                     fixed_future, timeout_s, key=f"case-{case.id}",
                                     pure=False)
            pending[fut.key] = (case, fut)
        seq = distributed.as_completed([f for _, f in pending.values()])
        started = {}
        limit = None if timeout_s is None else timeout_s + KILL_GRACE_S
        try:
            while pending:
                batch = seq.next_batch(block=False) if limit else [next(seq)]
                if not batch:
                    time.sleep(0.2)
                for fut in batch:
                    if fut.key not in pending:
                        continue
                    case, _ = pending.pop(fut.key)
                    if fut.status == "finished":
                        record = fut.result()
                    else:
                        try:
                            fut.result()
                            error = f"dask task ended with status {fut.status}"
                        except Exception as e:  # noqa: BLE001 - recorded per case
                            error = f"dask task failed: {type(e).__name__}: {e}"
                        record = {"status": STATUS_FAILED, "result": None, "error": error,
                                  "wall_time_s": float("nan")}
                    yield case, record
                if limit:
                    yield from self._reap_late(pending, started, timeout_s, limit)
        finally:
            for _, fut in pending.values():
                fut.cancel()

    def _running(self):
        """``{task key: worker address}`` of the tasks executing now (not just queued)."""
        try:
            per_worker = self.client.run(_executing_keys, on_error="ignore")
        except Exception:  # noqa: BLE001 - an old distributed or a worker mid-restart
            per_worker = self.client.processing()
        return {key: w for w, keys in per_worker.items()
                if isinstance(keys, list | tuple | set) for key in keys}

    def _reap_late(self, pending, started, timeout_s, limit):
        now = time.monotonic()
        if now - started.get("__polled__", -math.inf) < 1.0:
            return
        started["__polled__"] = now
        running = self._running()
        for key in running:
            started.setdefault(key, now)
        restart = set()
        for key, worker in running.items():
            if key in pending and now - started[key] > limit:
                case, fut = pending.pop(key)
                fut.cancel()
                restart.add(worker)
                yield case, _timeout_record(timeout_s, now - started[key])
        if restart:
            self.client.restart_workers(list(restart))

    def close(self):
        """Close the client (and the LocalCluster this executor started)."""
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()


def _executing_keys(dask_worker):
    # Runs on each worker (client.run passes the worker as ``dask_worker``).
    return [str(ts.key) for ts in dask_worker.state.executing]


def _run_case_dask(case_function, params, fixed, timeout_s):
    # Dask runs tasks in worker threads, where SIGALRM cannot be used; run_case notices.
    return run_case(case_function, params, fixed, timeout_s)


EXECUTORS = ("serial", "process", "dask")


def make_executor(kind="serial", jobs=1, scheduler=None):
    """An executor by name.

    Args:
        kind: ``"serial"``, ``"process"`` or ``"dask"``; ``"serial"`` with ``jobs > 1``
            means ``"process"`` (so ``--jobs N`` alone gives a process pool).
        jobs: number of worker processes (process pool; LocalCluster workers for Dask).
        scheduler: Dask scheduler address or scheduler file; None -> LocalCluster.
    """
    try:
        jobs = int(jobs)
    except (TypeError, ValueError):
        raise InputError(f"--jobs: expected an integer >= 1, got {jobs!r}") from None
    if jobs < 1:
        raise InputError(f"--jobs: expected an integer >= 1, got {jobs}")
    if kind not in EXECUTORS:
        raise InputError(f"--executor: expected one of {', '.join(EXECUTORS)}, got {kind!r}")
    if scheduler is not None and kind != "dask":
        raise InputError("--scheduler: only with --executor dask")
    if kind == "dask":
        return DaskExecutor(scheduler, n_workers=max(jobs, 2) if scheduler is None else 2)
    if kind == "process" or jobs > 1:
        return ProcessExecutor(jobs)
    return SerialExecutor()


# --------------------------------------------------------------------------------------
# Result store


def _atomic_write_text(path, text):
    """Write ``text`` to ``path`` atomically: temporary file in the same dir, fsync, replace."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


class ResultStore:
    """A directory of results: ``study.json``, ``cases/<id>.json``, ``results.csv``.

    Open it with :meth:`open` (new study) or ``open(study, resume=True)``. Each finished
    case is written at once and atomically, so a killed run leaves only complete files.
    """

    def __init__(self, directory, *, option="--out"):
        self.dir = Path(directory)
        self.option = option
        self.cases_dir = self.dir / "cases"

    @property
    def manifest_path(self):
        return self.dir / "study.json"

    def read_manifest(self):
        """The stored manifest dict, or None when there is none."""
        if not self.manifest_path.exists():
            return None
        try:
            return json.loads(self.manifest_path.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise InputError(f"{self.option} {self.dir}: unreadable study.json ({e})") from None

    def open(self, study, *, resume=False):
        """Prepare the directory for ``study``.

        New (``resume=False``): the directory must not already hold a study. Resume: it
        must hold this study's manifest (same name, case function, fixed arguments, cases,
        meta and code hash), otherwise :class:`InputError` says which entry differs.
        """
        stored = self.read_manifest()
        wanted = study.manifest()
        if resume:
            if stored is None:
                raise InputError(f"{self.option} {self.dir}: no study.json, nothing to resume")
            diff = [k for k in sorted(set(wanted) | set(stored))
                    if k != "created_utc" and stored.get(k) != wanted.get(k)]
            if diff:
                details = "; ".join(f"{k}: stored {stored.get(k)!r}, now {wanted.get(k)!r}"
                                    for k in diff[:3])
                raise InputError(f"{self.option} {self.dir}: holds a different study "
                                 f"({details})")
        else:
            if stored is not None:
                raise InputError(f"{self.option} {self.dir}: already holds a study "
                                 f"({stored.get('name')!r}); use --resume {self.dir} to "
                                 "finish it or choose another directory")
            try:
                self.cases_dir.mkdir(parents=True, exist_ok=True)
            except OSError as e:
                raise InputError(f"{self.option} {self.dir}: cannot create ({e.strerror})") \
                    from None
            wanted["created_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
            _atomic_write_text(self.manifest_path, json.dumps(wanted, indent=2) + "\n")
        self.cases_dir.mkdir(parents=True, exist_ok=True)
        for leftover in self.cases_dir.glob(".*.tmp"):
            with contextlib.suppress(OSError):
                leftover.unlink()
        return self

    def path(self, case):
        return self.cases_dir / f"{case.id}.json"

    def write(self, case, record):
        """Write one case's record atomically; returns the stored dict."""
        stored = {"id": case.id, "params": case.to_json(), **record,
                  "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
        if not math.isfinite(stored.get("wall_time_s", 0.0)):
            stored["wall_time_s"] = None
        _atomic_write_text(self.path(case), json.dumps(stored, allow_nan=False) + "\n")
        return stored

    def read(self, case):
        """The stored record of ``case``, or None if it has none (or it is unreadable)."""
        p = self.path(case)
        try:
            return json.loads(p.read_text())
        except (OSError, json.JSONDecodeError):
            return None

    def records(self, cases):
        """Stored records for ``cases`` (None where missing), in order."""
        return [self.read(c) for c in cases]

    def write_csv(self, cases, path=None):
        """Write ``results.csv`` (one row per case: id, status, parameters, outputs, error).

        Floats are written with ``repr`` so they read back exactly; list-valued outputs are
        left out of the CSV (they are in the JSON files). Returns the path.
        """
        path = Path(path) if path is not None else self.dir / "results.csv"
        records = self.records(cases)
        pnames, rnames = [], []
        for c in cases:
            pnames += [k for k in c.params if k not in pnames]
        for r in records:
            for k, v in ((r or {}).get("result") or {}).items():
                if k not in rnames and not isinstance(v, list):
                    rnames.append(k)

        def cell(v):
            if isinstance(v, list | tuple):
                return json.dumps(_to_json(v))
            return repr(v) if isinstance(v, float) else ("" if v is None else v)

        rows = []
        for c, r in zip(cases, records, strict=True):
            r = r or {"status": "missing"}
            res = r.get("result") or {}
            rows.append([c.id, r.get("status"), *(cell(c.params.get(k)) for k in pnames),
                         *(cell(res.get(k)) for k in rnames), cell(r.get("wall_time_s")),
                         r.get("error") or ""])
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(["case_id", "status", *pnames, *rnames, "wall_time_s", "error"])
        writer.writerows(rows)
        _atomic_write_text(path, buf.getvalue())
        return path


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
        if resume:
            for case in study.cases:
                rec = store.read(case)
                if rec is not None and (rec["status"] == STATUS_DONE or not rerun_failed):
                    records[case.id] = rec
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
    ordered = [records[c.id] for c in study.cases]
    return StudyOutcome(ordered, computed, time.perf_counter() - start)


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
# Generic driver: python -m nibble_drake.analysis.sweep


def add_study_options(parser):
    """Add the executor/store options every study command shares.

    ``--jobs N``, ``--executor serial|process|dask``, ``--scheduler ADDRESS``,
    ``--out DIR``, ``--resume DIR``, ``--rerun-failed``, ``--case-timeout-s S``.
    """
    parser.add_argument("--jobs", type=int, default=1, metavar="N",
                        help="worker processes (a local process pool when N > 1)")
    parser.add_argument("--executor", choices=EXECUTORS, default="serial",
                        help="serial, local process pool, or Dask distributed")
    parser.add_argument("--scheduler", metavar="ADDRESS", default=None,
                        help="Dask scheduler address or scheduler JSON file "
                             "(default: a local two-worker cluster)")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="result store directory for a new study")
    parser.add_argument("--resume", metavar="DIR", default=None,
                        help="finish the study in DIR: run only cases not yet stored")
    parser.add_argument("--rerun-failed", action="store_true",
                        help="with --resume, also rerun failed and timed-out cases")
    parser.add_argument("--case-timeout-s", type=float, default=None, metavar="S",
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
    executor = make_executor(args.executor, args.jobs, args.scheduler)
    try:
        return run_study(study, executor, store, resume=args.resume is not None,
                         rerun_failed=args.rerun_failed, timeout_s=args.case_timeout_s,
                         progress=stderr_progress(label or study.name))
    finally:
        executor.close()


def _parse_assignments(items, option, *, grid):
    from nibble_drake.commands.common import parse_grid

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
        prog="python -m nibble_drake.analysis.sweep", description=main.__doc__)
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
