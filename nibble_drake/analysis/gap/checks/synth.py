"""Synthetic measured runs from a withheld truth, in the documented run format.

The truth is the nominal vehicle with one effect of the library (or ``"none"``,
or an effect outside the library: :data:`OUTSIDE`), plus nuisance the
diagnosis must tolerate:

* parameter scatter: the vehicle's named build tolerance
  (:data:`~nibble_drake.analysis.gap.model.tolerance.TOLERANCES`: 3 % on rack mass, SW
  inertia, torsion-bar stiffness, hydraulic damping, tire force transmission; applied
  to the linearised model by ``tolerance_hook``: exact for the linear steering, a gain
  for the tire);
* per-channel sensor gain scatter (1 %), sensor noise (SensorParams rms),
  constant offsets;
* speed jitter: the true speed differs from the logged ``speed_mph`` by up to
  0.4 mph and wanders slowly (the wheel-angle channel records the true angle).

A road/shop item with tire pressures (``kpa=LEFT/RIGHT``) is the vehicle at those pressures
(``tire.inflation_pressure``), written in the run's ``tire_pressure_kpa``. When the two
wheels then roll at different rates (unequal pressures on the road: their effective rolling
radii differ, :mod:`nibble_drake.systems.tire.pressure`) the run is the drifting axle: each
wheel's angle at its own rate, and each channel the sum of each wheel's orders alone at its
own wheel frequency (``PhaseReference.alone``: superposition, as the drifting axle's fast
path), so the two logged wheel angles diverge and the channels beat. Such a run is recorded
over at least one beat period after the diagnosis's settling
(:func:`drifting_duration`, at most :data:`MAX_DRIFT_RECORD_S`).

Signals are order-1/2 sinusoids in the true wheel angle from the fast forward
model, sampled at 1 kHz, written by :func:`~nibble_drake.analysis.gap.io.runs.write_run`
in the units of the issue (deg/s^2, deg/s, N, m/s^2, rad). Measurement faults
(``faults``: polarity, unit confusion, swapped channels, DAQ delay, dropout, clipping;
:mod:`~.faults`) act on the logged channels after all this, with draws of their own. The
truth goes only to a separate key file (``truth.json``).
"""

import hashlib
import json
import math
from pathlib import Path

import numpy as np

from nibble_drake.analysis.gap.checks.faults import apply_faults, parse_faults
from nibble_drake.analysis.gap.io.runs import Imbalance, Run, Shaker, write_run
from nibble_drake.analysis.gap.io.specs import DEFAULT_RUNS, parse_runs, spec_run
from nibble_drake.analysis.gap.model.effects import EFFECTS
from nibble_drake.analysis.gap.model.forward import MODEL_OUTPUTS, ForwardModel, PhaseReference
from nibble_drake.analysis.gap.model.param_effects import (
    PARAM_PREFIX,
    SCALE_BOUNDS,
    ParameterEffect,
    valid_parameter,
)
from nibble_drake.analysis.gap.model.pressures import vehicle_at_run_pressures
from nibble_drake.analysis.gap.model.scaling import between
from nibble_drake.analysis.gap.model.tolerance import scatter_hook
from nibble_drake.errors import InputError
from nibble_drake.files import atomic_write_bytes
from nibble_drake.params import SensorParams
from nibble_drake.systems.sensors import CHANNEL_SENSORS, sensor_model
from nibble_drake.systems.tire import pressure as tire_pressure
from nibble_drake.units import MPH_TO_MPS

__all__ = ["MAX_DRIFT_RECORD_S", "OUTSIDE", "UNITS_OUT", "drifting_duration", "synth_runs",
           "truth_effects", "truth_values", "units_out", "write_synth"]

MAX_DRIFT_RECORD_S = 60.0
"""s: the longest record of a drifting synthetic run (a beat slower than 1 / 59.5 s, tires
within ~2 % of each other at 50 mph, is recorded over 60 s and may not drift by the half beat
the diagnosis needs to read it wheel by wheel, ``features.DRIFT_SPLIT_RAD``)."""

_DRIFT_SETTLE_S = 0.5  # s: diagnose's settling (its default settle_s)


def drifting_duration(duration_s, beat_hz):
    """s: the record of a run whose wheels beat at ``beat_hz`` (Hz): ``duration_s`` (s), or
    one beat period after the diagnosis's 0.5 s settling, rounded up to 0.5 s, whichever is
    longer, at most :data:`MAX_DRIFT_RECORD_S`."""
    if beat_hz <= 0:
        return float(duration_s)
    need = math.ceil(2.0 * (_DRIFT_SETTLE_S + 1.0 / beat_hz)) / 2.0
    return float(min(max(duration_s, need), max(duration_s, MAX_DRIFT_RECORD_S)))

UNITS_OUT = {"sw_angular_acceleration": "deg/s^2", "sw_angular_rate": "deg/s",
             "pinion_angular_rate": "deg/s", "knuckle_yaw_rate": "deg/s",
             "wheel_angle_left": "rad", "wheel_angle_right": "rad"}
"""The units synthetic runs are written in (the rest: m/s^2 for accelerations, else N)."""


def units_out(channels):
    """``{channel: unit}`` synthetic runs write their ``channels`` in (:data:`UNITS_OUT`)."""
    return {c: UNITS_OUT.get(c, "m/s^2" if "acceleration" in c else "N") for c in channels}


class DaqDelay:
    """Outside the library: a DAQ time delay ``delay_s`` on every channel (pure phase lag)."""

    name = "daq_delay"
    subsystem = "sensor"
    synth_magnitude = {"delay_s": 0.010}

    def post(self, phasors, values, *, run=None, wheel_hz=None):
        tau = values["delay_s"]
        return {c: {k: v * np.exp(-2j * np.pi * k * wheel_hz * tau) for k, v in d.items()}
                for c, d in phasors.items()}


class ExcitationError:
    """Outside the library: an unrecorded imbalance of the tire in phase with the weights:
    every channel scaled by one complex factor ``scale`` at ``phase_deg``."""

    name = "excitation_error"
    subsystem = "tire"
    synth_magnitude = {"scale": 1.5, "phase_deg": 20.0}

    def post(self, phasors, values, *, run=None, wheel_hz=None):
        g = values["scale"] * np.exp(1j * math.radians(values["phase_deg"]))
        return {c: {1: d[1] * g, 2: d[2]} for c, d in phasors.items()}


OUTSIDE = {"daq_delay": DaqDelay(), "excitation_error": ExcitationError()}
"""Truth effects outside the library (for diagnose-check: should come out 'unexplained')."""


def truth_effects(name):
    """The truth's effects: ``"none"``, one name, or names joined by ``+``; a parameter
    change is ``param:NAME=SCALE`` (NAME a dotted vehicle-file key, SCALE the factor,
    0.25-4; ``param:NAME`` alone: 0.5)."""
    if name == "none":
        return []
    out = []
    for part in str(name).split("+"):
        if part.startswith(PARAM_PREFIX):
            out.append(_param_truth(part))
        elif part in EFFECTS:
            out.append(EFFECTS[part])
        elif part in OUTSIDE:
            out.append(OUTSIDE[part])
        else:
            raise InputError(f"--effect: expected none, one of {', '.join(EFFECTS)} or "
                             f"{', '.join(OUTSIDE)} or param:NAME=SCALE (or names joined by "
                             f"+), got {part!r}")
    return out


def _param_truth(part):
    """``param:NAME[=SCALE]`` -> a :class:`ParameterEffect` whose synth scale is SCALE."""
    key, _, value = part[len(PARAM_PREFIX):].partition("=")
    try:
        valid_parameter(key.strip())
    except InputError as e:
        raise InputError(str(e).replace("--effects:", "--effect:", 1)) from None
    scale = 0.5
    if value:
        try:
            scale = float(value)
        except ValueError:
            scale = math.nan
        lo, hi = SCALE_BOUNDS
        if not (math.isfinite(scale) and lo <= scale <= hi):
            raise InputError(f"--effect: expected param:NAME=SCALE with SCALE {lo:g}-{hi:g}, "
                             f"got {part!r}")
    return ParameterEffect(key.strip(), synth_scale=scale)


def truth_values(effect, magnitude):
    """Effect parameter values at ``magnitude`` (0: nominal, 1: the typical visible size)."""
    if effect is None:
        return {}
    nominal = getattr(effect, "nominal", {k: 0.0 for k in effect.synth_magnitude})
    if effect.name == "excitation_error":
        nominal = {"scale": 1.0, "phase_deg": 0.0}
    vals = {}
    for k, v in effect.synth_magnitude.items():
        x = between(effect, k, nominal.get(k, 0.0), v, magnitude)  # log for a scale factor
        if hasattr(effect, "bounds") and k in effect.bounds:
            x = float(np.clip(x, *effect.bounds[k]))
        vals[k] = x
    return vals


def synth_runs(*, effect="none", magnitude=1.0, seed=0, runs=DEFAULT_RUNS, vehicle,
               forward=None, duration_s=3.0, sample_rate_hz=1000.0, scatter=0.03,
               truth_values_override=None, faults=None):
    """Synthetic runs and their truth.

    ``faults`` (a ``--fault`` string, :data:`~.faults.FAULT_SPEC_HELP`, or None) are applied
    to the logged channels after the physical synthesis, drawn from their own generator
    (``default_rng([seed, 7])``: the physical draws are those without faults); the truth's
    ``faults`` holds their records (empty without).

    Returns:
        (list of :class:`Run`, truth dict).
    """
    fault_list = (parse_faults(faults) if isinstance(faults, str) else list(faults)) \
        if faults else []  # a bad --fault before any work
    rng = np.random.default_rng(seed)
    effs = truth_effects(effect)
    values = {e.name: (truth_values_override or {}).get(e.name) or truth_values(e, magnitude)
              for e in effs}
    forward = forward or ForwardModel(vehicle)
    hook, scatter_draw = scatter_hook(rng, scatter)
    sensors = vehicle.sensors if hasattr(vehicle, "sensors") else SensorParams()
    gain_scatter = {c: 1.0 + rng.normal(0.0, 0.01) for c in MODEL_OUTPUTS}
    out = []
    items = runs if isinstance(runs, list | tuple) else parse_runs(runs)
    for spec in items:  # the vehicle's pressure laws, before any work
        if getattr(spec, "pressure", None) is not None:
            try:
                vehicle_at_run_pressures(vehicle, spec_run(spec))
            except InputError as e:
                raise InputError(f"--runs: item {spec.spec()!r}: "
                                 f"{str(e).split(': ', 2)[-1]}") from None
    for k, spec in enumerate(items):
        out.append(_synth_one(k, spec, forward, effs, values, hook, gain_scatter, sensors,
                              rng, vehicle, duration_s, sample_rate_hz))
    truth = {"effect": effect, "effects": [e.name for e in effs], "parameters": values,
             "magnitude": magnitude, "seed": seed,
             "subsystem": effs[0].subsystem if effs else "none",
             "subsystems": [e.subsystem for e in effs],
             "in_library": all(e.name in EFFECTS for e in effs) and bool(effs),
             "parameter_truth": any(getattr(e, "is_parameter", False) for e in effs),
             "scatter": scatter_draw, "faults": []}
    if fault_list:
        out, truth["faults"] = apply_faults(out, fault_list, np.random.default_rng([seed, 7]))
    return out, truth


def _synth_one(k, spec, forward, effs, values, hook, gain_scatter, sensors, rng, vehicle,
               duration_s, sample_rate_hz):
    """One synthetic run (road/shop: wheel angles of both wheels with a random offset;
    modal: the shaker force logged through its load cell)."""
    t = np.arange(int(duration_s * sample_rate_hz)) / sample_rate_hz
    # library effects and parameter changes (exact: re-linearised at the value, no grid)
    lib_effects = [(e, {**values[e.name], "_node": True} if e.is_parameter else values[e.name])
                   for e in effs if e.name not in OUTSIDE]
    imbalance = [Imbalance(w, m, a) for w, m, a in spec.weights]
    if spec.test == "modal":
        f_true, force = spec.shaker
        phase0 = rng.uniform(-math.pi, math.pi)
        meta = Run(name=f"run{k:02d}", test="modal", sample_rate_hz=sample_rate_hz,
                   time=np.arange(2.0), channels={},
                   shaker=Shaker(force, f_true, spec.side or "right"), rig=spec.rig)
        ref = PhaseReference(frequency_hz=f_true, side=None, offset_rad=None,
                             shaker_force=force * np.exp(1j * phase0))
        theta = 2 * math.pi * f_true * t
        h_lc = forward.sensor_response(CHANNEL_SENSORS["shaker_force"], sensors, f_true)
        extra = {"shaker_force": np.real(h_lc * ref.shaker_force * np.exp(1j * theta))
                 + rng.normal(0.0, sensor_model("load_cell", sensors)[3], t.size)}
        wheel_hz = f_true
    else:
        true_speed = spec.speed_mph + rng.uniform(-0.4, 0.4)
        pressure = None if getattr(spec, "pressure", None) is None else \
            dict(zip(("left", "right"), spec.pressure, strict=True))
        meta = Run(name=f"run{k:02d}", test=spec.test, sample_rate_hz=sample_rate_hz,
                   time=np.arange(2.0), channels={}, speed_mph=spec.speed_mph,
                   imbalance=imbalance, tire_pressure=pressure)
        if pressure is None:
            wheel_hz = true_speed * MPH_TO_MPS / (2 * math.pi * vehicle.tire.rolling_radius)
            ratio = 1.0
        else:  # each wheel at its own tire's rolling radius (shop: the reference radius)
            v_p = forward.run_vehicle(meta)
            f_side = {s: tire_pressure.wheel_hz(v_p, s, true_speed * MPH_TO_MPS, spec.test)
                      for s in ("left", "right")}
            wheel_hz, ratio = f_side["left"], f_side["right"] / f_side["left"]
            if ratio != 1.0:
                t = np.arange(int(drifting_duration(duration_s, abs(f_side["right"] - wheel_hz))
                                  * sample_rate_hz)) / sample_rate_hz
        offset = rng.uniform(0, 2 * math.pi)  # where the right wheel's mark is
        ref = PhaseReference(frequency_hz=wheel_hz, side="left", offset_rad=offset)
        wander_phase = rng.uniform(0, 2 * math.pi)
        freq = wheel_hz * (1.0 + 0.003 * np.sin(2 * math.pi * 0.4 * t + wander_phase))
        theta = 2 * math.pi * np.cumsum(freq) / sample_rate_hz
        theta -= theta[0]
        extra = {"wheel_angle_left": theta, "wheel_angle_right": ratio * theta + offset}
    if spec.test != "modal" and ratio != 1.0:  # the drifting axle: each wheel alone
        angles = {"left": theta, "right": extra["wheel_angle_right"]}
        parts = []
        for side in ("left", "right"):
            hz = wheel_hz * (ratio if side == "right" else 1.0)
            alone = PhaseReference(frequency_hz=hz, side=side, offset_rad=0.0, alone=True)
            p = forward.predict(meta, effects=lib_effects, core_hook=hook, reference=alone)
            for e in effs:
                if e.name in OUTSIDE:
                    p = e.post(p, values[e.name], wheel_hz=hz)
            parts.append((p, angles[side]))
    else:
        pred = forward.predict(meta, effects=lib_effects, core_hook=hook, reference=ref)
        for e in effs:
            if e.name in OUTSIDE:
                pred = e.post(pred, values[e.name], wheel_hz=wheel_hz)
        parts = [(pred, theta)]
    channels = dict(extra)
    for c in MODEL_OUTPUTS:
        noise = sensor_model(CHANNEL_SENSORS[c], sensors)[3]
        y = gain_scatter[c] * sum(np.real(p[c][1] * np.exp(1j * th))
                                  + np.real(p[c][2] * np.exp(2j * th)) for p, th in parts)
        y += rng.normal(0.0, noise, t.size) + rng.normal(0.0, 0.05 * noise + 1e-9)
        channels[c] = y
    units = units_out(channels)
    return Run(name=f"run{k:02d}", test=spec.test, sample_rate_hz=sample_rate_hz, time=t,
               channels=channels, units=units,
               speed_mph=None if spec.speed_mph is None else round(spec.speed_mph, 3),
               imbalance=imbalance, shaker=meta.shaker, rig=spec.rig if spec.test == "modal"
               else None, notes="synthetic (nibble-drake synth-measured)",
               tire_pressure=meta.tire_pressure)


def write_synth(runs, truth, out):
    """Write runs (NAME.json + NAME.csv) and ``truth.json`` (the key) into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    keyed = {k: v for k, v in truth.items() if k != "faults" or v}  # no faults: id as before
    key = json.dumps([keyed, [r.name for r in runs]], sort_keys=True, default=float)
    data_set = "synth-" + hashlib.sha256(key.encode()).hexdigest()[:12]
    for r in runs:  # one data set: the readers refuse a directory that mixes two
        r.data_set = data_set
    paths = [str(write_run(r, out / r.name)) for r in runs]
    truth = {**truth, "data_set": data_set, "runs": [r.name for r in runs]}
    atomic_write_bytes(out / "truth.json",
                       lambda fh: fh.write((json.dumps(truth, indent=2, default=float)
                                            + "\n").encode()))
    return paths
