"""Executors: run a study's cases serially, on a local process pool, or on Dask.

Each yields ``(case, record)`` as cases finish; a record is ``{"status", "result",
"error", "wall_time_s"}`` from :func:`run_case`, which never raises for a failing case.
See :mod:`nibble_drake.analysis.studies.sweep` and ``docs/studies.md``.
"""

import collections
import math
import signal
import threading
import time
import uuid
from collections.abc import Iterator, Mapping
from concurrent import futures

from nibble_drake.analysis.studies.cases import _plain, _to_json, import_function
from nibble_drake.errors import InputError, SimulationError

STATUS_DONE = "done"
STATUS_FAILED = "failed"
STATUS_TIMEOUT = "timeout"
# Extra wall time (s) a process/Dask case gets beyond its timeout for the in-worker alarm
# to end it gracefully, before the worker process is killed from outside.
KILL_GRACE_S = 2.0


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

    With a timeout, at most ``jobs`` cases are in flight, so a case's start is known and
    its timeout is enforced: past ``timeout_s + KILL_GRACE_S`` the pool's processes are
    killed, the case is recorded as a timeout and the other in-flight cases are resubmitted
    to a new pool.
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
        """Yield ``(case, record)`` as cases finish (not in case order).

        A worker that dies (a crash in C++, out of memory) breaks the whole pool, and every
        case in flight fails with it. Those cases are then rerun one at a time in a new
        pool; a case that kills its worker when running alone is recorded as failed, the
        others run normally. So a crash is pinned on the case that causes it.
        """
        fixed = dict(study.fixed)
        todo = collections.deque(cases)
        suspects = collections.deque()  # in flight when a worker died: rerun alone
        inflight = {}  # future -> (case, start time, running alone)
        pool = self._pool or self._new_pool()
        limit = None if timeout_s is None else timeout_s + KILL_GRACE_S
        # Without a timeout, keep a second case queued per worker (no idle gap between
        # cases); with one, only running cases are in flight, so a start time is known.
        depth = self.jobs if limit else 2 * self.jobs

        def submit(case, alone):
            fut = pool.submit(run_case, study.case_function, case.params, fixed, timeout_s)
            inflight[fut] = (case, time.monotonic(), alone)

        def restart():
            nonlocal pool
            self._kill_pool()
            pool = self._new_pool()

        try:
            while todo or suspects or inflight:
                if suspects:
                    if not inflight:
                        submit(suspects.popleft(), True)
                else:
                    while todo and len(inflight) < depth:
                        submit(todo.popleft(), False)
                done, _ = futures.wait(list(inflight), timeout=0.2,
                                       return_when=futures.FIRST_COMPLETED)
                broken = False
                for fut in done:
                    case, start, alone = inflight.pop(fut)
                    try:
                        record = fut.result()
                    except futures.process.BrokenProcessPool:
                        broken = True
                        if not alone:
                            suspects.append(case)
                            continue
                        record = {"status": STATUS_FAILED, "result": None,
                                  "error": "the worker process died running this case "
                                           "(a crash or out of memory)",
                                  "wall_time_s": time.monotonic() - start}
                    yield case, record
                if broken:
                    suspects.extend(c for c, _, _ in inflight.values())
                    inflight.clear()
                    restart()
                    continue
                now = time.monotonic()
                late = [f for f, (_, s, _) in inflight.items() if limit and now - s > limit]
                if late:
                    for fut in late:
                        case, start, _ = inflight.pop(fut)
                        yield case, _timeout_record(timeout_s, now - start)
                    # The others in flight die with the pool: back to the front of the queue.
                    todo.extendleft(c for c, _, _ in reversed(list(inflight.values())))
                    inflight.clear()
                    restart()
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
        # One future for the whole dict (scattering a dict would scatter each value).
        fixed_future = self.client.scatter([fixed], broadcast=True)[0] if fixed else {}
        pending = {}
        # Unique keys: Dask would otherwise hand back a result held under the same key
        # from another study (or an earlier run) with the same case id.
        run_token = uuid.uuid4().hex[:8]
        for case in cases:
            fut = self.client.submit(_run_case_dask, study.case_function, case.params,
                                     fixed_future, timeout_s, key=f"case-{case.id}-{run_token}",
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
