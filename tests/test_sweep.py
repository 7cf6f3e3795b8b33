"""Study machinery: case ids, executors agree, atomic store, kill-and-resume, failures."""

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nibble_drake.analysis.studies import standin_cases
from nibble_drake.analysis.studies.sweep import (
    Case,
    ProcessExecutor,
    ResultStore,
    SerialExecutor,
    Study,
    make_executor,
    product_cases,
    run_study,
    stderr_progress,
)
from nibble_drake.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
TWO_DOF = "nibble_drake.analysis.studies.standin_cases:two_dof_response"
FLAKY = "nibble_drake.analysis.studies.standin_cases:flaky_response"
HANG = "nibble_drake.analysis.studies.standin_cases:hanging_case"


def acceptance_grid():
    """The acceptance sweep's grid: 60..85 mph by 1, 10..40 g by 10 (104 cases)."""
    return {"speed_mph": np.arange(60.0, 86.0, 1.0), "imbalance_g": np.arange(10.0, 41.0, 10.0)}


def sweep_study(**fixed):
    return Study("speed_sweep", TWO_DOF, product_cases(acceptance_grid()), fixed=fixed,
                 meta={"grid": {k: list(v) for k, v in acceptance_grid().items()}})


def assert_same_results(a, b):
    """Every output of every case equal to 1e-12 (relative) and the same keys."""
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        assert ra.keys() == rb.keys()
        for k in ra:
            assert ra[k] == pytest.approx(rb[k], rel=1e-12, abs=0.0), k


def test_case_id_is_canonical_and_hashable():
    a = Case.of({"speed_mph": 75.0, "imbalance_g": 20.0})
    b = Case.of({"imbalance_g": np.float64(20.0), "speed_mph": 75.0})
    assert a == b and hash(a) == hash(b) and a.id == b.id
    assert Case.of({"x": 0.1 + 0.2}).id != Case.of({"x": 0.3}).id  # exact floats
    assert json.loads(json.dumps(a.to_json())) == a.params
    assert len({a, b, Case.of({"x": 1})}) == 2
    with pytest.raises(InputError, match="speed_mph"):
        Case.of({"speed_mph": float("nan")})
    with pytest.raises(InputError, match="duplicate"):
        Study("s", TWO_DOF, [a, b])


@settings(max_examples=60, deadline=None)
@given(st.dictionaries(st.text(min_size=1, max_size=8),
                       st.one_of(st.floats(allow_nan=False, allow_infinity=False),
                                 st.integers(-10**6, 10**6), st.booleans(),
                                 st.text(max_size=8)), max_size=6))
def test_case_ids_survive_json_and_key_order(params):
    case = Case.of(params)
    back = Case.of(json.loads(json.dumps(case.to_json())))
    assert back == case and back.id == case.id
    assert Case.of(dict(reversed(list(params.items())))).id == case.id


def test_product_cases_order_first_axis_slowest():
    cases = product_cases({"a": [1.0, 2.0], "b": [10.0, 20.0, 30.0]})
    assert [(c.params["a"], c.params["b"]) for c in cases] == [
        (1.0, 10.0), (1.0, 20.0), (1.0, 30.0), (2.0, 10.0), (2.0, 20.0), (2.0, 30.0)]


def test_standin_matches_time_domain_integration():
    """The stand-in is a real forced response: integrate the ODE, fit the settled harmonic."""
    from scipy.integrate import solve_ivp

    p = dict(m1_kg=60.0, m2_kg=20.0, k1_n_m=1.6e5, k2_n_m=1.6e5, c1_n_s_m=150.0, c2_n_s_m=60.0)
    out = standin_cases.two_dof_response(speed_mph=75.0, imbalance_g=30.0)
    w = 2 * np.pi * out["wheel_frequency_hz"]
    f = out["force_n"]

    def rhs(t, y):
        x1, x2, v1, v2 = y
        a1 = (f * np.cos(w * t) - p["k1_n_m"] * x1 - p["k2_n_m"] * (x1 - x2)
              - p["c1_n_s_m"] * v1 - p["c2_n_s_m"] * (v1 - v2)) / p["m1_kg"]
        a2 = (p["k2_n_m"] * (x1 - x2) + p["c2_n_s_m"] * (v1 - v2)) / p["m2_kg"]
        return [v1, v2, a1, a2]

    period = 2 * np.pi / w
    t_end = 120 * period
    t = t_end - 20 * period + np.linspace(0, 20 * period, 2001)[:-1]
    sol = solve_ivp(rhs, (0, t_end), [0, 0, 0, 0], t_eval=t, rtol=1e-10, atol=1e-14,
                    method="DOP853")
    x2 = sol.y[1]
    amp = 2 * abs(np.mean(x2 * np.exp(-1j * w * t)))
    assert amp == pytest.approx(out["x2_m"], rel=1e-4)


def test_serial_and_process_pool_agree(tmp_path):
    study = sweep_study()
    serial = run_study(study, SerialExecutor())
    pool = ProcessExecutor(2)
    try:
        par = run_study(study, pool, ResultStore(tmp_path / "p"))
    finally:
        pool.close()
    assert par.computed == len(study.cases) == 104
    assert_same_results(serial.results(), par.results())
    # What the store holds reads back exactly too.
    stored = ResultStore(tmp_path / "p").records(study.cases)
    assert_same_results(serial.results(), [r["result"] for r in stored])
    assert [r["params"] for r in par.records] == [c.to_json() for c in study.cases]


@pytest.fixture(scope="module")
def dask_executor():
    """One two-worker LocalCluster for this module's Dask tests."""
    pytest.importorskip("distributed")
    executor = make_executor("dask", 2)
    yield executor
    executor.close()


def test_dask_local_cluster_agrees_with_serial(tmp_path, dask_executor):
    study = sweep_study()
    serial = run_study(study, SerialExecutor())
    assert len(dask_executor.client.scheduler_info()["workers"]) == 2
    outcome = run_study(study, dask_executor, ResultStore(tmp_path / "d"))
    assert outcome.computed == 104 and not outcome.failed
    assert_same_results(serial.results(), outcome.results())


def _driver(out_dir, counter, *, resume=False, jobs=2, sleep_s=0.0):
    target = ["--resume", str(out_dir)] if resume else ["--out", str(out_dir)]
    return [sys.executable, "-m", "nibble_drake.analysis.studies.sweep", "--case-function",
            TWO_DOF, "--name", "speed_sweep", "--grid", "speed_mph=60:85:1", "--grid",
            "imbalance_g=10:40:10", "--fixed", f"sleep_s={sleep_s!r}", "--fixed",
            f"counter_file={json.dumps(str(counter))}", "--jobs", str(jobs), "--json",
            *target]


def test_sigkill_halfway_then_resume_runs_only_missing(tmp_path):
    out, counter = tmp_path / "D", tmp_path / "count.txt"
    proc = subprocess.Popen(_driver(out, counter, sleep_s=0.05), cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if out.joinpath("cases").is_dir() and len(list(out.glob("cases/*.json"))) >= 52:
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its worker processes
    proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    done_before = {p.stem for p in out.glob("cases/*.json")}
    assert 40 <= len(done_before) < 104, len(done_before)
    # Atomic writes: every case file is complete JSON (temporaries are dot-files).
    for p in out.glob("cases/*.json"):
        assert json.loads(p.read_text())["status"] == "done"
    lines_before = len(counter.read_text().splitlines())

    rc = subprocess.run(_driver(out, counter, resume=True, sleep_s=0.05), cwd=ROOT,
                        capture_output=True, text=True, timeout=120)
    assert rc.returncode == 0, rc.stderr
    summary = json.loads(rc.stdout)
    missing = 104 - len(done_before)
    assert summary["n_computed"] == missing and summary["n_done"] == 104
    ran_now = counter.read_text().splitlines()[lines_before:]
    assert len(ran_now) == missing
    ids_now = {Case.of({"speed_mph": float(s), "imbalance_g": float(g)}).id
               for s, g in (line.split() for line in ran_now)}
    assert ids_now == {c.id for c in sweep_study().cases} - done_before
    assert not list(out.glob("cases/.*.tmp"))

    reference = run_study(sweep_study(sleep_s=0.0, counter_file=str(tmp_path / "c2")),
                          SerialExecutor())
    assert_same_results(reference.results(), summary["results"])
    csv_lines = (out / "results.csv").read_text().splitlines()
    assert len(csv_lines) == 105 and csv_lines[0].startswith("case_id,status,")


def test_resume_refuses_a_different_study(tmp_path):
    store_dir = tmp_path / "S"
    study = Study("s", TWO_DOF, product_cases({"speed_mph": [70.0, 75.0], "imbalance_g": [20.0]}))
    run_study(study, SerialExecutor(), ResultStore(store_dir))
    with pytest.raises(InputError, match="already holds a study.*--resume"):
        run_study(study, SerialExecutor(), ResultStore(store_dir))
    other = Study("s", TWO_DOF, product_cases({"speed_mph": [70.0, 80.0],
                                               "imbalance_g": [20.0]}))
    with pytest.raises(InputError, match="different study.*cases_hash"):
        run_study(other, SerialExecutor(), ResultStore(store_dir), resume=True)
    refixed = Study("s", TWO_DOF, study.cases, fixed={"m2_kg": 25.0})
    with pytest.raises(InputError, match="fixed_hash"):
        run_study(refixed, SerialExecutor(), ResultStore(store_dir), resume=True)
    with pytest.raises(InputError, match="nothing to resume"):
        run_study(study, SerialExecutor(), ResultStore(tmp_path / "empty"), resume=True)
    again = run_study(study, SerialExecutor(), ResultStore(store_dir), resume=True)
    assert again.computed == 0 and not again.failed


def test_failures_recorded_and_rerun_only_when_asked(tmp_path):
    grid = {"speed_mph": [70.0, 75.0], "imbalance_g": [20.0, 40.0]}
    study = Study("flaky", FLAKY, product_cases(grid), fixed={"nan_at_mph": 75.0})
    store = ResultStore(tmp_path / "F")
    outcome = run_study(study, SerialExecutor(), store)
    status = {(r["params"]["speed_mph"], r["params"]["imbalance_g"]): r for r in outcome.records}
    assert status[(70.0, 20.0)]["status"] == "done"
    assert "divergence at imbalance 40 g" in status[(70.0, 40.0)]["error"]
    assert status[(75.0, 20.0)]["status"] == "failed"
    assert "non-finite" in status[(75.0, 20.0)]["error"] and "a2_m_s2" in \
        status[(75.0, 20.0)]["error"]
    assert outcome.summary()["n_failed"] == 3
    assert store.read(study.cases[1])["status"] == "failed"  # on disk, with the message
    assert "divergence" in (tmp_path / "F" / "results.csv").read_text()
    assert run_study(study, SerialExecutor(), store, resume=True).computed == 0
    assert run_study(study, SerialExecutor(), store, resume=True,
                     rerun_failed=True).computed == 3


def test_stuck_case_ends_in_bounded_time_process_pool():
    """A case deaf to SIGALRM (like C code) is killed from outside; the others complete."""
    cases = [Case.of({"seconds": s, "deaf": True}) for s in (0.1, 60.0, 0.2, 0.3)]
    study = Study("hang", HANG, cases)
    pool = ProcessExecutor(2)
    t0 = time.monotonic()
    try:
        outcome = run_study(study, pool, timeout_s=1.0)
    finally:
        pool.close()
    assert time.monotonic() - t0 < 20
    assert [r["status"] for r in outcome.records] == ["done", "timeout", "done", "done"]
    assert "1 s timeout" in outcome.records[1]["error"]


def test_serial_timeout_stops_python_code():
    study = Study("hang", HANG, [Case.of({"seconds": 30.0}), Case.of({"seconds": 0.01})])
    t0 = time.monotonic()
    outcome = run_study(study, SerialExecutor(), timeout_s=0.5)
    assert time.monotonic() - t0 < 5
    assert [r["status"] for r in outcome.records] == ["timeout", "done"]


def test_leftover_temporaries_removed_on_resume(tmp_path):
    study = Study("s", TWO_DOF, product_cases({"speed_mph": [70.0], "imbalance_g": [20.0]}))
    store = ResultStore(tmp_path / "T")
    run_study(study, SerialExecutor(), store)
    junk = tmp_path / "T" / "cases" / ".abc.123.tmp"
    junk.write_text('{"id": "trunc')
    assert run_study(study, SerialExecutor(), store, resume=True).computed == 0
    assert not junk.exists()


def test_progress_reports_eta_to_the_stream():
    stream = io.StringIO()
    report = stderr_progress("sweep", stream=stream, min_interval_s=0.0, quiet_for_s=0.0)
    report(0, 4)
    time.sleep(0.05)
    report(2, 4)
    report(4, 4)
    lines = stream.getvalue().splitlines()
    assert "2/4 cases (50%)" in lines[1] and "ETA 0 s" in lines[1]
    assert lines[-1].endswith("done")
    quiet = io.StringIO()
    short = stderr_progress("x", stream=quiet)
    short(0, 2)
    short(2, 2)
    assert quiet.getvalue() == ""  # commands shorter than a couple of seconds stay silent


def test_make_executor_rejects_bad_options():
    with pytest.raises(InputError, match="--jobs"):
        make_executor("process", 0)
    with pytest.raises(InputError, match="--executor"):
        make_executor("mpi", 2)
    with pytest.raises(InputError, match="--scheduler"):
        make_executor("process", 2, "tcp://localhost:8786")
    assert isinstance(make_executor("serial", 3), ProcessExecutor)


def test_driver_bad_input_is_one_line_exit_2(tmp_path):
    p = subprocess.run([sys.executable, "-m", "nibble_drake.analysis.studies.sweep",
                        "--case-function", "nibble_drake.analysis.studies.standin_cases:nope",
                        "--grid", "speed_mph=70", "--json"], cwd=ROOT, capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 2 and p.stdout == ""
    assert len(p.stderr.strip().splitlines()) == 1 and "nope" in p.stderr


def test_absurd_stiffness_drake_case_fails_clearly_in_bounded_time():
    """A real Drake simulation crawling on an explicit integrator is stopped by the
    wall-clock monitor; the case is recorded as failed with the reason, the sane case runs."""
    drake = "nibble_drake.analysis.studies.standin_cases:drake_oscillator_case"
    cases = [Case.of({"stiffness_n_m": 1e4}), Case.of({"stiffness_n_m": 1e14})]
    study = Study("stiff", drake, cases, fixed={"integrator": "runge_kutta3", "budget_s": 1.0,
                                                  "accuracy": 1e-8})
    t0 = time.monotonic()
    outcome = run_study(study, SerialExecutor())
    assert time.monotonic() - t0 < 10
    sane, absurd = outcome.records
    assert sane["status"] == "done"
    # Drake's error-controlled integrator reproduces the analytic steady-state amplitude.
    assert sane["result"]["x_amplitude_m"] == pytest.approx(sane["result"]["x_analytic_m"],
                                                            rel=1e-3)
    assert absurd["status"] == "failed" and "wall-clock budget of 1 s exceeded" in \
        absurd["error"]


def test_stuck_case_ends_in_bounded_time_on_dask(dask_executor):
    cases = [Case.of({"seconds": s, "deaf": True}) for s in (0.1, 60.0, 0.2)]
    t0 = time.monotonic()
    outcome = run_study(Study("hang", HANG, cases), dask_executor, timeout_s=1.0)
    assert time.monotonic() - t0 < 20
    assert [r["status"] for r in outcome.records] == ["done", "timeout", "done"]


def test_a_directory_in_use_is_refused(tmp_path):
    study = Study("s", TWO_DOF, product_cases({"speed_mph": [70.0], "imbalance_g": [20.0]}))
    first = ResultStore(tmp_path / "L").open(study)
    try:
        with pytest.raises(InputError, match="in use by another running study"):
            ResultStore(tmp_path / "L").open(study, resume=True)
    finally:
        first.close()
    assert run_study(study, SerialExecutor(), ResultStore(tmp_path / "L"), resume=True).computed \
        == 1


def test_a_crashing_case_is_pinned_on_itself_and_the_others_complete():
    crash = "nibble_drake.analysis.studies.standin_cases:crashing_case"
    cases = [Case.of({"value": float(i), "crash": i == 2}) for i in range(6)]
    pool = ProcessExecutor(2)
    try:
        outcome = run_study(Study("crash", crash, cases), pool)
    finally:
        pool.close()
    assert [r["status"] for r in outcome.records] == ["done"] * 2 + ["failed"] + ["done"] * 3
    assert "worker process died" in outcome.records[2]["error"]
    assert [r["result"]["value"] for r in outcome.records if r["result"]] == [0, 1, 3, 4, 5]
