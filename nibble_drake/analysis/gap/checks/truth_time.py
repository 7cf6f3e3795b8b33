"""Blind check with truths from the Drake time domain (``diagnose-check --truth time``).

The forward-model check (:mod:`~nibble_drake.analysis.gap.checks.check`) makes each case's
runs with the diagnosis's own fast model, so the model-form error between the
linearised axle with describing-function friction and the nonlinear vehicle is not
part of it. Here each case's runs come from
:func:`~nibble_drake.analysis.time_domain.vehicle_run.simulate_vehicle` of the front
axle (compiled leaf systems, the vehicle's own friction: the Iwan contacts by
default), and the truth's effect is a **physical change of the Vehicle** (or of its
sensors), so only effects that can be realised in the time domain take part
(:data:`TIME_EFFECTS`):

==========================  ==================================================
effect                      change of the Vehicle (the forward model's parameters)
==========================  ==================================================
``steering_dissipation``    ``steering.hydraulic_damping`` + rack damping (the
                            rack-housing damper; the housing's bushing is stiff, so
                            it acts as the forward model's rack-to-ground damper)
``driver_hands``            ``steering.sw_inertia`` + inertia,
                            ``column_mount_stiffness`` + stiffness,
                            ``column_bearing_damping`` + damping
``strain_gauge_gain``       the logged tie-rod signals x gain (before the sensor's
                            filter and noise: a calibration error)
``tire_lateral_force``      ``tire.cornering_stiffness`` x cornering scale
``sensor_filter``           ``sensors.bandwidth_hz`` = bandwidth (every channel's
                            low pass)
``none``                    nothing (the false-alarm control)
==========================  ==================================================

Not realisable here (no Vehicle parameter is that effect): ``misalignment`` (the
time-domain tie rod is along the rack), ``chassis_mode`` (no chassis compliance),
``kingpin_friction`` (no ball-joint friction), ``presliding_friction`` (defined
relative to the nominal's friction state), ``second_order_excitation`` (a hub force
the tire model would have to be given as a radial stiffness variation; left out).

Runs (``--runs``: road/shop items; modal runs are refused): each is the axle at the
run's speed (the true speed within 0.4 mph of the logged one) with its wheel weights,
the first :data:`SETTLE_S` cut, :data:`RECORD_S` logged at 1 kHz through every
channel's sensor model with noise and a 1 % gain scatter per channel, both wheel
angles logged. They are written in the documented format, the key deleted, read back
and diagnosed (``diagnose`` discards a further quarter of the record, 0.25 s) by a
``ForwardModel(vehicle, refit_friction=True)`` (the contacts re-solved by harmonic
balance at every trial: the truth's effect changes how far the contacts slip).
"""

import dataclasses as dc
import math
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from nibble_drake.analysis.gap.model.effects import EFFECTS
from nibble_drake.errors import InputError

__all__ = ["REALISATION", "RECORD_S", "SETTLE_S", "TD_NAMES", "TIME_CYCLE", "TIME_EFFECTS",
           "TIME_FAULT_CASES", "TIME_RUNS", "diagnose_check_time", "realise", "time_case_list",
           "time_domain_runs", "time_fault_case_list", "time_run", "time_truth_runs"]

TIME_EFFECTS = ("steering_dissipation", "driver_hands", "strain_gauge_gain",
                "tire_lateral_force", "sensor_filter")
"""Library effects realisable as a change of the time-domain Vehicle (see :func:`realise`)."""

REALISATION = {
    "steering_dissipation": "steering.hydraulic_damping + rack_damping_Ns_per_m",
    "driver_hands": "steering.sw_inertia + inertia_kgm2, steering.column_mount_stiffness + "
                    "stiffness_Nm_per_rad, steering.column_bearing_damping + damping_Nms_per_rad",
    "strain_gauge_gain": "logged tie_rod_force_left/right x gain (before the sensor model)",
    "tire_lateral_force": "tire.cornering_stiffness x cornering_scale",
    "sensor_filter": "sensors.bandwidth_hz = bandwidth_hz",
    "none": "no change"}
"""How each effect of :data:`TIME_CYCLE` is realised (the JSON's ``realisation``)."""

TIME_CYCLE = TIME_EFFECTS + ("none",)
"""The case cycle of ``diagnose-check --truth time``."""

SETTLE_S = 0.5
"""s simulated and cut before the record. ``diagnose`` cuts a further quarter of the
record, so its window starts 0.75 s into the simulation; measured (55 and 68 mph, 28 g,
Iwan): the order-1 SW acceleration of a 1 s window starting at 0.5 s is within 0.4 % of
a 3-4 s window's, at 1.0 s within 0.02 % (docs/gap.md)."""

RECORD_S = 1.0
"""s of record written per run (``diagnose`` analyses the last 0.75 s: 7-11 wheel
revolutions at 50-80 mph)."""

TIME_RUNS = "8"
"""The default ``--runs`` of ``--truth time``: 8 road runs 50-80 mph (28 g at 0 deg and
20 g at 120 deg on the left rim), as the model check's 12 but fewer (the time domain is
the cost)."""


TD_NAMES = {"uca_acceleration_x_left": "uca_acceleration_x",
             "uca_acceleration_y_left": "uca_acceleration_y",
             "lca_acceleration_x_left": "lca_acceleration_x",
             "lca_acceleration_y_left": "lca_acceleration_y",
             "knuckle_yaw_rate_left": "knuckle_yaw_rate"}
"""Time-domain channel names -> the toolkit's (the left corner's instruments)."""


def realise(vehicle, effect, values):
    """The truth's Vehicle and tie-rod gauge gain for a library effect at ``values``.

    Args:
        vehicle: the nominal :class:`~nibble_drake.params.Vehicle`.
        effect: a name of :data:`TIME_EFFECTS` or ``"none"``.
        values: the effect's parameter values (its ``parameters``, SI as named).

    Returns:
        (changed Vehicle, gauge gain on the logged tie-rod forces, -).
    """
    if effect == "none":
        return vehicle, 1.0
    if effect not in TIME_EFFECTS:
        raise InputError(f"--truth time: effect {effect!r} has no time-domain form (expected "
                         f"one of {', '.join(TIME_CYCLE)})")
    st, tire = vehicle.steering, vehicle.tire
    if effect == "steering_dissipation":
        return dc.replace(vehicle, steering=dc.replace(
            st, hydraulic_damping=st.hydraulic_damping + values["rack_damping_Ns_per_m"])), 1.0
    if effect == "driver_hands":
        return dc.replace(vehicle, steering=dc.replace(
            st, sw_inertia=st.sw_inertia + values["inertia_kgm2"],
            column_mount_stiffness=st.column_mount_stiffness + values["stiffness_Nm_per_rad"],
            column_bearing_damping=st.column_bearing_damping
            + values["damping_Nms_per_rad"])), 1.0
    if effect == "strain_gauge_gain":
        return vehicle, float(values["gain"])
    if effect == "tire_lateral_force":
        return dc.replace(vehicle, tire=dc.replace(
            tire, cornering_stiffness=tire.cornering_stiffness * values["cornering_scale"])), 1.0
    # sensor_filter
    return dc.replace(vehicle, sensors=dc.replace(
        vehicle.sensors, bandwidth_hz=values["bandwidth_hz"])), 1.0


def time_case_list(n, seed):
    """The ``n`` case descriptions (effect, magnitude, seed, angle_deg) of a time check:
    :data:`TIME_CYCLE` cycled, magnitude 0.7-1.3 x the typical visible size."""
    rng = np.random.default_rng(seed)
    return [{"effect": TIME_CYCLE[i % len(TIME_CYCLE)],
             "magnitude": float(rng.uniform(0.7, 1.3)),
             "seed": int(rng.integers(0, 2**31 - 1)),
             "angle_deg": float(rng.uniform(0, 360))} for i in range(n)]


def check_time_runs(specs):
    """Refuse run specs the time truth cannot make (modal runs): InputError naming --runs."""
    bad = [s.spec() for s in specs if s.test not in ("road", "shop")]
    if bad:
        raise InputError(f"--runs: --truth time makes road/shop runs only (the axle rolling "
                         f"in the time domain), got {', '.join(bad[:3])}")


def time_run(spec, vehicle, *, gauge_gain=1.0, seed=0, name="td00", settle_s=SETTLE_S,
             record_s=RECORD_S, gain_scatter=0.01, speed_jitter_mph=0.4, accuracy=1e-5,
             friction=None):
    """One measured-like run of ``vehicle`` from the Drake time domain of the axle.

    Args:
        spec: a road/shop :class:`~nibble_drake.analysis.gap.checks.synth.RunSpec`.
        vehicle: the truth's Vehicle (its friction model, its sensors).
        gauge_gain: factor on both logged tie-rod forces (before the sensor model).
        seed: noise, gain-scatter and speed seed.
        settle_s: s simulated and cut first; record_s: s written.
        gain_scatter: relative rms of the per-channel sensor gain error.
        speed_jitter_mph: the true speed is the logged one + uniform(-x, x) mph.
        friction: the friction model of the simulation (None: the vehicle's).

    Returns:
        :class:`~nibble_drake.analysis.gap.io.runs.Run` (SI channels, units as synth-measured).
    """
    from nibble_drake.analysis.gap.checks.synth import units_out
    from nibble_drake.analysis.gap.io.runs import Imbalance, Run
    from nibble_drake.analysis.gap.model.forward import MODEL_OUTPUTS
    from nibble_drake.analysis.time_domain.vehicle_run import simulate_vehicle
    from nibble_drake.params import Nonuniformity
    from nibble_drake.systems.sensors import CHANNEL_SENSORS, apply_sensor
    from nibble_drake.units import MPH_TO_MPS

    check_time_runs([spec])
    rng = np.random.default_rng(seed)
    nu = {side: Nonuniformity() for side in ("left", "right")}
    for wheel, m, a in spec.weights:
        nu[wheel] = Nonuniformity(rim_mass=m * 1e-3, rim_angle=math.radians(a))
    true_mph = spec.speed_mph + rng.uniform(-speed_jitter_mph, speed_jitter_mph)
    sim = simulate_vehicle(vehicle, model="axle", speed=true_mph * MPH_TO_MPS,
                           condition=spec.test, friction=friction, duration=settle_s + record_s,
                           settle_s=settle_s, accuracy=accuracy, nonuniformity=nu,
                           leaf="compiled")
    raw = sim.scalar_channels()
    t = np.asarray(sim.time)
    keep = t >= t[0] + settle_s - 1e-9
    channels = {w: np.asarray(raw[w])[keep] for w in ("wheel_angle_left", "wheel_angle_right")}
    for name_raw, y in raw.items():
        c = TD_NAMES.get(name_raw, name_raw)
        if c not in MODEL_OUTPUTS:
            continue
        y = np.asarray(y, dtype=float)
        if c.startswith("tie_rod_force"):
            y = gauge_gain * y
        y = (1.0 + rng.normal(0.0, gain_scatter)) * y
        channels[c] = apply_sensor(t, y, CHANNEL_SENSORS[c], vehicle.sensors, rng)[keep]
    tt = t[keep] - t[keep][0]
    units = units_out(channels)
    return Run(name=name, test=spec.test, sample_rate_hz=1.0 / float(np.mean(np.diff(tt))),
               time=tt, channels=channels, units=units, speed_mph=round(spec.speed_mph, 3),
               imbalance=[Imbalance(w, m, a) for w, m, a in spec.weights],
               notes=f"synthetic, Drake time domain (axle, friction "
                     f"{friction or vehicle.friction.model}), nibble-drake diagnose-check "
                     f"--truth time")


def time_domain_runs(*, vehicle, speeds_mph, mass_g=28.0, angle_deg=0.0, weights=None,
                     friction="linear", duration_s=2.5, settle_s=1.5, seed=0, accuracy=1e-5):
    """Slow: measured-like road runs of the nominal ``vehicle`` itself from the Drake time
    domain, one per speed (mph): :func:`time_run` with wheel weights ``weights``
    (``[(wheel, grams, deg)]``, default ``mass_g`` at ``angle_deg`` on the left rim),
    ``friction`` (default ``"linear"``), the first ``settle_s`` of ``duration_s`` cut, the
    logged speed the true one and no gain scatter (the sensor models' noise only)."""
    from nibble_drake.analysis.gap.io.specs import RunSpec

    weights = tuple(tuple(w) for w in (weights or [("left", mass_g, angle_deg)]))
    rng = np.random.default_rng(seed)
    return [time_run(RunSpec("road", float(speed), weights), vehicle, friction=friction,
                     seed=int(rng.integers(0, 2**31 - 1)), name=f"td{k:02d}",
                     settle_s=settle_s, record_s=duration_s - settle_s, gain_scatter=0.0,
                     speed_jitter_mph=0.0, accuracy=accuracy)
            for k, speed in enumerate(speeds_mph)]


def _truth(case, vehicle):
    """(truth Vehicle, gauge gain, truth dict) of a case; its ``effect`` one name of
    :data:`TIME_CYCLE` or several joined by ``+`` (each realised in turn, the gauge gains
    multiplied), each at the case's magnitude."""
    from nibble_drake.analysis.gap.checks.synth import truth_values

    names = [n for n in case["effect"].split("+") if n != "none"]
    truth_vehicle, gain, params = vehicle, 1.0, {}
    for name in names:
        eff = EFFECTS.get(name)
        values = truth_values(eff, case["magnitude"]) if eff is not None else {}
        truth_vehicle, g = realise(truth_vehicle, name, values)
        gain *= g
        if eff is not None:
            params[name] = values
    first = EFFECTS.get(names[0]) if names else None
    truth = {"effect": case["effect"], "effects": names, "parameters": params,
             "magnitude": case["magnitude"], "seed": case["seed"],
             "subsystem": first.subsystem if first is not None else "none",
             "in_library": bool(names) and all(n in EFFECTS for n in names),
             "source": "time_domain",
             "faults": []}
    return truth_vehicle, gain, truth


TIME_FAULT_CASES = (
    ("none", "polarity:tie_rod_force_right"),
    ("steering_dissipation", "polarity:tie_rod_force_right"),
    ("none", "unit"),
    ("steering_dissipation", "swap"),
    ("none", "unit:sw_angular_acceleration"),
    ("none", None),
)
"""The cycle of ``diagnose-check --truth time --faults``: (effect, ``--fault`` items or None)
(a fault alone on the nominal vehicle, a fault beside the extra damping, a clean nominal
control): the right tie-rod gauge reversed, both tie rods in lbf labelled N, the tie rods
swapped, the SW acceleration in deg/s^2 labelled rad/s^2."""


def time_fault_case_list(n, seed):
    """The ``n`` cases of ``--truth time --faults`` (:data:`TIME_FAULT_CASES` cycled; draws
    as :func:`time_case_list`'s)."""
    cases = time_case_list(n, seed)
    for i, c in enumerate(cases):
        c["effect"], c["faults"] = TIME_FAULT_CASES[i % len(TIME_FAULT_CASES)]
    return cases


def _run_jobs(case, k_case, vehicle, specs, record_s=RECORD_S):
    """The (args) of :func:`_run_worker` for each run of a case."""
    truth_vehicle, gain, _ = _truth(case, vehicle)
    runs = [s.rotated(case["angle_deg"]) for s in specs]
    return [(k_case, j, spec, truth_vehicle, gain, case["seed"] * 1000 + j, record_s)
            for j, spec in enumerate(runs)]


def _run_worker(args):
    k_case, j, spec, truth_vehicle, gain, seed, record_s = args
    return k_case, j, time_run(spec, truth_vehicle, gauge_gain=gain, seed=seed,
                               name=f"run{j:02d}", record_s=record_s)


def time_truth_runs(case, vehicle, runs_spec="12", *, record_s=RECORD_S, workers=1):
    """A case's runs and its truth dict (``case`` as :func:`time_case_list`'s items;
    ``workers`` > 1: a process pool over the runs)."""
    from nibble_drake.analysis.gap.io.specs import parse_runs

    specs = parse_runs(runs_spec)
    check_time_runs(specs)
    jobs = _run_jobs(case, 0, vehicle, specs, record_s)
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            runs = [r[2] for r in pool.map(_run_worker, jobs)]
    else:
        runs = [_run_worker(a)[2] for a in jobs]
    return runs, _truth(case, vehicle)[2]


def diagnose_time_case(case, runs, vehicle, forward):
    """A case's runs (its ``faults``, if any, applied to the logged channels first, with
    the synthesis's own draws) diagnosed blind (:func:`~nibble_drake.analysis.gap.checks.
    check.diagnose_blind`); the scored record, with the truth's and the fitted parameters
    (and, for a case with a ``faults`` key, ``truth_faults`` and ``named_faults``)."""
    from nibble_drake.analysis.gap.checks.check import case_record, diagnose_blind, fault_record
    from nibble_drake.analysis.gap.checks.faults import apply_faults

    truth = _truth(case, vehicle)[2]
    if case.get("faults"):
        runs, truth["faults"] = apply_faults(runs, case["faults"],
                                             np.random.default_rng([case["seed"], 7]))
    result, wall = diagnose_blind(runs, truth, vehicle=vehicle, forward=forward,
                                  seed=case["seed"])
    record = {**case_record(case, truth, result),
              # one effect: its values (as before); several: {effect: values}
              "truth_parameters": truth["parameters"].get(case["effect"], truth["parameters"]),
              "parameters": result.get("parameters", {}), "diagnose_wall_s": round(wall, 2)}
    if "faults" in case:
        record.update(fault_record(truth, result))
    return record


def diagnose_check_time(*, cases, seed, vehicle, workers=2, runs_spec=TIME_RUNS, progress=None,
                        forward=None, faults=False):
    """``diagnose-check --truth time``: the score dict (as the model check's, plus
    ``truth``, ``effects`` (the cycle), ``settle_s``, ``record_s``, ``wall_time_s``).

    The runs of all cases go to a pool of ``workers`` processes (the time domain is the
    cost); each case is diagnosed in this process as soon as its runs are in.
    """
    from nibble_drake.analysis.gap.checks.check import fault_score, score
    from nibble_drake.analysis.gap.io.specs import parse_runs
    from nibble_drake.analysis.gap.model.forward import ForwardModel
    from nibble_drake.progress import Progress

    say = progress or (lambda _m: None)
    start = time.perf_counter()
    specs = parse_runs(runs_spec)
    check_time_runs(specs)
    todo = (time_fault_case_list if faults else time_case_list)(cases, seed)
    forward = forward or ForwardModel(vehicle, refit_friction=True)
    jobs = [a for k, c in enumerate(todo) for a in _run_jobs(c, k, vehicle, specs)]
    got = {k: {} for k in range(len(todo))}
    records = [None] * len(todo)
    with Progress(len(jobs) + len(todo), "diagnose-check --truth time (runs + cases)") as prog:
        def finish(k):
            rec = diagnose_time_case(todo[k], [got[k][j] for j in sorted(got[k])], vehicle,
                                     forward)
            records[k] = rec
            prog.update()
            say(f"diagnose-check: case {k + 1}/{len(todo)} {rec['truth']} -> "
                f"{','.join(rec['named'])} (shrink {rec['shrink_fraction']:.2f})")

        def collect(result):
            k, j, run = result
            got[k][j] = run
            prog.update()
            if len(got[k]) == len(specs):
                finish(k)

        if workers > 1:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                for result in pool.map(_run_worker, jobs):
                    collect(result)
        else:
            for a in jobs:
                collect(_run_worker(a))
    out = fault_score(records) if faults else score(records)
    out.update({"truth": "time", "effects": list(TIME_CYCLE), "realisation": REALISATION,
                "settle_s": SETTLE_S,
                "record_s": RECORD_S, "forward": "ForwardModel(refit_friction=True)",
                "wall_time_s": round(time.perf_counter() - start, 1)})
    return out
