"""Time-domain runs of the integrated vehicle model and their order-1 summary.

:func:`simulate_vehicle` builds the corner or front-axle Diagram
(:mod:`nibble_drake.diagrams.corner`), starts it at the consistent initial
state (curb configuration, periodic tire state, rack centred), integrates it
with an error-controlled integrator, logs every Appendix D channel at the DAQ
rate and fits the wheel orders on the settled part of the run
(:func:`nibble_drake.analysis.signals.order_amplitudes`).
"""

import dataclasses as dc
import time

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, Multiplexer

from nibble_drake import units
from nibble_drake.analysis.signals import beat, dominant_frequency, order_amplitudes
from nibble_drake.diagrams.corner import build_vehicle_model
from nibble_drake.errors import InputError
from nibble_drake.simulation import advance, make_simulator, simulator_config

THRESHOLD_DPS2 = 400.0
"""deg/s^2: order-1 steering-wheel acceleration rated "barely acceptable" (SAE J1060 6)."""

MODELS = {"corner": ("left",), "axle": ("left", "right")}


@dc.dataclass
class VehicleRun:
    """A simulated run: time histories (SI) and the order-1/2 summary.

    Attributes:
        time: s. channels: name -> array (rows = time; vector channels 2-D).
        speed: m/s. wheel_hz: Hz. settle_s: start of the analysed window, s.
        summary: the JSON summary (units in the key names).
        model: the VehicleModel that ran. integrator_stats: steps, evaluations.
    """

    time: np.ndarray
    channels: dict
    speed: float
    wheel_hz: float
    settle_s: float
    summary: dict
    model: object
    integrator_stats: dict

    def scalar_channels(self):
        """Channels as 1-D arrays: vector channels split as name_x / name_z etc."""
        out = {}
        for name, y in self.channels.items():
            if y.ndim == 1:
                out[name] = y
            elif name.startswith("hub_force"):
                out[name.replace("hub_force", "hub_force_x", 1)] = y[:, 0]
                out[name.replace("hub_force", "hub_force_z", 1)] = y[:, 1]
            elif "acceleration" in name and y.shape[1] == 2:
                base, _, side = name.rpartition("_")
                out[f"{base}_x_{side}"] = y[:, 0]
                out[f"{base}_y_{side}"] = y[:, 1]
            else:
                for k in range(y.shape[1]):
                    out[f"{name}_{k}"] = y[:, k]
        return out


LOGGED = ("sw_angular_acceleration", "sw_angular_rate", "pinion_angular_rate",
          "rack_acceleration", "rack_housing_acceleration", "rack_force")
PER_SIDE = ("tie_rod_force", "hub_force", "toe_angle", "wheel_angle", "knuckle_yaw_rate",
            "uca_acceleration", "lca_acceleration")


def simulate_vehicle(vehicle, *, model="corner", speed=None, condition=None, friction=None,
                     nonuniformity=None, duration=4.0, settle_s=None, accuracy=1e-5,
                     scheme="radau3", sample_rate_hz=1000.0, max_wall_s=3600.0,
                     progress=None, force_variation=None, leaf="compiled"):
    """Simulate the corner or front axle at constant speed; fit the wheel orders.

    Args:
        vehicle: :class:`~nibble_drake.params.Vehicle`.
        model: "corner" (one corner, far rack end held by its equivalent) or "axle".
        speed: m/s (default the operating point's).
        condition, friction, nonuniformity: see
            :func:`~nibble_drake.diagrams.corner.build_vehicle_model`.
        duration: simulated time, s.
        settle_s: start of the analysed window, s (default half the run, at least
            10 wheel revolutions before the end).
        accuracy: integrator accuracy; scheme: integration scheme.
        sample_rate_hz: logging rate (the DAQ's).
        progress: optional callable(t_sim) called as the run advances.
        force_variation: dict side -> HsuResults (measured force variation
            instead of the tire), see ``build_vehicle_model``.
        leaf: "compiled" (default: the leaf systems' equations evaluated in C++) or
            "python" (the readable reference systems; same results, slower).

    Returns:
        :class:`VehicleRun`.
    """
    if model not in MODELS:
        raise InputError(f"--model: expected corner or axle, got {model!r}")
    if not duration > 0:
        raise InputError(f"--duration-s: expected > 0, got {duration}")
    vm = build_vehicle_model(vehicle, sides=MODELS[model], speed=speed, condition=condition,
                             friction=friction, nonuniformity=nonuniformity,
                             force_variation=force_variation, leaf=leaf)
    wheel_hz = vm.wheel_hz
    by_side = vm.wheel_hz_by_side or {s: wheel_hz for s in vm.sides}
    drifting = len(set(by_side.values())) > 1
    if settle_s is None:
        settle_s = max(0.5 * duration, 0.0)
        if drifting:  # the beat is the result: keep all but the start-up transient
            settle_s = min(settle_s, DRIFT_SETTLE_S)
        if wheel_hz > 0:
            settle_s = min(settle_s, max(0.0, duration - 10.0 / wheel_hz))
    if wheel_hz > 0 and duration - settle_s < 2.0 / wheel_hz:
        raise InputError(f"--duration-s: {duration:g} s leaves less than two wheel "
                         f"revolutions after the {settle_s:g} s settling time")

    builder = DiagramBuilder()
    inner = builder.AddSystem(vm.diagram)
    names = list(LOGGED) + [f"{n}_{s}" for s in vm.sides for n in PER_SIDE]
    period = 1.0 / sample_rate_hz
    # One logger for every channel (one publish event per sample, not one per channel).
    sizes = [inner.GetOutputPort(n).size() for n in names]
    mux = builder.AddSystem(Multiplexer(sizes))
    for k, n in enumerate(names):
        builder.Connect(inner.GetOutputPort(n), mux.get_input_port(k))
    logger = LogVectorOutput(mux.get_output_port(0), builder, period)
    for i in range(vm.diagram.num_input_ports()):  # external forces: zero
        port = vm.diagram.get_input_port(i)
        src = builder.AddSystem(ConstantVectorSource(np.zeros(port.size())))
        builder.Connect(src.get_output_port(), inner.get_input_port(i))
    root = builder.Build()
    sim = make_simulator(root, config=simulator_config(accuracy=accuracy, scheme=scheme,
                                                       max_step_size=period))
    ctx = sim.get_mutable_context()
    vm.set_initial_state(ctx)
    sim.Initialize()
    start = time.perf_counter()
    chunks = max(1, int(np.ceil(duration / 0.25)))
    for k in range(1, chunks + 1):
        advance(sim, duration * k / chunks, max_wall_s=max_wall_s,
                label=f"{model} at {units.mps_to_mph(vm.speed):.1f} mph")
        if progress is not None:
            progress(duration * k / chunks)
    wall = time.perf_counter() - start
    integ = sim.get_integrator()
    stats = {"steps": int(integ.get_num_steps_taken()),
             "derivative_evaluations": int(integ.get_num_derivative_evaluations()),
             "scheme": scheme, "accuracy": accuracy, "wall_time_s": wall, "leaf": leaf}

    channels = {}
    log = logger.FindLog(ctx)
    t = log.sample_times()
    rows = np.cumsum([0] + sizes)
    for k, n in enumerate(names):
        data = log.data()[rows[k]:rows[k + 1]]
        channels[n] = data[0].copy() if data.shape[0] == 1 else data.T.copy()
    for n, y in channels.items():
        if not np.all(np.isfinite(y)):
            from nibble_drake.errors import SimulationError
            raise SimulationError(f"channel {n} has non-finite values")
    summary = summarize_run(t, channels, wheel_hz=wheel_hz, settle_s=settle_s,
                            sides=vm.sides)
    summary.update({"speed_mph": units.mps_to_mph(vm.speed), "wheel_hz": wheel_hz,
                    "model": model, "condition": vm.condition,
                    "friction": vm.friction_model, "leaf": leaf, "duration_s": duration,
                    "settle_s": settle_s, "wall_time_s": wall,
                    "real_time_factor": duration / wall if wall > 0 else None,
                    "integrator": stats})
    for side in vm.sides:
        summary[f"wheel_hz_{side}"] = by_side[side]
    if drifting:
        summary.update(beat_summary(t, channels["sw_angular_acceleration"], by_side,
                                    settle_s=settle_s))
    return VehicleRun(time=t, channels=channels, speed=vm.speed, wheel_hz=wheel_hz,
                      settle_s=settle_s, summary=summary, model=vm, integrator_stats=stats)


DRIFT_SETTLE_S = 2.0
"""s: start of the analysed window of a run whose wheels roll at different rates (the
start-up transient, a few tenths of a second of the steering mode, well inside it)."""


def beat_summary(t, sw, wheel_hz_by_side, *, settle_s, half_band_hz=2.0, edge_s=1.0):
    """The beat of a drifting axle's SW acceleration ``sw`` (rad/s^2): the two first orders'
    difference frequency expected from the wheel rates (``beat_hz_expected``) and measured
    from the squared Hilbert envelope of the band-passed signal (``beat``: ``frequency_hz``,
    ``envelope_max_dps2``, ``envelope_min_dps2``, ``periods`` analysed; None with less than
    half a beat period in the window)."""
    f = sorted(wheel_hz_by_side.values())
    expected = f[-1] - f[0]
    out = {"beat_hz_expected": expected, "beat_period_s_expected": 1.0 / expected}
    centre = 0.5 * (f[0] + f[-1])
    try:
        b = beat(t, sw, center_hz=centre, half_band_hz=half_band_hz, settle_s=settle_s,
                 edge_s=edge_s)
    except InputError:
        b = None
    if b is None or b.periods < 0.5:
        out["beat"] = None
        return out
    out["beat"] = {"frequency_hz": b.frequency_hz,
                   "envelope_max_dps2": units.rad_to_deg(b.maximum),
                   "envelope_min_dps2": units.rad_to_deg(b.minimum),
                   "fit_max_dps2": units.rad_to_deg(b.fit_maximum),
                   "fit_min_dps2": units.rad_to_deg(b.fit_minimum),
                   "periods": b.periods, "window_s": [float(b.time[0]), float(b.time[-1])],
                   "band_hz": list(b.band_hz)}
    return out


def summarize_run(t, channels, *, wheel_hz, settle_s, sides):
    """The order-1 summary of a run (keys with units), from logged channels."""
    def order(y, k=1):
        fit = order_amplitudes(t, y, wheel_hz=wheel_hz, orders=(1, 2), settle_s=settle_s)
        return fit[k]

    sw = channels["sw_angular_acceleration"]
    sw1 = order(sw)
    sw2 = order(sw, 2)
    mask = t >= settle_s
    left = sides[0]
    hub = channels[f"hub_force_{left}"]
    out = {
        "sw_accel_order1_dps2": units.rad_to_deg(sw1.amplitude),
        "sw_accel_order1_phase_deg": units.rad_to_deg(sw1.phase_rad),
        "sw_accel_order2_dps2": units.rad_to_deg(sw2.amplitude),
        "sw_accel_peak_dps2": units.rad_to_deg(float(np.max(np.abs(sw[mask] - np.mean(
            sw[mask]))))),
        "tie_rod_force_order1_N": order(channels[f"tie_rod_force_{left}"]).amplitude,
        "t1h_N": order(hub[:, 0]).amplitude,
        "r1h_N": order(hub[:, 1]).amplitude,
        "threshold_dps2": THRESHOLD_DPS2,
    }
    for side in sides:
        out[f"tie_rod_force_order1_{side}_N"] = order(
            channels[f"tie_rod_force_{side}"]).amplitude
    out["rack_force_order1_N"] = order(channels["rack_force"]).amplitude
    try:
        out["dominant_frequency_hz"] = dominant_frequency(
            t, sw, settle_s=settle_s, low_hz=1.0, high_hz=50.0,
            resolution_hz=max(0.25, 1.0 / max(t[-1] - settle_s, 1e-3)))
    except InputError:
        out["dominant_frequency_hz"] = None
    out["above_threshold"] = bool(out["sw_accel_order1_dps2"] > THRESHOLD_DPS2)
    return out
