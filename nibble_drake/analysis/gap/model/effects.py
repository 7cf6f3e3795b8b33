"""Candidate unmodelled effects: bounded augmentations of the fast forward model.

Each effect is a small class with 1-3 named, bounded parameters (SI unless the
name says otherwise), a ``subsystem`` (tire, suspension, steering, chassis,
sensor: where its gap first shows along the transfer path) and up to five hooks
that the :class:`~nibble_drake.analysis.gap.model.forward.ForwardModel` calls:

* ``vehicle(vehicle, values)``: a parameter change, re-linearised (cached on a
  grid of the single parameter and interpolated, see ``grid``);
* ``linear(core, values)``: an exact change of the linearised state space
  (added forces on the steering coordinates, feedback through the model's
  force inputs, added states);
* ``excitation(forces, values, ...)``: added hub-force phasors;
* ``sensor_params(params, values)``: a changed sensor layer;
* ``post(phasors, values, ...)``: a change of the predicted measured phasors.

The steering coordinates are those of :mod:`nibble_drake.systems.steering`
(``steering.x0..x5`` = rack x, housing y, steering wheel theta, and their
rates); a generalised force ``G . [state; input]`` on coordinate q adds
``G / M_qq`` to the rate row of q and to the acceleration output of q.
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake.errors import InputError

__all__ = ["EFFECTS", "Effect", "effect_by_name"]

_Q = {"rack": ("steering.x0", "steering.x3", "rack_acceleration"),
      "housing": ("steering.x1", "steering.x4", "rack_housing_acceleration"),
      "sw": ("steering.x2", "steering.x5", "sw_angular_acceleration")}


def _mass(core, coord):
    p = core.vehicle.steering
    return {"rack": p.rack_mass + p.pinion_inertia / p.pinion_radius**2,
            "housing": p.housing_mass, "sw": p.sw_inertia}[coord]


def add_force(core, coord, g_state, g_input=None, *, mass=None):
    """Add a generalised force ``g_state . x + g_input . u`` on a steering coordinate."""
    m = _mass(core, coord) if mass is None else mass
    v = core.state(_Q[coord][1])
    acc = core.output(_Q[coord][2])
    core.A[v] += g_state / m
    core.C[acc] += g_state / m
    if g_input is not None:
        core.B[v] += g_input / m
        core.D[acc] += g_input / m
    return core


def feedback(core, input_col, out_row, gain):
    """Close ``u[input_col] += gain * y[out_row]`` (y must not feed through from u)."""
    A, B, C, D = core.A, core.B, core.C, core.D
    b, d = B[:, [input_col]], D[:, [input_col]]
    c, dd = C[[out_row], :], D[[out_row], :]
    core.A = A + gain * b @ c
    core.B = B + gain * b @ dd
    core.C = C + gain * d @ c
    core.D = D + gain * d @ dd
    return core


class Effect:
    """Base of the candidate effects; hooks default to the identity."""

    name = ""
    subsystem = ""
    parameters = ()  # names
    bounds = {}  # name -> (low, high)
    nominal = {}  # the values that reproduce the nominal model
    synth_magnitude = {}  # typical values of a clearly visible effect (synth-measured)
    grid = None  # (param, values) for a vehicle-parameter effect: re-linearised nodes
    road_only = False
    log_parameters = ()  # parameters fitted in log scale (bounds > 0)
    is_parameter = False  # a vehicle-parameter change (param:NAME, param_effects.py)
    wheel = None
    """The physical wheel an excitation effect belongs to (``"left"``/``"right"``); None:
    it follows the run's reference wheel."""

    def vehicle(self, vehicle, values):
        return vehicle

    def linear(self, core, values):
        return core

    def excitation(self, forces, values, *, run=None, wheel_hz=None, side="left"):
        """Added input phasors: ``forces[order]`` is an array over the core's inputs
        (forward.INPUTS); ``side`` is the wheel whose angle the phasors use (the run's
        reference wheel, or the effect's own :attr:`wheel` when that is the other one)."""
        return forces

    def sensor_params(self, params, values):
        return params

    def post(self, phasors, values, *, run=None):
        return phasors

    def clip(self, values):
        """Values within the bounds (a dict)."""
        return {k: float(np.clip(values[k], *self.bounds[k])) for k in self.parameters}

    def to_dict(self):
        return {"name": self.name, "subsystem": self.subsystem,
                "parameters": list(self.parameters),
                "bounds": {k: list(v) for k, v in self.bounds.items()}}


class SteeringDissipation(Effect):
    """Extra dissipation in the steering gear (hydraulic valve, seals, column).

    The thesis found the simulated steering-wheel acceleration too high near the
    nibble resonance and blamed missing dissipation. Modelled as a viscous
    damper ``c_rack`` (N s/m) between the rack and the chassis: it lowers and
    broadens the resonance peak of every steering channel, more near resonance.
    """

    name = "steering_dissipation"
    subsystem = "steering"
    parameters = ("rack_damping_Ns_per_m",)
    bounds = {"rack_damping_Ns_per_m": (0.0, 20000.0)}
    nominal = {"rack_damping_Ns_per_m": 0.0}
    synth_magnitude = {"rack_damping_Ns_per_m": 6000.0}

    def linear(self, core, values):
        core = core.copy()
        g = np.zeros(core.A.shape[0])
        g[core.state("steering.x3")] = -values["rack_damping_Ns_per_m"]
        return add_force(core, "rack", g)


class DriverHands(Effect):
    """The driver's hands on the rim: added inertia, a grip stiffness and damping to ground.

    Hands add ``inertia`` (kg m^2) to the steering wheel and hold it through the
    arms' stiffness ``stiffness`` (N m/rad) and damping ``damping`` (N m s/rad);
    the steering-wheel channels drop and the column mode shifts down.
    """

    name = "driver_hands"
    subsystem = "steering"
    parameters = ("inertia_kgm2", "stiffness_Nm_per_rad", "damping_Nms_per_rad")
    bounds = {"inertia_kgm2": (0.0, 0.15), "stiffness_Nm_per_rad": (0.0, 300.0),
              "damping_Nms_per_rad": (0.0, 3.0)}
    nominal = {"inertia_kgm2": 0.0, "stiffness_Nm_per_rad": 0.0, "damping_Nms_per_rad": 0.0}
    synth_magnitude = {"inertia_kgm2": 0.04, "stiffness_Nm_per_rad": 40.0,
                       "damping_Nms_per_rad": 0.6}

    def linear(self, core, values):
        core = core.copy()
        n = core.A.shape[0]
        g = np.zeros(n)
        g[core.state("steering.x2")] = -values["stiffness_Nm_per_rad"]
        g[core.state("steering.x5")] = -values["damping_Nms_per_rad"]
        add_force(core, "sw", g)
        i_sw = _mass(core, "sw")
        scale = i_sw / (i_sw + values["inertia_kgm2"])
        v, acc = core.state("steering.x5"), core.output("sw_angular_acceleration")
        for M, row in ((core.A, v), (core.B, v), (core.C, acc), (core.D, acc)):
            M[row] *= scale
        return core


class Misalignment(Effect):
    """Tie-rod/rack axis misalignment: only ``cos(beta)`` of the tie-rod force drives the rack.

    The model takes the tie rod along the rack axis; an angle ``beta`` (deg)
    between them leaves the tie-rod force (what the gauge reads) but passes only
    ``cos(beta)`` of it into the rack: the rack, pinion and steering-wheel
    channels drop relative to the tie-rod force.
    """

    name = "misalignment"
    subsystem = "steering"
    parameters = ("angle_deg",)
    bounds = {"angle_deg": (0.0, 60.0)}
    nominal = {"angle_deg": 0.0}
    synth_magnitude = {"angle_deg": 35.0}

    def linear(self, core, values):
        core = core.copy()
        k = -(1.0 - math.cos(math.radians(values["angle_deg"])))
        return feedback(core, 2, core.output("rack_force"), k)


class StrainGaugeGain(Effect):
    """Tie-rod strain-gauge calibration error: the logged force is ``gain`` x the true one.

    The thesis measured about twice the simulated tie-rod force and listed the
    gauge calibration among the suspects. Only the tie-rod channels change, by
    the same real factor at every speed.
    """

    name = "strain_gauge_gain"
    subsystem = "sensor"
    parameters = ("gain",)
    bounds = {"gain": (0.3, 3.0)}
    nominal = {"gain": 1.0}
    synth_magnitude = {"gain": 2.0}

    def post(self, phasors, values, *, run=None):
        out = dict(phasors)
        for c in ("tie_rod_force_left", "tie_rod_force_right"):
            if c in out:
                out[c] = {k: v * values["gain"] for k, v in out[c].items()}
        return out


class ChassisMode(Effect):
    """A chassis/crossmember lateral mode under the rack housing (thesis future work).

    The housing's bushing ``K_h, C_h`` is anchored to a modal mass ``m_c`` (kg)
    on a spring to ground tuned to ``frequency_hz`` (5 % damping) instead of to
    rigid ground: the housing acceleration grows near that frequency and the
    steering resonance is pulled.
    """

    name = "chassis_mode"
    subsystem = "chassis"
    parameters = ("frequency_hz", "modal_mass_kg")
    bounds = {"frequency_hz": (8.0, 40.0), "modal_mass_kg": (5.0, 200.0)}
    nominal = {"frequency_hz": 40.0, "modal_mass_kg": 200.0}  # stiff, heavy: ~rigid
    synth_magnitude = {"frequency_hz": 17.0, "modal_mass_kg": 25.0}
    damping_ratio = 0.05

    def linear(self, core, values):
        core = core.copy()
        p = core.vehicle.steering
        n, nu = core.A.shape[0], core.B.shape[1]
        m_c = values["modal_mass_kg"]
        k_c = m_c * (2 * math.pi * values["frequency_hz"]) ** 2
        c_c = 2 * self.damping_ratio * math.sqrt(k_c * m_c)
        A = np.zeros((n + 2, n + 2))
        A[:n, :n] = core.A
        B = np.vstack([core.B, np.zeros((2, nu))])
        C = np.hstack([core.C, np.zeros((core.C.shape[0], 2))])
        y, vy = core.state("steering.x1"), core.state("steering.x4")
        xc, vc = n, n + 1
        acc = core.output("rack_housing_acceleration")
        # housing: + (K_h x_c + C_h v_c) / M_h
        A[vy, xc] += p.housing_stiffness / p.housing_mass
        A[vy, vc] += p.housing_damping / p.housing_mass
        C[acc, xc] += p.housing_stiffness / p.housing_mass
        C[acc, vc] += p.housing_damping / p.housing_mass
        A[xc, vc] = 1.0
        A[vc, y] = p.housing_stiffness / m_c
        A[vc, vy] = p.housing_damping / m_c
        A[vc, xc] = -(p.housing_stiffness + k_c) / m_c
        A[vc, vc] = -(p.housing_damping + c_c) / m_c
        return dc.replace(core, A=A, B=B, C=C, D=core.D.copy(),
                          states=core.states + ("chassis.x", "chassis.v"))


class PreslidingFriction(Effect):
    """Pre-sliding (partial-slip) friction at the rack-pinion contact instead of stuck.

    The nominal fast model holds the mesh friction at its nominal state (stuck, or
    for the Iwan vehicle the describing function at the nominal response's
    amplitude). A contact slipping more than that (a weaker or more worn mesh,
    pre-sliding the nominal does not have): its secant stiffness is
    ``stiffness_scale`` x the nominal one and it dissipates (loss factor
    ``loss_factor``, as an equivalent viscous torque at 15 Hz): the resonance
    softens and its peak drops.
    """

    name = "presliding_friction"
    subsystem = "steering"
    parameters = ("stiffness_scale", "loss_factor")
    bounds = {"stiffness_scale": (0.05, 1.0), "loss_factor": (0.0, 1.0)}
    nominal = {"stiffness_scale": 1.0, "loss_factor": 0.0}
    synth_magnitude = {"stiffness_scale": 0.3, "loss_factor": 0.3}
    reference_hz = 15.0

    def linear(self, core, values):
        core = core.copy()
        w = core.state("steering.x5")
        z = core.state("rack_pinion_friction.x0")
        acc = core.output("sw_angular_acceleration")
        i_sw = _mass(core, "sw")
        k_stuck = -core.A[w, z] * i_sw  # N m/rad
        s = values["stiffness_scale"]
        g = np.zeros(core.A.shape[0])
        g[z] = (1.0 - s) * k_stuck
        g[w] = -values["loss_factor"] * s * k_stuck / (2 * math.pi * self.reference_hz)
        del acc
        return add_force(core, "sw", g)


class KingpinFriction(Effect):
    """Dry friction in the ball joints / kingpin: an equivalent viscous toe damping.

    Coulomb friction resisting the knuckle's rotation about the kingpin axis
    acts, at the nibble amplitude, as a viscous damping of the toe motion (its
    describing function). Applied as a hub longitudinal force proportional to
    the knuckle yaw rate, ``-damping x yaw rate`` (N per rad/s), with the sign
    that makes it dissipative (the hub's longitudinal force arm about the
    kingpin turns it into a moment): the wheel-toe path is damped at its source.
    """

    name = "kingpin_friction"
    subsystem = "suspension"
    parameters = ("toe_damping_N_per_radps",)
    bounds = {"toe_damping_N_per_radps": (0.0, 2.0e4)}
    nominal = {"toe_damping_N_per_radps": 0.0}
    synth_magnitude = {"toe_damping_N_per_radps": 3.0e3}

    def linear(self, core, values):
        from nibble_drake.analysis.gap.model.forward import HUB

        core = core.copy()
        c = values["toe_damping_N_per_radps"]
        if c == 0:
            return core
        H = core.frf(14.0)
        gains = []
        for side in core.sides:  # both corners' kingpins
            row = core.output(f"knuckle_yaw_rate_{side}")
            col = HUB[side][0]
            sign = 1.0 if H[row, col].real >= 0 else -1.0  # collocated: dissipative
            gains.append((col, row, -sign * c))
        for col, row, g in gains:
            core = feedback(core, col, row, g)
        return core


class TireLateralForce(Effect):
    """Idealised lateral tire force: the cornering stiffness is off by ``scale``.

    The model's lateral tire force is ``-C_alpha x toe`` (no relaxation, no
    pneumatic trail, a cornering stiffness not from a measurement); the thesis
    listed it among the tie-rod force suspects. A different effective
    ``C_alpha`` changes the toe restraint on the road (not in the shop). Re-
    linearised at grid nodes of the scale and interpolated.
    """

    name = "tire_lateral_force"
    subsystem = "tire"
    parameters = ("cornering_scale",)
    bounds = {"cornering_scale": (0.25, 4.0)}
    nominal = {"cornering_scale": 1.0}
    synth_magnitude = {"cornering_scale": 2.5}
    grid = ("cornering_scale", (0.25, 0.4, 0.63, 1.0, 1.6, 2.5, 4.0))
    road_only = True

    def vehicle(self, vehicle, values):
        s = values["cornering_scale"]
        if s == 1.0:
            return vehicle
        return dc.replace(vehicle, tire=dc.replace(
            vehicle.tire, cornering_stiffness=vehicle.tire.cornering_stiffness * s))


class SecondOrderExcitation(Effect):
    """Second-order excitation (run-out, radial stiffness variation) the weights do not give.

    A second-harmonic radial hub force of amplitude ``force_N`` (N, speed-
    independent as stiffness-variation/run-out forces are at low speed) at
    phase ``phase_deg`` relative to the wheel angle: order-2 content in every
    channel where the nominal has none. It belongs to one tire, the left one
    (:attr:`wheel`), whichever rim carries the run's weights: the phase is relative
    to the left wheel's angle, and a run referenced to the right wheel (weights on
    the right rim only) gets it through the measured offset between the two wheel
    angles (forward.predict).
    """

    name = "second_order_excitation"
    subsystem = "tire"
    wheel = "left"
    parameters = ("force_N", "phase_deg")
    bounds = {"force_N": (0.0, 400.0), "phase_deg": (-180.0, 180.0)}
    nominal = {"force_N": 0.0, "phase_deg": 0.0}
    synth_magnitude = {"force_N": 120.0, "phase_deg": 60.0}

    def excitation(self, forces, values, *, run=None, wheel_hz=None, side="left"):
        from nibble_drake.analysis.gap.model.forward import HUB, INPUTS

        out = dict(forces)
        f2 = values["force_N"] * np.exp(1j * math.radians(values["phase_deg"]))
        u = np.array(out.get(2, np.zeros(len(INPUTS), dtype=complex)), dtype=complex)
        u[HUB[side][1]] += f2  # radial force on that wheel's hub, in its angle
        out[2] = u
        return out


class SensorFilter(Effect):
    """Sensor filter dynamics: the anti-alias low passes cut off at ``bandwidth_hz``, not 50 Hz.

    Every channel's Butterworth low pass (order by sensor kind) moves; gyros
    (3rd order) shift phase more than accelerometers and strain gauges (2nd).
    """

    name = "sensor_filter"
    subsystem = "sensor"
    parameters = ("bandwidth_hz",)
    bounds = {"bandwidth_hz": (12.0, 200.0)}
    nominal = {"bandwidth_hz": 50.0}
    synth_magnitude = {"bandwidth_hz": 22.0}

    def sensor_params(self, params, values):
        from nibble_drake.params import SensorParams

        p = SensorParams() if params is None else params
        return dc.replace(p, bandwidth_hz=values["bandwidth_hz"])


EFFECTS = {cls.name: cls() for cls in (
    SteeringDissipation, DriverHands, Misalignment, StrainGaugeGain, ChassisMode,
    PreslidingFriction, KingpinFriction, TireLateralForce, SecondOrderExcitation,
    SensorFilter)}
"""The effect library, by name."""


def effect_by_name(name):
    """The library effect called ``name``; InputError listing the library otherwise
    (``param:NAME`` effects:
    :func:`~nibble_drake.analysis.gap.model.param_effects.effect_named`)."""
    if name not in EFFECTS:
        raise InputError(f"--effects: unknown effect {name!r} (expected one of "
                         f"{', '.join(EFFECTS)} or param:NAME[,NAME...])")
    return EFFECTS[name]
