"""Fast forward model of a measured run: order-1/2 (or shaker-frequency) channel phasors.

The time domain costs ~25 s of wall time per simulated second, far too slow to
fit effects on many runs. The nibble response to wheel weights and to a shaker
is small and, with the steering friction stuck, linear about the straight-running
(or standing) equilibrium; so a run's steady response is exactly the frequency
response of the linearised **front axle** (both corners on one rack, the tested
configuration) times the excitation phasor:

* the model is :func:`nibble_drake.analysis.linear.vehicle.linearize_vehicle`
  with ``model="axle"`` (uniform tires, friction stuck); its ``base`` state space
  is the :class:`LinearCore` the effects transform (``A, B, C, D`` with named
  states, inputs :data:`INPUTS` and outputs);
* a wheel weight ``m`` (kg) at angle ``a`` on a rim (radius ``R_H``) is that
  side's blocked hub force ``m R_H Omega^2 [j, -1] e^{j a}`` ([Fx, Fz] cosine
  phasors relative to *that wheel's* angle, tested equal to
  :func:`~nibble_drake.analysis.linear.vehicle.blocked_hub_force` for both sides)
  on ``hub_force_input_{side}``;
* a modal run's shaker force (outer tie-rod end, along the tie rod, vehicle
  standing) is the rack force input (``shaker_force`` of linear.vehicle) at the
  shaker frequency, on the rig the run names (``run.rig``,
  :data:`~nibble_drake.analysis.gap.io.runs.RIGS`): by default the steering
  identification's own isolated-steering rig (:func:`linearise_rig_core`, the Iwan
  contact at the identification's describing-function amplitude), or the one-knuckle
  rig of ``steering-identify --rig vehicle``, or the axle linearised at zero speed;
* order-2 content has no source in the nominal (uniform tire) model; effects
  may add one.

Phase references (:class:`PhaseReference`): a road/shop phasor is relative to the
reference wheel's angle (``wheel_angle_left`` when logged, else
``wheel_angle_right``); the other wheel's weights enter with the measured offset
``delta = theta_right - theta_left`` (both wheels turn at the same speed on a
straight road). When that offset is unknown (only one wheel angle logged, both
wheels weighted) or there is no phase reference at all (no wheel angle, or a modal
run without a ``shaker_force`` channel), :meth:`ForwardModel.predict` can return
the two wheels' parts separately and the diagnosis fits the unknown offset /
common phase per run (diagnose.py: ``align``).

Linearisations are cached per (vehicle, condition, speed rounded to
:data:`SPEED_STEP_MPH`); the FRF is evaluated at the run's own frequency.
Predicted phasors pass through the sensor models
(:func:`nibble_drake.systems.sensors.frequency_response`) so they compare
directly with what a logged channel holds.
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake.analysis.gap.io.runs import DEFAULT_RIG, RIGS
from nibble_drake.analysis.gap.model.phasors import blend, combine, other_factor
from nibble_drake.analysis.gap.model.pressures import pressured_vehicle
from nibble_drake.analysis.gap.model.shaker_side import mirrored_side, on_shaker_side
from nibble_drake.analysis.linear import frf_matrix
from nibble_drake.analysis.linear.vehicle.response import rim_weight_phasor
from nibble_drake.errors import InputError
from nibble_drake.systems.sensors import CHANNEL_SENSORS, frequency_response
from nibble_drake.units import MPH_TO_MPS

__all__ = ["INPUTS", "MODEL_OUTPUTS", "SPEED_STEP_MPH", "Excitation", "ForwardModel",
           "LinearCore", "PhaseReference", "excitation_of", "linearise_core",
           "combine", "linearise_rig_core", "other_factor", "reference_of", "rig_of"]

SPEED_STEP_MPH = 1.0
"""Speed grid (mph) of the cached linearisations; the FRF uses the exact frequency."""

# linear.vehicle output name -> core output name
_CORE_OUTPUTS = {
    "sw_accel": "sw_angular_acceleration",
    "sw_rate": "sw_angular_rate",
    "pinion_rate": "pinion_angular_rate",
    "tie_rod_force": "tie_rod_force_left",
    "tie_rod_force_right": "tie_rod_force_right",
    "rack_acceleration": "rack_acceleration",
    "rack_housing_acceleration": "rack_housing_acceleration",
    "rack_force": "rack_force",
    "knuckle_yaw_rate": "knuckle_yaw_rate_left",
    "knuckle_yaw_rate_right": "knuckle_yaw_rate_right",
    "uca_acceleration_x": "uca_acceleration_x_left",
    "uca_acceleration_x_right": "uca_acceleration_x_right",
    "uca_acceleration_y": "uca_acceleration_y_left",
    "uca_acceleration_y_right": "uca_acceleration_y_right",
    "lca_acceleration_x": "lca_acceleration_x_left",
    "lca_acceleration_x_right": "lca_acceleration_x_right",
    "lca_acceleration_y": "lca_acceleration_y_left",
    "lca_acceleration_y_right": "lca_acceleration_y_right",
}

MODEL_OUTPUTS = {
    "sw_angular_acceleration": "sw_angular_acceleration",
    "sw_angular_rate": "sw_angular_rate",
    "pinion_angular_rate": "pinion_angular_rate",
    "tie_rod_force_left": "tie_rod_force_left",
    "tie_rod_force_right": "tie_rod_force_right",
    "rack_acceleration": "rack_acceleration",
    "rack_housing_acceleration": "rack_housing_acceleration",
    "uca_acceleration_x": "uca_acceleration_x_left",
    "uca_acceleration_y": "uca_acceleration_y_left",
    "lca_acceleration_x": "lca_acceleration_x_left",
    "lca_acceleration_y": "lca_acceleration_y_left",
    "knuckle_yaw_rate": "knuckle_yaw_rate_left",
}
"""Measured channels the (axle) forward model predicts -> core output. The control-arm
accelerometers and the knuckle yaw gyro have no side in the channel list; they are on the
left corner (the thesis's instrumented corner, docs/measured-data.md)."""

INPUTS = ("hub_fore_aft_force_left", "hub_vertical_force_left", "rack_force",
          "hub_fore_aft_force_right", "hub_vertical_force_right")
"""Columns of a :class:`LinearCore`'s ``B``/``D`` (N): hub forces [Fx, Fz] per side and
the external rack force (tie-rod / shaker force on the rack along +x_rack)."""

_VLM_INPUTS = ("hub_fore_aft_force", "hub_vertical_force", "tie_rod_force",
               "hub_fore_aft_force_right", "hub_vertical_force_right")
HUB = {"left": (0, 1), "right": (3, 4)}
"""Input columns of each side's hub force [Fx, Fz]."""
RACK = 2


@dc.dataclass
class LinearCore:
    """The linearised front axle between the force inputs and the channel outputs.

    ``A, B, C, D`` with inputs :data:`INPUTS` (N) and outputs the rows named in
    ``outputs`` (SI). ``states`` names the state rows; ``speed`` is m/s. Effects
    transform copies of it (:mod:`nibble_drake.analysis.gap.model.effects`).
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
    inputs: tuple = INPUTS
    sides: tuple = ("left", "right")
    vlm: object = dc.field(default=None, repr=False)  # the VehicleLinearModel (friction)
    rig: str | None = None  # modal: the reading of the test (runs.RIGS); None = rolling
    layout: object = dc.field(default=None, repr=False)  # vlm -> core layout (rig cores)
    amplitudes: dict | None = None  # the friction contacts' amplitudes (operating cores)

    def from_vlm(self, A, B, C, D):
        """The core with the vlm's matrices (in the vlm's layout)."""
        if self.layout is None:
            return dc.replace(self, A=A, B=B, C=C, D=D)
        B2, C2, D2 = self.layout.embed(B, C, D)
        return dc.replace(self, A=A, B=B2, C=C2, D=D2)

    def vlm_input(self, u):
        """The core input phasor ``u`` (over :data:`INPUTS`) in the vlm's input layout."""
        return u if self.layout is None else np.asarray(u)[list(self.layout.in_cols)]

    def copy(self):
        """A deep copy (matrices copied)."""
        return dc.replace(self, A=self.A.copy(), B=self.B.copy(), C=self.C.copy(),
                          D=self.D.copy())

    def state(self, name):
        """Row index of a state."""
        return self.states.index(name)

    def output(self, name):
        """Row index of an output."""
        return self.outputs.index(name)

    def input(self, name):
        """Column index of an input."""
        return self.inputs.index(name)

    def channel_row(self, channel):
        """Row index of a measured channel's model output (see :data:`MODEL_OUTPUTS`)."""
        return self.outputs.index(MODEL_OUTPUTS[channel])

    def frf(self, freq_hz):
        """Complex H (ny x nu) at one frequency (Hz)."""
        return frf_matrix(self.A, self.B, self.C, self.D, [freq_hz])[0]


@dc.dataclass
class PhaseReference:
    """What a run's measured phasors are referenced to (set by features.py).

    Attributes:
        frequency_hz: the wheel frequency (road/shop) or the shaker frequency (modal), Hz.
        side: the wheel whose angle is the phase reference ("left"/"right"); None when no
            wheel angle is logged (road/shop) or for modal runs.
        offset_rad: ``theta_right - theta_left`` (rad, mean over the record) when both
            wheel angles are logged; None when unknown.
        shaker_force: modal: the shaker-force phasor (N, sensor removed) in the record's
            time reference, from the ``shaker_force`` channel; None when absent.
        free_phase: the absolute phase is not observed (a common phase is fitted).
        shaker_logged: ``shaker_force`` is the logged phasor (its load-cell sensor model
            is divided out), not the metadata amplitude.
        alone: the phasors are ``side``'s wheel's orders alone at its own wheel frequency
            (a drifting run's part, features.py): only that wheel's part is predicted.
    """

    frequency_hz: float
    side: str | None = "left"
    offset_rad: float | None = 0.0
    shaker_force: complex | None = None
    free_phase: bool = False
    shaker_logged: bool = False
    alone: bool = False

    def free_offset(self, run):
        """True when both wheels carry weights and their angle offset is unknown."""
        wheels = {i.wheel for i in run.imbalance if i.mass_g > 0}
        return not self.alone and len(wheels) == 2 and self.offset_rad is None


def reference_of(run, vehicle):
    """Default :class:`PhaseReference` from the metadata alone (synthesis, plain predictions):
    left wheel angle, offset 0, shaker force = the metadata amplitude at phase 0."""
    if run.test == "modal":
        return PhaseReference(frequency_hz=run.shaker.frequency_hz, side=None,
                              offset_rad=None,
                              shaker_force=complex(run.shaker.force_amplitude_N))
    f = getattr(run, "wheel_hz_measured", None)
    if f is None:
        f = run.speed_mps / (2 * math.pi * vehicle.tire.rolling_radius)
    return PhaseReference(frequency_hz=f, side="left", offset_rad=0.0)


@dc.dataclass(frozen=True)
class Excitation:
    """Input phasors of a run per part and order: ``parts[part][order]`` = complex array
    over :data:`INPUTS` (N). Parts: ``"ref"`` (the reference wheel's weights, in its
    angle; modal: the shaker) and ``"other"`` (the other wheel's weights, in its own angle)."""

    frequency_hz: float
    parts: dict


def excitation_of(run, vehicle, *, reference=None):
    """The :class:`Excitation` of a run (wheel weights per side, or the shaker force)."""
    ref = reference or reference_of(run, vehicle)
    f = ref.frequency_hz
    zero = np.zeros(len(INPUTS), dtype=complex)
    if run.test == "modal":
        u = zero.copy()
        force = ref.shaker_force if ref.shaker_force is not None else \
            complex(run.shaker.force_amplitude_N)
        u[RACK] = force
        return Excitation(frequency_hz=f, parts={"ref": {1: u, 2: zero.copy()},
                                                 "other": {1: zero.copy(), 2: zero.copy()}})
    omega = 2 * math.pi * f
    rim = vehicle.tire.rim_radius
    side = ref.side or "left"
    parts = {p: {1: zero.copy(), 2: zero.copy()} for p in ("ref", "other")}
    for imb in run.imbalance:
        if imb.wheel not in HUB:
            raise InputError(f"{run.name}: imbalance wheel {imb.wheel!r}: expected left or "
                             "right")
        part = "ref" if imb.wheel == side else "other"
        if part == "other" and ref.alone:  # one wheel alone: the other wheel's weights out
            continue
        parts[part][1][list(HUB[imb.wheel])] += rim_weight_phasor(
            mass_kg=imb.mass_kg, omega=omega, rim_radius=rim, angle_rad=imb.angle_rad)
    return Excitation(frequency_hz=f, parts=parts)


def _vehicle_key(vehicle):
    return repr(vehicle)


class ForwardModel:
    """Channel phasors of road, shop and modal runs from cached axle linearisations.

    Args:
        vehicle: the nominal :class:`~nibble_drake.params.Vehicle`.
        sensors: :class:`~nibble_drake.params.SensorParams` for the sensor layer
            (default ``vehicle.sensors`` if present, else built-in).
        friction: "operating" (default for Iwan vehicles) or "stuck".
        refit_friction: re-solve the contacts' amplitudes with each effect and nuisance
            (default: True at the operating state).
    """

    def __init__(self, vehicle, *, sensors=None, friction=None, refit_friction=None):
        self.vehicle = vehicle
        self.sensors = sensors if sensors is not None else getattr(vehicle, "sensors", None)
        if friction is None:
            friction = "operating" if vehicle.friction.model == "iwan" else "stuck"
        if friction not in ("operating", "stuck"):
            raise InputError(f"friction: expected operating or stuck, got {friction!r}")
        self.friction = friction
        self.refit_friction = (friction == "operating") if refit_friction is None \
            else bool(refit_friction)
        self._cache = {}
        self._op_cache = {}
        self._sensor_cache = {}
        self._sensor_key = None
        self._refit_warm = {}
        self._frf_cache = {}
        self._pressure_vehicles = {}

    def run_vehicle(self, run, vehicle=None):
        """The vehicle a run is predicted with: ``vehicle`` (default the nominal) at the run's
        tire pressures (:func:`~.pressures.vehicle_at_run_pressures`; one object per pressure
        pair, so the linearisation caches keep hitting), itself when the run states none."""
        return pressured_vehicle(self._pressure_vehicles, self.vehicle if vehicle is None
                                 else vehicle, run)

    def operating_core(self, core, u, freq_hz):
        """The core with its contacts at the harmonic-balance amplitudes of the nominal
        response to ``u`` at ``freq_hz`` (solve_friction_amplitudes; the ``steering`` rig:
        the identification's describing function); stuck when friction is "stuck"."""
        if self.friction != "operating" or core.vlm is None or not np.any(u) or freq_hz <= 0:
            return core
        key = (id(core), round(float(freq_hz), 4), np.round(u, 9).tobytes())
        hit = self._op_cache.get(key)
        if hit is None:
            from nibble_drake.analysis.linear.vehicle import solve_friction_amplitudes

            vlm = core.vlm
            try:
                model = None
                if core.rig == "steering":  # the identification's own balance (upper branch)
                    from nibble_drake.analysis.identification import identify_steering as ids

                    a = ids.steering_rig_amplitude(core.vehicle, abs(u[RACK]), float(freq_hz))
                    if math.isfinite(a):
                        model = vlm.with_amplitudes({"rack_pinion": a, "rack_housing": 0.0},
                                                    reference_frequency_hz=float(freq_hz))
                if model is None:
                    model, _ = solve_friction_amplitudes(
                        vlm, core.vlm_input(np.asarray(u, dtype=complex)), float(freq_hz))
                hit = dc.replace(core.from_vlm(*model.matrices(float(freq_hz))),
                                 amplitudes=dict(model.amplitudes))
            except (np.linalg.LinAlgError, ValueError):
                hit = core
            if len(self._op_cache) > 20000:
                self._op_cache.clear()
            self._op_cache[key] = hit
        return hit

    def refit_core(self, core, u, freq_hz, *, initial=None):
        """The contacts re-solved with the effects (:func:`.refit.refit_core`)."""
        from nibble_drake.analysis.gap.model.refit import refit_core

        return refit_core(core, u, freq_hz, initial=initial, warm=self._refit_warm)

    def sensor_response(self, kind, params, freq_hz):
        """Cached complex sensor response (see sensors.frequency_response)."""
        if params is not None and (self._sensor_key or (None,))[0] is not params:
            self._sensor_key = (params, dc.astuple(params))  # astuple is slow: once per set
        key = (kind, None if params is None else self._sensor_key[1], float(freq_hz))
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
    def core(self, speed_mph, condition, vehicle=None, *, rig=None):
        """The cached :class:`LinearCore` at a speed (rounded) and condition (``"road"``,
        ``"shop"``, or ``"modal"``: standing, on ``rig``, runs.RIGS, default DEFAULT_RIG)."""
        vehicle = self.vehicle if vehicle is None else vehicle
        if condition == "modal":
            rig = rig or DEFAULT_RIG
            if rig not in RIGS:
                raise InputError(f"rig: expected one of {', '.join(RIGS)}, got {rig!r}")
            key = (_vehicle_key(vehicle), "modal", rig)
            if key not in self._cache:
                self._cache[key] = (linearise_core(vehicle, speed=0.0, condition="road")
                                    if rig == "axle" else linearise_rig_core(vehicle, rig))
            return self._cache[key]
        key_speed = round(speed_mph / SPEED_STEP_MPH) * SPEED_STEP_MPH
        key = (_vehicle_key(vehicle), condition, key_speed)
        if key not in self._cache:
            self._cache[key] = linearise_core(vehicle, speed=key_speed * MPH_TO_MPS,
                                              condition=condition)
        return self._cache[key]

    # -------------------------------------------------------------- predict
    def predict(self, run, *, effects=(), channels=None, core_hook=None, reference=None,
                parts=False, friction_offset=None):
        """Predicted measured phasors ``{channel: {1: complex, 2: complex}}`` (SI).

        For a modal run order 1 is the shaker frequency (order 2 is zero).

        Args:
            run: a :class:`~nibble_drake.analysis.gap.io.runs.Run` (only its metadata is used).
            effects: ``[(effect, values)]`` applied in order (see effects.py).
            channels: channels to predict (default: all the model knows).
            core_hook: optional callable ``core -> core`` (nuisance scatter).
            reference: the run's :class:`PhaseReference` (default :func:`reference_of`).
            parts: return ``{"ref": phasors, "other": phasors}`` (the other wheel's part
                in its own wheel angle) instead of their combination.
            friction_offset: when the reference's offset is unknown, the phase (rad) by
                which the other wheel's part is turned into the reference wheel's angle for
                the friction state (a fitted value, as in diagnose.align; default 0).
        """
        effects = list(effects)
        ref = reference or reference_of(run, self.vehicle)
        condition = run.test if run.test in ("shop", "modal") else "road"
        for i, (eff, values) in enumerate(effects):
            if eff.grid is not None and not values.get("_node"):
                if eff.road_only and condition != "road":
                    rest = effects[:i] + effects[i + 1:]
                    return self.predict(run, effects=rest, channels=channels, core_hook=core_hook,
                                        reference=ref, parts=parts, friction_offset=friction_offset)
                return self._interpolated(run, effects, i, channels, core_hook, ref, parts,
                                          friction_offset)
        vehicle = self.run_vehicle(run)
        for eff, values in effects:
            vehicle = eff.vehicle(vehicle, values)
        exc = excitation_of(run, vehicle, reference=ref)
        core = self.core(run.speed_mph or 0.0, condition, vehicle, rig=rig_of(run))
        refit = (self.friction == "operating" and self.refit_friction and core.layout is None
                 and core.vlm is not None and bool(effects or core_hook)
                 and not any(e.name == "presliding_friction" for e, _ in effects))
        if self.friction == "operating":
            # nominal friction amplitudes (other wheel at its known offset, else 0: approximate)
            factor = other_factor(ref) if ref.offset_rad is not None else \
                np.exp(1j * (friction_offset or 0.0))
            u_nom = exc.parts["ref"][1] + factor * exc.parts["other"][1]
            if condition == "modal" and ref.shaker_logged:
                u_nom = u_nom / self.sensor_response(CHANNEL_SENSORS["shaker_force"],
                                                     self.sensors, exc.frequency_hz)
            nominal = self.operating_core(core, u_nom, exc.frequency_hz)
            if not refit:
                core = nominal
        cached = core_hook is None
        if core_hook is not None:
            core = core_hook(core)
        for eff, values in effects:
            changed = eff.linear(core, values)
            cached = cached and changed is core
            core = changed
        if refit:
            core, cached = self.refit_core(core, u_nom, exc.frequency_hz,
                                           initial=nominal.amplitudes), False
        inputs = self._part_inputs(run, effects, exc, ref, condition)
        wanted = [c for c in (channels or MODEL_OUTPUTS) if c in MODEL_OUTPUTS]
        side = mirrored_side(run)  # None: the rig model as it is, else every channel mirrored
        names = wanted if side is None else list(MODEL_OUTPUTS)
        rows, sensor_params = [core.channel_row(c) for c in names], self.sensors
        for eff, values in effects:
            sensor_params = eff.sensor_params(sensor_params, values)
        if condition == "modal" and ref.shaker_logged:
            h = self.sensor_response(CHANNEL_SENSORS["shaker_force"], sensor_params,
                                     exc.frequency_hz)
            inputs["ref"] = {k: u / h for k, u in inputs["ref"].items()}
        result = {}
        for part, by_order in inputs.items():
            ys = [self._order_phasors(core, by_order.get(k), k * exc.frequency_hz, names, rows,
                                      sensor_params, cached) for k in (1, 2)]
            out = on_shaker_side({c: {1: ys[0][c], 2: ys[1][c]} for c in names}, side, core.rig)
            out = {c: out[c] for c in wanted}
            for eff, values in effects:
                out = eff.post(out, values, run=run)
            result[part] = out
        return result if parts else combine(
            result, other_factor(ref) if ref.offset_rad is not None else 1.0)

    def _part_inputs(self, run, effects, exc, ref, condition):
        """The input phasors (N) per part and order; road/shop: through the effects' excitations."""
        inputs = {p: dict(v) for p, v in exc.parts.items()}
        if condition != "modal":
            for eff, values in effects:  # a one-wheel excitation stays on its wheel: the
                # other wheel's part (its own angle, turned by the offset) if not the reference
                side = eff.wheel or ref.side or "left"
                part = "ref" if side == (ref.side or "left") else "other"
                if part == "other" and ref.alone:  # the other wheel's excitation: not in it
                    continue
                inputs[part] = eff.excitation(inputs[part], values, run=run, side=side,
                                              wheel_hz=exc.frequency_hz)
        return inputs

    def _order_phasors(self, core, u, f, names, rows, sensor_params, cached):
        """The channels' phasors (SI, through the sensors) of one input ``u`` (N) at ``f`` (Hz)."""
        if u is None or not np.any(u) or f <= 0:
            return dict.fromkeys(names, 0j)
        y = self._frf(core, f, cached)[rows] @ u
        return {c: complex(v) * self.sensor_response(CHANNEL_SENSORS[c], sensor_params, f)
                for c, v in zip(names, y, strict=True)}

    def _interpolated(self, run, effects, i, channels, core_hook, ref, parts,
                      friction_offset=None):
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
            return self.predict(run, effects=eff_list, channels=channels, core_hook=core_hook,
                                reference=ref, parts=parts, friction_offset=friction_offset)

        if w <= 1e-12:
            return at(lo)
        if w >= 1 - 1e-12:
            return at(hi)
        a, b = at(lo), at(hi)
        if parts:
            return {p: blend(a[p], b[p], w) for p in a}
        return blend(a, b, w)


def linearise_core(vehicle, *, speed, condition):
    """The :class:`LinearCore` of the front axle (uniform tires, friction stuck) at ``speed``
    (m/s; 0 = standing, for modal runs), from
    :func:`~nibble_drake.analysis.linear.vehicle.linearize_vehicle` (``model="axle"``)."""
    from nibble_drake.analysis.linear.vehicle import linearize_vehicle

    try:  # the vehicle's own friction elements for the operating state (Iwan, at the mesh)
        vlm = linearize_vehicle(vehicle, model="axle", speed=speed, condition=condition,
                                inputs=list(_VLM_INPUTS), outputs=list(_CORE_OUTPUTS))
    except InputError:  # a friction model the describing functions do not cover: stuck
        vlm = linearize_vehicle(vehicle, model="axle", speed=speed, condition=condition,
                                friction_model="linear", inputs=list(_VLM_INPUTS),
                                outputs=list(_CORE_OUTPUTS))
    lin = vlm.base
    return LinearCore(A=lin.A, B=lin.B, C=lin.C, D=lin.D, states=tuple(lin.state_names),
                      outputs=tuple(_CORE_OUTPUTS[n] for n in lin.output_names),
                      speed=speed, vehicle=vehicle, condition=condition, vlm=vlm)


@dc.dataclass(frozen=True)
class _RigLayout:
    """A one-corner rig model's inputs/outputs in the core's layout; the shaker's (right,
    massless) tie rod carries minus the shaker force."""

    in_cols: tuple  # core input column of each vlm input
    out_rows: tuple  # core output row of each vlm output
    n_outputs: int
    shaker_row: int  # core row of tie_rod_force_right

    def embed(self, B, C, D):
        n, nu = B.shape[0], len(INPUTS)
        B2 = np.zeros((n, nu))
        B2[:, list(self.in_cols)] = B
        C2 = np.zeros((self.n_outputs, n))
        C2[list(self.out_rows)] = C
        D2 = np.zeros((self.n_outputs, nu))
        D2[np.ix_(list(self.out_rows), list(self.in_cols))] = D
        D2[self.shaker_row, RACK] = -1.0
        return B2, C2, D2


def linearise_rig_core(vehicle, rig):
    """The :class:`LinearCore` of a modal run on ``rig`` (``steering``,
    ``vehicle_one_knuckle``): the identification's rig model (:func:`~nibble_drake.analysis.
    identification.identify_steering.rig_linear_model`) in the axle core's layout (the
    right corner's channels zero, ``tie_rod_force_right`` = minus the shaker force)."""
    from nibble_drake.analysis.identification.identify_steering import rig_linear_model

    ident = {"steering": "steering", "vehicle_one_knuckle": "vehicle"}[rig]
    ins = list(_VLM_INPUTS[:3])
    outs = [n for n in _CORE_OUTPUTS if not n.endswith("_right")]
    try:
        vlm = rig_linear_model(vehicle, ident, inputs=ins, outputs=outs,
                               friction_model=vehicle.friction.model)
    except InputError:  # a friction model the describing functions do not cover: stuck
        vlm = rig_linear_model(vehicle, ident, inputs=ins, outputs=outs,
                               friction_model="linear")
    lin = vlm.base
    names = tuple(_CORE_OUTPUTS.values())
    layout = _RigLayout(in_cols=tuple(_VLM_INPUTS.index(n) for n in lin.input_names),
                        out_rows=tuple(names.index(_CORE_OUTPUTS[n])
                                       for n in lin.output_names),
                        n_outputs=len(names),
                        shaker_row=names.index("tie_rod_force_right"))
    B, C, D = layout.embed(lin.B, lin.C, lin.D)
    return LinearCore(A=lin.A, B=B, C=C, D=D, states=tuple(lin.state_names), outputs=names,
                      speed=0.0, vehicle=vehicle, condition="road", sides=("left",),
                      vlm=vlm, rig=rig, layout=layout)


def rig_of(run):
    """A modal run's test setup (``run.rig`` or :data:`DEFAULT_RIG`); None when rolling."""
    if run.test != "modal":
        return None
    return getattr(run, "rig", None) or DEFAULT_RIG
