"""The benchmark cases. Each is a function(quick) -> dict of JSON-able results.

Every case measures its baseline in the same call, so the figures that matter are
ratios (wall per simulated second, error ratios, wall-time ratios), not absolute
timings of this machine. Peak memory is measured by the runner (one process per case).
"""

import importlib.util
import math
import time

import numpy as np

from nibble_drake import units
from nibble_drake.analysis.signals import order_amplitudes
from nibble_drake.analysis.time_domain.vehicle_run import simulate_vehicle
from nibble_drake.vehicle import load_vehicle

LADDER = (1e-3, 1e-4, 1e-5, 1e-6)
REFERENCE_ACCURACY = 1e-7
ORDER1_TOLERANCE = 0.01  # relative order-1 error that sets the accuracy


def _setup(quick):
    """Ladder/coupling run length (s), settle time (s) and accuracies."""
    if quick:
        return {"duration": 0.3, "settle": 0.1, "ladder": (1e-3, 1e-4), "ref": 1e-5,
                "main_duration": 0.3}
    return {"duration": 0.6, "settle": 0.25, "ladder": LADDER, "ref": REFERENCE_ACCURACY,
            "main_duration": 4.0}


def _simulate(vehicle, **kw):
    """simulate_vehicle, plus the CPU time (s) of this process spent in it.

    CPU time is reported beside wall time because the benchmark machine may be shared:
    wall time then measures the other jobs too, CPU time mostly does not.
    """
    c0 = time.process_time()
    run = simulate_vehicle(vehicle, **kw)
    run.summary["cpu_time_s"] = time.process_time() - c0
    return run


def _run_summary(run):
    s = run.summary
    integ = s["integrator"]
    return {"accuracy": integ["accuracy"], "scheme": integ["scheme"],
            "wall_s": s["wall_time_s"], "cpu_s": s["cpu_time_s"],
            "steps": integ["steps"], "derivative_evaluations": integ["derivative_evaluations"],
            "sw_accel_order1_dps2": s["sw_accel_order1_dps2"],
            "tie_rod_force_order1_N": s["tie_rod_force_order1_N"]}


def _derivative_cost_s(vehicle, *, n=200, sides=("left",), leaf="python"):
    """CPU time (s) of one derivative evaluation of the corner (or axle) diagram near its
    curb state, and the number of continuous states."""
    from nibble_drake.diagrams.corner import build_vehicle_model

    vm = build_vehicle_model(vehicle, sides=sides, leaf=leaf)
    ctx = vm.default_context()
    deriv = vm.diagram.AllocateTimeDerivatives()
    x0 = ctx.get_continuous_state_vector().CopyToVector()
    vm.diagram.CalcTimeDerivatives(ctx, deriv)  # warm up
    start = time.process_time()
    for i in range(n):
        x = x0.copy()
        x[i % x.size] += 1e-9 * (i + 1)  # a new state each time, as in an integrator
        ctx.SetContinuousState(x)  # (this invalidates every state-dependent cache entry)
        vm.diagram.CalcTimeDerivatives(ctx, deriv)
    return (time.process_time() - start) / n, int(x0.size)


def time_domain(quick=False):
    """Corner, 75 mph, 28 g left rim, default friction: accuracy ladder, then the long run."""
    cfg = _setup(quick)
    truck = load_vehicle()
    kw = {"model": "corner", "duration": cfg["duration"], "settle_s": cfg["settle"]}
    ref = _simulate(truck, accuracy=cfg["ref"], **kw)
    r_ref = ref.summary["sw_accel_order1_dps2"]
    ladder = []
    chosen = None
    for acc in cfg["ladder"]:
        row = _run_summary(_simulate(truck, accuracy=acc, **kw))
        row["order1_error"] = abs(row["sw_accel_order1_dps2"] - r_ref) / r_ref
        ladder.append(row)
        if chosen is None and row["order1_error"] < ORDER1_TOLERANCE:
            chosen = acc
    chosen = chosen if chosen is not None else cfg["ladder"][-1]
    alternatives = []
    for scheme in ("runge_kutta3",):
        row = _run_summary(_simulate(truck, accuracy=chosen, scheme=scheme, **kw))
        row["order1_error"] = abs(row["sw_accel_order1_dps2"] - r_ref) / r_ref
        alternatives.append(row)
    sim_s = cfg["main_duration"]
    forms = {}
    for model, sides in (("corner", ("left",)), ("axle", ("left", "right"))):
        for leaf in ("compiled", "python"):
            run = _simulate(truck, model=model, duration=sim_s, accuracy=chosen, leaf=leaf)
            m = _run_summary(run)
            per_eval, n_states = _derivative_cost_s(truck, sides=sides, leaf=leaf)
            forms[f"{model}_{leaf}"] = {
                **m, "model": model, "leaf": leaf, "duration_s": sim_s,
                "wall_per_simulated_s": m["wall_s"] / sim_s,
                "cpu_per_simulated_s": m["cpu_s"] / sim_s,
                "real_time_factor": sim_s / m["wall_s"],
                "real_time_factor_cpu": sim_s / m["cpu_s"],
                "evaluations_per_step": m["derivative_evaluations"] / max(m["steps"], 1),
                "steps_per_simulated_s": m["steps"] / sim_s,
                "continuous_states": n_states,
                "derivative_evaluation_s": per_eval,
                "evaluation_share_of_cpu": per_eval * m["derivative_evaluations"] / m["cpu_s"],
            }
    agreement = {}
    for model in ("corner", "axle"):
        c, p = forms[f"{model}_compiled"], forms[f"{model}_python"]
        agreement[model] = {
            key: abs(c[key] - p[key]) / abs(p[key])
            for key in ("sw_accel_order1_dps2", "tie_rod_force_order1_N")}
        agreement[model]["speedup_cpu"] = p["cpu_s"] / c["cpu_s"]
        agreement[model]["speedup_per_evaluation"] = (p["derivative_evaluation_s"]
                                                      / c["derivative_evaluation_s"])
    main = forms["corner_compiled"]
    targets = {"corner_real_time_factor_cpu": 1.0, "axle_real_time_factor_cpu": 0.25,
               "forms_agree_within": 1e-3}
    met = {"corner_real_time_factor_cpu": main["real_time_factor_cpu"] >= 1.0,
           "axle_real_time_factor_cpu": forms["axle_compiled"]["real_time_factor_cpu"] >= 0.25,
           "forms_agree_within": all(v <= 1e-3 for a in agreement.values()
                                     for k, v in a.items() if not k.startswith("speedup"))}
    return {
        "what": f"corner and axle, 75 mph, 28 g left rim, iwan friction, {sim_s:g} s "
                f"simulated, radau3 at the ladder's accuracy, compiled and python leaf "
                f"systems in the same run",
        "reference": {**_run_summary(ref), "duration_s": cfg["duration"]},
        "ladder": ladder,
        "ladder_duration_s": cfg["duration"],
        "chosen_accuracy": chosen,
        "scheme_alternatives": alternatives,
        "forms": forms,
        "agreement_compiled_vs_python": agreement,
        "run": main,
        "profile": {
            "continuous_states": main["continuous_states"],
            "derivative_evaluation_s": main["derivative_evaluation_s"],
            "evaluation_share_of_cpu": main["evaluation_share_of_cpu"],
            "evaluations_per_simulated_s": main["derivative_evaluations"] / sim_s,
            "wall_if_real_time_s": sim_s,
        },
        "target": "compiled: corner real_time_factor_cpu >= 1, axle >= 0.25; the two forms' "
                  "order-1 results within 0.1 %",
        "targets": targets,
        "targets_met": met,
        "target_met": all(met.values()),
    }


def _cosim_run(truck, *, rate, duration, accuracy, friction):
    from nibble_drake.diagrams.cosim import build_corner_cosim, initialize_corner_cosim
    from nibble_drake.simulation import simulator_config

    cs, h = build_corner_cosim(truck, exchange_rate_hz=rate, friction=friction,
                               simulator_config=simulator_config(
                                   accuracy=accuracy, max_step_size=1.0 / rate))
    initialize_corner_cosim(cs, h)
    ts, sw = [0.0], [cs.output("steering", "sw_angular_acceleration")[0]]

    def log(t):
        ts.append(t)
        sw.append(cs.output("steering", "sw_angular_acceleration")[0])

    start, c0 = time.perf_counter(), time.process_time()
    cs.advance_to(duration, on_exchange=log)
    return (np.array(ts), np.array(sw), time.perf_counter() - start,
            time.process_time() - c0)


def coupling(quick=False):
    """Monolithic corner vs the thesis's 250 Hz co-simulation against a tight reference."""
    cfg = _setup(quick)
    truck = load_vehicle()
    friction = "linear"
    dur, settle = cfg["duration"], cfg["settle"]
    kw = {"model": "corner", "duration": dur, "settle_s": settle, "friction": friction}
    ref = _simulate(truck, accuracy=cfg["ref"], **kw)
    wheel_hz = ref.wheel_hz

    def order1(t, y):
        return order_amplitudes(t, y, wheel_hz=wheel_hz, orders=(1,), settle_s=settle)[1]

    r1 = order1(ref.time, ref.channels["sw_angular_acceleration"]).amplitude
    out = {"what": f"corner 75 mph, 28 g, {friction} friction, {dur:g} s; reference: "
                   f"monolithic at accuracy {cfg['ref']:g}",
           "reference_order1_dps2": math.degrees(r1)}
    rows = {}
    for name, acc in (("monolithic", 1e-4), ("monolithic_tight", 1e-5)):
        run = _simulate(truck, accuracy=acc, **kw)
        y = run.channels["sw_angular_acceleration"]
        yr = np.interp(run.time, ref.time, ref.channels["sw_angular_acceleration"])
        a1 = order1(run.time, y).amplitude
        rows[name] = {"accuracy": acc, "wall_s": run.summary["wall_time_s"],
                      "cpu_s": run.summary["cpu_time_s"],
                      "order1_error": abs(a1 - r1) / r1,
                      "history_rms_error": float(np.sqrt(np.mean((y - yr) ** 2)
                                                         / np.mean(yr ** 2)))}
    for rate in (250.0,):
        t, y, wall, cpu = _cosim_run(truck, rate=rate, duration=dur, accuracy=1e-5,
                                friction=friction)
        yr = np.interp(t, ref.time, ref.channels["sw_angular_acceleration"])
        a1 = order1(t, y).amplitude
        rows[f"cosim_{rate:g}hz"] = {"accuracy": 1e-5, "exchange_rate_hz": rate,
                                     "wall_s": wall, "cpu_s": cpu,
                                     "order1_error": abs(a1 - r1) / r1,
                                     "history_rms_error": float(np.sqrt(
                                         np.mean((y - yr) ** 2) / np.mean(yr ** 2)))}
    out["runs"] = rows
    mono, co = rows["monolithic"], rows["cosim_250hz"]
    out["error_ratio_cosim_over_monolithic"] = co["order1_error"] / max(mono["order1_error"],
                                                                        1e-300)
    out["wall_ratio_monolithic_over_cosim"] = mono["wall_s"] / co["wall_s"]
    out["cpu_ratio_monolithic_over_cosim"] = mono["cpu_s"] / co["cpu_s"]
    out["target"] = "monolithic order-1 error >= 10x lower at no more wall time"
    out["target_met"] = bool(out["error_ratio_cosim_over_monolithic"] >= 10
                             and out["cpu_ratio_monolithic_over_cosim"] <= 1.0)
    return out


def peer(quick=False):
    """Steering rig (Drake LeafSystems, radau3) vs the scipy Radau oracle, same accuracy."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from oracles.steering_scipy import linear_case, sine_response

    from benchmarks.peer import first_harmonic, relative_error, rig_sine_response

    truck = load_vehicle()
    dur = 0.2 if quick else 2.0
    amp, freq = 66.723, 14.0
    p = linear_case(truck)
    rows = {}
    rig = None
    for tol in ((1e-6,) if quick else (1e-4, 1e-6, 1e-8)):
        rig = rig_sine_response(truck, amplitude_n=amp, frequency_hz=freq, duration_s=dur,
                                accuracy=tol)
        ref_t = rig["t"]
        orc = sine_response(p, amplitude_n=amp, frequency_hz=freq, duration_s=dur,
                            t_eval=ref_t, rtol=tol, atol=tol * 1e-3)
        rows[f"{tol:g}"] = {"tolerance": tol, "rig_wall_s": rig["wall_s"],
                            "rig_steps": rig["steps"],
                            "rig_derivative_evaluations": rig["derivative_evaluations"],
                            "scipy_wall_s": orc["wall_s"], "scipy_rhs_evaluations": orc["nfev"],
                            "rig_cpu_s": rig["cpu_s"], "scipy_cpu_s": orc["cpu_s"],
                            "wall_ratio_rig_over_scipy": rig["wall_s"] / orc["wall_s"],
                            "cpu_ratio_rig_over_scipy": rig["cpu_s"] / orc["cpu_s"],
                            "_rig": rig, "_orc": orc}
    tight = sine_response(p, amplitude_n=amp, frequency_hz=freq, duration_s=dur,
                          t_eval=rig["t"], rtol=1e-11, atol=1e-14)
    for row in rows.values():
        row["rig_error"] = relative_error(row.pop("_rig")["sw_angular_acceleration"],
                                          tight["sw_angular_acceleration"])
        row["scipy_error"] = relative_error(row.pop("_orc")["sw_angular_acceleration"],
                                            tight["sw_angular_acceleration"])
    # Matched error: the loosest rig tolerance at least as accurate as scipy at 1e-6.
    s_ref = rows["1e-06"]
    ok = [r for r in rows.values() if r["rig_error"] <= s_ref["scipy_error"]]
    matched = None
    if ok:
        r = max(ok, key=lambda r: r["tolerance"])
        matched = {"rig_tolerance": r["tolerance"], "rig_error": r["rig_error"],
                   "scipy_tolerance": 1e-6, "scipy_error": s_ref["scipy_error"],
                   "cpu_ratio_rig_over_scipy": r["rig_cpu_s"] / s_ref["scipy_cpu_s"]}
    periods = max(1, int(dur * freq / 4))
    h1 = first_harmonic(tight["t"], tight["sw_angular_acceleration"], freq, periods=periods)
    key = "1e-06"
    return {"what": f"steering rig, linear friction, 15 lbf at {freq:g} Hz from rest, "
                    f"{dur:g} s; errors: max |SW accel error| / max |SW accel| vs scipy "
                    f"Radau at rtol 1e-11",
            "runs": rows, "oracle_sw_accel_first_harmonic_dps2": math.degrees(h1),
            "wall_ratio_rig_over_scipy": rows[key]["wall_ratio_rig_over_scipy"],
            "cpu_ratio_rig_over_scipy": rows[key]["cpu_ratio_rig_over_scipy"],
            "matched_error": matched,
            "target": "rig no slower than the scipy peer (CPU-time ratio <= 1 at tol 1e-6)",
            "target_met": rows[key]["cpu_ratio_rig_over_scipy"] <= 1.0}


def _placeholder(module, target):
    present = importlib.util.find_spec(module) is not None
    return {"status": "not available",
            "reason": (f"{module} is present but this benchmark is not wired to it yet"
                       if present else f"{module} does not exist yet"),
            "module_present": present, "target": target, "target_met": None}


def sweep(quick=False):
    """60-85 mph, 26 speeds (corner, 28 g, iwan): periodic and linear against the time domain.

    The periodic (harmonic balance with describing functions) and linear (friction stuck)
    sweeps run over all 26 speeds; the time-domain baseline runs at a few of them (one in
    quick mode) with the same settings as ``simulate`` and gives the per-case speed-up and
    the agreement there.
    """
    from nibble_drake.analysis.linear.vehicle import order1_response

    vehicle = load_vehicle()
    speeds = [71.0 + 2 * k for k in range(6)] if quick else [60.0 + k for k in range(26)]
    out = {}
    for method in ("periodic", "linear"):
        t0, c0 = time.perf_counter(), time.process_time()
        values = [order1_response(vehicle, model="corner", speed=units.mph_to_mps(v),
                                  method=method, friction="iwan")["sw_accel_order1_dps2"]
                  for v in speeds]
        out[method] = {"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
                       "sw_accel_order1_dps2": values,
                       "critical_speed_mph": speeds[int(max(range(len(speeds)),
                                                            key=values.__getitem__))]}
    # Warm caches: the same periodic sweep again (what a study pays per extra sweep).
    t0 = time.perf_counter()
    for v in speeds:
        order1_response(vehicle, model="corner", speed=units.mph_to_mps(v), method="periodic",
                        friction="iwan")
    out["periodic"]["warm_wall_s"] = time.perf_counter() - t0
    # The study path (analysis.linear.vehicle.response.speed_sweep, used by sensitivity,
    # tolerance and population): one linearisation checked speed-independent at the
    # sweep's ends serves every speed, then one harmonic-balance solve per speed.
    from nibble_drake.analysis.linear.vehicle.response import speed_sweep

    t0, c0 = time.perf_counter(), time.process_time()
    shared = speed_sweep(vehicle, speeds, imbalance_g=28.0, model="corner", method="periodic",
                         friction_model="iwan")
    out["periodic"]["shared_linearisation_wall_s"] = time.perf_counter() - t0
    out["periodic"]["shared_linearisation_cpu_s"] = time.process_time() - c0
    out["periodic"]["shared_linearisation"] = bool(shared.shared_linearisation)
    out["periodic"]["shared_max_rel_diff"] = float(max(
        abs(a / b - 1.0) for a, b in zip(shared.sw_accel_dps2,
                                         out["periodic"]["sw_accel_order1_dps2"], strict=True)))
    check = [75.0] if quick else [65.0, 75.0, 85.0]
    rows = []
    t_time = 0.0
    for v in check:
        c0 = time.process_time()
        run = simulate_vehicle(vehicle, model="corner", speed=units.mph_to_mps(v),
                               friction="iwan", duration=1.2 if quick else 4.0)
        dt = time.process_time() - c0
        t_time += dt
        per = out["periodic"]["sw_accel_order1_dps2"][speeds.index(v)]
        rows.append({"speed_mph": v, "time_sw_accel_order1_dps2": run.summary[
            "sw_accel_order1_dps2"], "periodic_sw_accel_order1_dps2": per,
            "rel_diff": per / run.summary["sw_accel_order1_dps2"] - 1.0, "time_cpu_s": dt})
    per_case_time = t_time / len(check)
    per_case_periodic = out["periodic"]["cpu_s"] / len(speeds)
    worst = max(abs(r["rel_diff"]) for r in rows)
    speed_up = per_case_time / per_case_periodic
    return {"what": f"corner, 28 g left rim, iwan friction, {speeds[0]:g}-{speeds[-1]:g} mph "
                    f"({len(speeds)} speeds)",
            "periodic": out["periodic"], "linear": out["linear"], "time_domain_checks": rows,
            "speed_up_periodic_over_time_cpu": speed_up, "max_rel_diff_periodic_vs_time": worst,
            "target": "periodic >= 20x faster than time, within 5 %, sweep < 2 s",
            "target_met": bool(speed_up >= 20 and worst <= 0.05
                               and min(out["periodic"]["warm_wall_s"],
                                       out["periodic"]["shared_linearisation_wall_s"]) < 2.0)}


def diagnosis(quick=False):
    """Wall time of a 12-run diagnosis from a cold start (target under 2 minutes)."""
    import tempfile

    from nibble_drake.analysis.gap.checks.synth import synth_runs, write_synth
    from nibble_drake.analysis.gap.fit.diagnose import diagnose
    from nibble_drake.analysis.gap.io.runs import load_runs

    vehicle = load_vehicle()
    runs, _ = synth_runs(effect="steering_dissipation+strain_gauge_gain", seed=11,
                         runs="12", vehicle=vehicle)
    with tempfile.TemporaryDirectory() as tmp:
        write_synth(runs, {}, tmp)
        t0, c0 = time.perf_counter(), time.process_time()
        res = diagnose(load_runs(tmp), vehicle=vehicle)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"what": "12 synthetic runs (thesis case: steering dissipation + gauge gain 2), "
                    "cold start (every linearisation inside the timed part)",
            "wall_s": wall, "cpu_s": cpu, "effects": res["effects"],
            "shrink_fraction": res["shrink_fraction"], "target": "under 2 minutes",
            "target_met": bool(wall < 120.0)}


def diagnosis_time(quick=False):
    """``diagnose-check --truth time --cases 12`` (issue 17): blind cases from the Drake time
    domain of the axle (Iwan friction), 8 road runs each, 2 workers; quick: one case of 2
    runs. Target: accuracy >= 0.85."""
    from nibble_drake.analysis.gap.checks.truth_time import diagnose_check_time

    kw = {"cases": 1, "runs_spec": "road:62:L28@0,road:70:L28@0"} if quick else {"cases": 12}
    t0, c0 = time.perf_counter(), time.process_time()
    res = diagnose_check_time(seed=1, vehicle=load_vehicle(), workers=2, **kw)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"what": f"diagnose-check --truth time --cases {kw['cases']} --seed 1 --workers 2",
            "wall_s": wall, "cpu_s_main_process": cpu, "accuracy": res["accuracy"],
            "false_alarm_rate": res["false_alarm_rate"],
            "median_shrink_fraction": res["median_shrink_fraction"],
            "confusion": res["confusion"], "target": "accuracy >= 0.85",
            "target_met": bool(res["accuracy"] >= 0.85)}


def baseline(quick=False):
    """Import pydrake and nibble_drake, build and drop a corner: the memory baseline."""
    from nibble_drake.diagrams.corner import build_vehicle_model

    start = time.perf_counter()
    build_vehicle_model(load_vehicle(), sides=("left",)).default_context()
    return {"what": "process after importing pydrake and nibble_drake and building one corner",
            "build_wall_s": time.perf_counter() - start}


CASES = {"baseline": baseline, "time_domain": time_domain, "coupling": coupling,
         "peer": peer, "sweep": sweep, "diagnosis": diagnosis, "diagnosis_time": diagnosis_time}

OPT_IN = {"diagnosis_time": "about 40 min on 2 cores (12 cases of 8 time-domain runs)"}
"""Cases the default run leaves out (``--cases`` names them), with their cost."""
