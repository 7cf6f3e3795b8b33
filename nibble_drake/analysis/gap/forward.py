"""Fast forward model of a measured run: order-1/2 phasors of every channel.

The time domain costs ~25 s of wall time per simulated second, far too slow to
fit effects on many runs. The nibble response to wheel weights is small and,
with the steering friction stuck (``friction="linear"``), linear about the
rolling equilibrium; so a run's steady order-k response is exactly the
frequency response of the linearised vehicle at ``k * wheel_hz`` times the
excitation phasor:

* a wheel weight ``m`` (kg) at angle ``a`` on the rim (radius ``R_H``) is a
  rotating hub force of magnitude ``m R_H Omega^2``; in the tire model
  (:mod:`nibble_drake.systems.tire`) ``Fx = -m R_H Omega^2 sin(theta + a)`` and
  ``Fz = -m R_H Omega^2 cos(theta + a)`` with ``theta`` the wheel angle, i.e.
  cosine phasors ``m R_H Omega^2 e^{i(a + pi/2)}`` and ``m R_H Omega^2 e^{i(a + pi)}``
  on the ``hub_force_input_left`` port [Fx, Fz];
* order-2 content has no source in the nominal (uniform tire) model; effects
  may add one.

The linearisation (uniform tire, friction stuck) is done once per (vehicle,
condition, speed rounded to :data:`SPEED_STEP_MPH`) with
:func:`nibble_drake.analysis.linear.linearize` and cached; the FRF is evaluated
at the run's own wheel frequency. Phasors follow the toolkit convention
(:mod:`nibble_drake.analysis.signals`): cosine phase relative to wheel angle 0.
Predicted phasors pass through the sensor models
(:func:`nibble_drake.systems.sensors.frequency_response`) so they compare
directly with what a logged channel holds.
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake.analysis.linear import frf_matrix, linearize
from nibble_drake.errors import InputError
from nibble_drake.params import Nonuniformity
from nibble_drake.systems.sensors import CHANNEL_SENSORS, frequency_response
from nibble_drake.units import MPH_TO_MPS

__all__ = ["MODEL_OUTPUTS", "SPEED_STEP_MPH", "LinearCore", "Excitation", "ForwardModel",
           "excitation_of"]

SPEED_STEP_MPH = 1.0
"""Speed grid (mph) of the cached linearisations; the FRF uses the exact wheel frequency."""

# measured channel -> (model output port, component)
MODEL_OUTPUTS = {
    "sw_angular_acceleration": ("sw_angular_acceleration", 0),
    "sw_angular_rate": ("sw_angular_rate", 0),
    "pinion_angular_rate": ("pinion_angular_rate", 0),
    "tie_rod_force_left": ("tie_rod_force_left", 0),
    "rack_acceleration": ("rack_acceleration", 0),
    "rack_housing_acceleration": ("rack_housing_acceleration", 0),
    "uca_acceleration_x": ("uca_acceleration_left", 0),
    "uca_acceleration_y": ("uca_acceleration_left", 1),
    "lca_acceleration_x": ("lca_acceleration_left", 0),
    "lca_acceleration_y": ("lca_acceleration_left", 1),
    "knuckle_yaw_rate": ("knuckle_yaw_rate_left", 0),
}
"""Measured channels the (one-corner) forward model predicts, and their model outputs."""

_EXTRA_OUTPUTS = ("rack_force", "rack_state")  # used by effects (feedback paths)
_INPUTS = ("hub_force_input_left", "rack_force_input")


@dc.dataclass
class LinearCore:
    """A linearised corner between the force inputs and the channel outputs.

    ``A, B, C, D`` with inputs ``[Fx_hub, Fz_hub, F_rack]`` (N) and outputs the
    rows named in ``outputs`` (SI). ``states`` names the state rows; ``speed`` is
    m/s. Effects transform copies of it (:mod:`nibble_drake.analysis.gap.effects`).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple
    outputs: tuple
    speed: float
    vehicle: object
    condition: str

    def copy(self):
        """A deep copy (matrices copied)."""
        return dc.replace(self, A=self.A.copy(), B=self.B.copy(), C=self.C.copy(),
                          D=self.D.copy())

    def state(self, name):
        """Row index of a state."""
        return self.states.index(name)

    def output(self, name):
        """Row index of an output (``"port"`` or ``"port[i]"``)."""
        return self.outputs.index(name)

    def channel_row(self, channel):
        """Row index of a measured channel's model output (see :data:`MODEL_OUTPUTS`)."""
        port, comp = MODEL_OUTPUTS[channel]
        name = f"{port}[{comp}]"
        return self.outputs.index(name if name in self.outputs else port)

    def frf(self, freq_hz):
        """Complex H (ny x nu) at one frequency (Hz)."""
        return frf_matrix(self.A, self.B, self.C, self.D, [freq_hz])[0]


@dc.dataclass(frozen=True)
class Excitation:
    """The known excitation of a road/shop run: hub-force phasors per order (N, [Fx, Fz])."""

    wheel_hz: float
    hub_force: dict  # order -> complex array (2,)


def excitation_of(run, vehicle, *, wheel_hz=None):
    """Order-1 hub-force phasors of a run's wheel weights (left wheel; N).

    Raises InputError for a right-wheel weight (the one-corner model has no right wheel).
    """
    if run.test == "modal":
        raise InputError(f"{run.name}: modal runs are not modelled by the forward model")
    radius = vehicle.tire.rolling_radius
    f_w = wheel_hz if wheel_hz is not None else run.speed_mps / (2 * math.pi * radius)
    omega = 2 * math.pi * f_w
    rim = vehicle.tire.rim_radius
    force = np.zeros(2, dtype=complex)
    for imb in run.imbalance:
        if imb.wheel != "left":
            raise InputError(f"{run.name}: imbalance on the {imb.wheel} wheel: the one-corner "
                             "forward model has the left wheel only")
        mag = imb.mass_kg * rim * omega**2
        force += mag * np.array([np.exp(1j * (imb.angle_rad + math.pi / 2)),
                                 np.exp(1j * (imb.angle_rad + math.pi))])
    return Excitation(wheel_hz=f_w, hub_force={1: force, 2: np.zeros(2, dtype=complex)})


def _vehicle_key(vehicle):
    return repr(vehicle)


class ForwardModel:
    """Order-1/2 channel phasors of road/shop runs from cached linearisations.

    Args:
        vehicle: the nominal :class:`~nibble_drake.params.Vehicle`.
        sensors: :class:`~nibble_drake.params.SensorParams` for the sensor layer
            (default ``vehicle.sensors`` if present, else built-in).
    """

    def __init__(self, vehicle, *, sensors=None):
        self.vehicle = vehicle
        self.sensors = sensors if sensors is not None else getattr(vehicle, "sensors", None)
        self._cache = {}
        self._sensor_cache = {}
        self._frf_cache = {}

    def sensor_response(self, kind, params, freq_hz):
        """Cached complex sensor response (see sensors.frequency_response)."""
        key = (kind, None if params is None else dc.astuple(params), float(freq_hz))
        h = self._sensor_cache.get(key)
        if h is None:
            h = complex(frequency_response(kind, params, [freq_hz])[0])
            if len(self._sensor_cache) > 200000:
                self._sensor_cache.clear()
            self._sensor_cache[key] = h
        return h

    def _frf(self, core, freq_hz, cached):
        if not cached:
            return core.frf(freq_hz)
        key = (id(core), float(freq_hz))
        H = self._frf_cache.get(key)
        if H is None:
            if len(self._frf_cache) > 100000:
                self._frf_cache.clear()
            H = self._frf_cache[key] = core.frf(freq_hz)
        return H

    # ------------------------------------------------------------ linearise
    def core(self, speed_mph, condition, vehicle=None):
        """The cached :class:`LinearCore` at a speed (rounded) and condition."""
        vehicle = self.vehicle if vehicle is None else vehicle
        key_speed = round(speed_mph / SPEED_STEP_MPH) * SPEED_STEP_MPH
        key = (_vehicle_key(vehicle), condition, key_speed)
        if key not in self._cache:
            self._cache[key] = linearise_core(vehicle, speed=key_speed * MPH_TO_MPS,
                                              condition=condition)
        return self._cache[key]

    # -------------------------------------------------------------- predict
    def predict(self, run, *, effects=(), channels=None, core_hook=None):
        """Predicted measured phasors ``{channel: {1: complex, 2: complex}}`` (SI).

        Args:
            run: a :class:`~nibble_drake.analysis.gap.runs.Run` (only its metadata
                and wheel frequency are used).
            effects: ``[(effect, values)]`` applied in order (see effects.py).
            channels: channels to predict (default: all the model knows).
            core_hook: optional callable ``core -> core`` (nuisance scatter).
        """
        effects = list(effects)
        condition = "shop" if run.test == "shop" else "road"
        for i, (eff, values) in enumerate(effects):
            if eff.grid is not None and not values.get("_node"):
                if eff.road_only and condition != "road":
                    rest = effects[:i] + effects[i + 1:]
                    return self.predict(run, effects=rest, channels=channels,
                                        core_hook=core_hook)
                return self._interpolated(run, effects, i, channels, core_hook)
        vehicle = self.vehicle
        for eff, values in effects:
            vehicle = eff.vehicle(vehicle, values)
        wheel_hz = getattr(run, "wheel_hz_measured", None)
        exc = excitation_of(run, vehicle, wheel_hz=wheel_hz)
        core = self.core(run.speed_mph, condition, vehicle)
        cached = core_hook is None
        if core_hook is not None:
            core = core_hook(core)
        for eff, values in effects:
            changed = eff.linear(core, values)
            cached = cached and changed is core
            core = changed
        exc_forces = dict(exc.hub_force)
        for eff, values in effects:
            exc_forces = eff.excitation(exc_forces, values, run=run, wheel_hz=exc.wheel_hz)
        names = [c for c in (channels or MODEL_OUTPUTS) if c in MODEL_OUTPUTS]
        out = {c: {} for c in names}
        for order in (1, 2):
            f = order * exc.wheel_hz
            force = exc_forces.get(order)
            if force is None or not np.any(force):
                for c in names:
                    out[c][order] = 0j
                continue
            H = self._frf(core, f, cached)
            y = H[:, :2] @ force
            for c in names:
                row = core.channel_row(c)
                out[c][order] = complex(y[row])
        sensor_params = self.sensors
        for eff, values in effects:
            sensor_params = eff.sensor_params(sensor_params, values)
        for c in names:
            kind = CHANNEL_SENSORS[c]
            for order in (1, 2):
                h = self.sensor_response(kind, sensor_params, order * exc.wheel_hz)
                out[c][order] *= h
        for eff, values in effects:
            out = eff.post(out, values, run=run)
        return out

    def _interpolated(self, run, effects, i, channels, core_hook):
        """Blend predictions at the two grid nodes bracketing effect i's value (log scale)."""
        eff, values = effects[i]
        param, nodes = eff.grid
        v = float(np.clip(values[param], nodes[0], nodes[-1]))
        j = int(np.clip(np.searchsorted(nodes, v) - 1, 0, len(nodes) - 2))
        lo, hi = nodes[j], nodes[j + 1]
        w = (math.log(v) - math.log(lo)) / (math.log(hi) - math.log(lo))

        def at(node):
            node_values = {**values, param: node, "_node": True}
            eff_list = effects[:i] + [(eff, node_values)] + effects[i + 1:]
            return self.predict(run, effects=eff_list, channels=channels, core_hook=core_hook)

        if w <= 1e-12:
            return at(lo)
        if w >= 1 - 1e-12:
            return at(hi)
        return _blend(at(lo), at(hi), w)


def _blend(a, b, w):
    return {c: {k: (1 - w) * a[c][k] + w * b[c][k] for k in a[c]} for c in a}


def linearise_core(vehicle, *, speed, condition):
    """Linearise the one-corner model (uniform tire, friction stuck) at ``speed`` (m/s)."""
    from nibble_drake.diagrams.corner import build_vehicle_model

    model = build_vehicle_model(vehicle, sides=("left",), speed=speed, condition=condition,
                                friction="linear", nonuniformity={"left": Nonuniformity()})
    ctx = model.default_context()
    ports = sorted({p for p, _ in MODEL_OUTPUTS.values()}) + list(_EXTRA_OUTPUTS)
    lin = linearize(model.diagram, ctx, input_ports=list(_INPUTS), output_ports=ports,
                    method="autodiff")
    return LinearCore(A=lin.A, B=lin.B, C=lin.C, D=lin.D, states=tuple(lin.state_names),
                      outputs=tuple(lin.output_names), speed=speed, vehicle=vehicle,
                      condition=condition)
