"""Synthetic measured runs from a withheld truth, in the documented run format.

The truth is the nominal vehicle with one effect of the library (or ``"none"``,
or an effect outside the library: :data:`OUTSIDE`), plus nuisance the
diagnosis must tolerate:

* parameter scatter: the vehicle's named build tolerance
  (:data:`~nibble_drake.analysis.gap.tolerance.TOLERANCES`: 3 % on rack mass, SW
  inertia, torsion-bar stiffness, hydraulic damping, tire force transmission; applied
  to the linearised model by ``tolerance_hook``: exact for the linear steering, a gain
  for the tire);
* per-channel sensor gain scatter (1 %), sensor noise (SensorParams rms),
  constant offsets;
* speed jitter: the true speed differs from the logged ``speed_mph`` by up to
  0.4 mph and wanders slowly (the wheel-angle channel records the true angle).

Signals are order-1/2 sinusoids in the true wheel angle from the fast forward
model, sampled at 1 kHz, written by :func:`~nibble_drake.analysis.gap.runs.write_run`
in the units of the issue (deg/s^2, deg/s, N, m/s^2, rad). The truth goes only
to a separate key file (``truth.json``).
"""

import dataclasses as dc
import hashlib
import json
import math
from pathlib import Path

import numpy as np

from nibble_drake.analysis.gap.effects import EFFECTS
from nibble_drake.analysis.gap.forward import MODEL_OUTPUTS, ForwardModel, PhaseReference
from nibble_drake.analysis.gap.param_effects import (
    PARAM_PREFIX,
    SCALE_BOUNDS,
    ParameterEffect,
    valid_parameter,
)
from nibble_drake.analysis.gap.runs import RIGS, Imbalance, Run, Shaker, write_run
from nibble_drake.analysis.gap.tolerance import TOLERANCES, tolerance_hook
from nibble_drake.errors import InputError
from nibble_drake.files import atomic_write_bytes
from nibble_drake.params import SensorParams
from nibble_drake.systems.sensors import CHANNEL_SENSORS, sensor_model
from nibble_drake.units import MPH_TO_MPS

__all__ = ["DEFAULT_RUNS", "OUTSIDE", "RUNS_SPEC_HELP", "RunSpec", "parse_runs", "synth_runs",
           "time_domain_runs", "write_synth"]

DEFAULT_RUNS = "12"
UNITS_OUT = {"sw_angular_acceleration": "deg/s^2", "sw_angular_rate": "deg/s",
             "pinion_angular_rate": "deg/s", "knuckle_yaw_rate": "deg/s",
             "wheel_angle_left": "rad", "wheel_angle_right": "rad"}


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


RUNS_SPEC_HELP = (
    "N (N road runs 50-80 mph, left-wheel weights 28 g at 0 deg and 20 g at 120 deg) or a "
    "comma list of items: road|shop:SPEED_MPH:MASS_G:ANGLE_DEG (left wheel), "
    "road|shop:SPEED_MPH:WEIGHTS with WEIGHTS = L28@0, R28@180 or L28@0+R28@180 "
    "(wheel L/R, grams @ degrees), modal:FREQ_HZ:FORCE_N[:RIG] (shaker at the outer tie-rod end; "
    "RIG steering (default), vehicle_one_knuckle or axle)")
"""The ``--runs`` grammar (docs/gap.md)."""


@dc.dataclass(frozen=True)
class RunSpec:
    """One synthetic run: ``test``, ``speed_mph`` (None for modal), ``weights``
    ((wheel, mass_g, angle_deg), ...), ``shaker`` ((frequency_hz, force_N) or None),
    ``rig`` (modal: the test setup, runs.RIGS; None = the default, not written)."""

    test: str
    speed_mph: float | None
    weights: tuple = ()
    shaker: tuple | None = None
    rig: str | None = None

    def rotated(self, deg):
        """The same run with every weight angle turned by ``deg``."""
        return dc.replace(self, weights=tuple((w, m, (a + deg) % 360) for w, m, a in
                                              self.weights))

    def spec(self):
        """This run as a ``--runs`` item."""
        if self.test == "modal":
            rig = f":{self.rig}" if self.rig else ""
            return f"modal:{self.shaker[0]:g}:{self.shaker[1]:g}{rig}"
        w = "+".join(f"{'L' if wh == 'left' else 'R'}{m:g}@{a:g}" for wh, m, a in self.weights)
        return f"{self.test}:{self.speed_mph:g}:{w}"


def _num(text, item):
    try:
        x = float(text)
    except ValueError:
        raise InputError(f"--runs: expected a number, got {text!r} in {item!r}") from None
    if not math.isfinite(x):
        raise InputError(f"--runs: expected a finite number, got {text!r} in {item!r}")
    return x


def parse_runs(spec):
    """``--runs`` -> list of :class:`RunSpec` (grammar: :data:`RUNS_SPEC_HELP`)."""
    spec = str(spec).strip()
    if spec.isdigit():
        n = int(spec)
        if n < 2:
            raise InputError(f"--runs: expected at least 2 runs, got {n}")
        first = (n + 1) // 2
        out = [RunSpec("road", float(s), (("left", 28.0, 0.0),))
               for s in np.linspace(50, 80, first)]
        out += [RunSpec("road", float(s), (("left", 20.0, 120.0),))
                for s in np.linspace(52.5, 77.5, n - first)]
        return out
    out = []
    for item in spec.split(","):
        item = item.strip()
        parts = item.split(":")
        if parts[0] == "modal":
            if len(parts) not in (3, 4):
                raise InputError(f"--runs: expected modal:FREQ_HZ:FORCE_N[:RIG], got {item!r}")
            f, force = _num(parts[1], item), _num(parts[2], item)
            if not 1 <= f <= 100 or force <= 0:
                raise InputError(f"--runs: expected a shaker frequency 1-100 Hz and a force "
                                 f"> 0 N in {item!r}")
            rig = parts[3].strip().lower() if len(parts) == 4 else None
            if rig is not None and rig not in RIGS:
                raise InputError(f"--runs: expected a rig {', '.join(RIGS)}, got "
                                 f"{parts[3]!r} in {item!r}")
            out.append(RunSpec("modal", None, (), (f, force), rig))
            continue
        if parts[0] not in ("road", "shop") or len(parts) not in (3, 4):
            raise InputError(f"--runs: expected N or items {RUNS_SPEC_HELP.split(' or a ')[1]}"
                             f", got {item!r}")
        speed = _num(parts[1], item)
        if len(parts) == 4:
            weights = [("left", _num(parts[2], item), _num(parts[3], item))]
        else:
            weights = []
            for w in parts[2].split("+"):
                w = w.strip()
                if len(w) < 2 or w[0].upper() not in "LR" or "@" not in w:
                    raise InputError(f"--runs: expected weights like L28@0+R28@180, got "
                                     f"{parts[2]!r} in {item!r}")
                mass, angle = w[1:].split("@", 1)
                weights.append(("left" if w[0].upper() == "L" else "right",
                                _num(mass, item), _num(angle, item)))
            if len({wh for wh, _, _ in weights}) != len(weights):
                raise InputError(f"--runs: one weight per wheel in {item!r}")
        if not 5 <= speed <= 120 or any(m <= 0 for _, m, _ in weights):
            raise InputError(f"--runs: expected speed 5-120 mph and mass > 0 g in {item!r}")
        out.append(RunSpec(parts[0], speed, tuple(weights)))
    return out


def _scatter_hook(rng, scale):
    """A core -> core function applying parameter scatter to the linearised model: relative
    deviations of the named build tolerance (tolerance.TOLERANCES), each drawn from
    N(0, ``scale`` x its sigma / 0.03) (``scale`` 0.03 = the tolerance itself)."""
    e = {k: rng.normal(0.0, scale * t.sigma / 0.03) for k, t in TOLERANCES.items()}
    return tolerance_hook(e), e


def _truth_effects(name):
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
        if k in getattr(effect, "log_parameters", ()):  # a scale factor: in log scale
            x = nominal[k] * (v / nominal[k]) ** magnitude
        else:
            x = nominal.get(k, 0.0) + magnitude * (v - nominal.get(k, 0.0))
        if hasattr(effect, "bounds") and k in effect.bounds:
            x = float(np.clip(x, *effect.bounds[k]))
        vals[k] = x
    return vals


def synth_runs(*, effect="none", magnitude=1.0, seed=0, runs=DEFAULT_RUNS, vehicle,
               forward=None, duration_s=3.0, sample_rate_hz=1000.0, scatter=0.03,
               truth_values_override=None):
    """Synthetic runs and their truth.

    Returns:
        (list of :class:`Run`, truth dict).
    """
    rng = np.random.default_rng(seed)
    effs = _truth_effects(effect)
    values = {e.name: (truth_values_override or {}).get(e.name) or truth_values(e, magnitude)
              for e in effs}
    forward = forward or ForwardModel(vehicle)
    hook, scatter_draw = _scatter_hook(rng, scatter)
    sensors = vehicle.sensors if hasattr(vehicle, "sensors") else SensorParams()
    gain_scatter = {c: 1.0 + rng.normal(0.0, 0.01) for c in MODEL_OUTPUTS}
    out = []
    items = runs if isinstance(runs, list | tuple) else parse_runs(runs)
    for k, spec in enumerate(items):
        out.append(_synth_one(k, spec, forward, effs, values, hook, gain_scatter, sensors,
                              rng, vehicle, duration_s, sample_rate_hz))
    truth = {"effect": effect, "effects": [e.name for e in effs], "parameters": values,
             "magnitude": magnitude, "seed": seed,
             "subsystem": effs[0].subsystem if effs else "none",
             "subsystems": [e.subsystem for e in effs],
             "in_library": all(e.name in EFFECTS for e in effs) and bool(effs),
             "parameter_truth": any(getattr(e, "is_parameter", False) for e in effs),
             "scatter": scatter_draw}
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
                   time=np.arange(2.0), channels={}, shaker=Shaker(force, f_true),
                   rig=spec.rig)
        ref = PhaseReference(frequency_hz=f_true, side=None, offset_rad=None,
                             shaker_force=force * np.exp(1j * phase0))
        theta = 2 * math.pi * f_true * t
        h_lc = forward.sensor_response(CHANNEL_SENSORS["shaker_force"], sensors, f_true)
        extra = {"shaker_force": np.real(h_lc * ref.shaker_force * np.exp(1j * theta))
                 + rng.normal(0.0, sensor_model("load_cell", sensors)[3], t.size)}
        wheel_hz = f_true
    else:
        true_speed = spec.speed_mph + rng.uniform(-0.4, 0.4)
        meta = Run(name=f"run{k:02d}", test=spec.test, sample_rate_hz=sample_rate_hz,
                   time=np.arange(2.0), channels={}, speed_mph=spec.speed_mph,
                   imbalance=imbalance)
        wheel_hz = true_speed * MPH_TO_MPS / (2 * math.pi * vehicle.tire.rolling_radius)
        offset = rng.uniform(0, 2 * math.pi)  # where the right wheel's mark is
        ref = PhaseReference(frequency_hz=wheel_hz, side="left", offset_rad=offset)
        wander_phase = rng.uniform(0, 2 * math.pi)
        freq = wheel_hz * (1.0 + 0.003 * np.sin(2 * math.pi * 0.4 * t + wander_phase))
        theta = 2 * math.pi * np.cumsum(freq) / sample_rate_hz
        theta -= theta[0]
        extra = {"wheel_angle_left": theta, "wheel_angle_right": theta + offset}
    pred = forward.predict(meta, effects=lib_effects, core_hook=hook, reference=ref)
    for e in effs:
        if e.name in OUTSIDE:
            pred = e.post(pred, values[e.name], wheel_hz=wheel_hz)
    channels = dict(extra)
    for c in MODEL_OUTPUTS:
        p1, p2 = pred[c][1], pred[c][2]
        noise = sensor_model(CHANNEL_SENSORS[c], sensors)[3]
        y = gain_scatter[c] * (np.real(p1 * np.exp(1j * theta))
                               + np.real(p2 * np.exp(2j * theta)))
        y += rng.normal(0.0, noise, t.size) + rng.normal(0.0, 0.05 * noise + 1e-9)
        channels[c] = y
    units = {c: UNITS_OUT.get(c, "m/s^2" if "acceleration" in c else "N") for c in channels}
    return Run(name=f"run{k:02d}", test=spec.test, sample_rate_hz=sample_rate_hz, time=t,
               channels=channels, units=units,
               speed_mph=None if spec.speed_mph is None else round(spec.speed_mph, 3),
               imbalance=imbalance, shaker=meta.shaker, rig=spec.rig if spec.test == "modal"
               else None, notes="synthetic (nibble-drake synth-measured)")


def write_synth(runs, truth, out):
    """Write runs (NAME.json + NAME.csv) and ``truth.json`` (the key) into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    key = json.dumps([truth, [r.name for r in runs]], sort_keys=True, default=float)
    data_set = "synth-" + hashlib.sha256(key.encode()).hexdigest()[:12]
    for r in runs:  # one data set: the readers refuse a directory that mixes two
        r.data_set = data_set
    paths = [str(write_run(r, out / r.name)) for r in runs]
    truth = {**truth, "data_set": data_set, "runs": [r.name for r in runs]}
    atomic_write_bytes(out / "truth.json",
                       lambda fh: fh.write((json.dumps(truth, indent=2, default=float)
                                            + "\n").encode()))
    return paths



_TD_NAMES = {"uca_acceleration_x_left": "uca_acceleration_x",
             "uca_acceleration_y_left": "uca_acceleration_y",
             "lca_acceleration_x_left": "lca_acceleration_x",
             "lca_acceleration_y_left": "lca_acceleration_y",
             "knuckle_yaw_rate_left": "knuckle_yaw_rate"}


def time_domain_runs(*, vehicle, speeds_mph, mass_g=28.0, angle_deg=0.0, weights=None,
                     friction="linear", duration_s=2.5, settle_s=1.5, seed=0, accuracy=1e-5):
    """Slow: measured-like runs from the Drake time domain (the nominal vehicle itself).

    Each run is :func:`~nibble_drake.analysis.time_domain.vehicle_run.simulate_vehicle` of the front
    axle with wheel weights ``weights`` (``[(wheel, grams, deg)]``, default ``mass_g`` at
    ``angle_deg`` on the left rim) logged at 1 kHz, every channel passed through its
    sensor model with noise (:func:`~nibble_drake.systems.sensors.apply_sensor`), the
    first ``settle_s`` cut. Both wheel angles are logged (the marks coincide).
    """
    from nibble_drake.analysis.time_domain.vehicle_run import simulate_vehicle
    from nibble_drake.params import Nonuniformity
    from nibble_drake.systems.sensors import apply_sensor

    weights = list(weights or [("left", mass_g, angle_deg)])
    rng = np.random.default_rng(seed)
    sensors = vehicle.sensors
    out = []
    for k, speed in enumerate(speeds_mph):
        nu = {side: Nonuniformity() for side in ("left", "right")}
        for wheel, m, a in weights:
            nu[wheel] = Nonuniformity(rim_mass=m * 1e-3, rim_angle=math.radians(a))
        sim = simulate_vehicle(vehicle, model="axle", speed=speed * MPH_TO_MPS,
                               condition="road", friction=friction, duration=duration_s,
                               settle_s=settle_s, accuracy=accuracy, nonuniformity=nu)
        raw = sim.scalar_channels()
        t = np.asarray(sim.time)
        keep = t >= t[0] + settle_s
        channels = {w: np.asarray(raw[w])[keep] for w in ("wheel_angle_left",
                                                           "wheel_angle_right") if w in raw}
        for name, y in raw.items():
            c = _TD_NAMES.get(name, name)
            if c not in MODEL_OUTPUTS:
                continue
            meas = apply_sensor(t, y, CHANNEL_SENSORS[c], sensors, rng)
            channels[c] = meas[keep]
        tt = t[keep] - t[keep][0]
        units = {c: UNITS_OUT.get(c, "m/s^2" if "acceleration" in c else "N")
                 for c in channels}
        out.append(Run(name=f"td{k:02d}", test="road", sample_rate_hz=1.0 / np.mean(np.diff(tt)),
                       time=tt, channels=channels, units=units, speed_mph=float(speed),
                       imbalance=[Imbalance(w, m, a) for w, m, a in weights],
                       notes=f"synthetic, Drake time domain (axle), friction {friction}"))
    return out
