"""The drifting axle's fast path: the beat envelope of two wheels rolling at their own rates.

When the two front tires roll on different effective radii (different inflation pressures,
:mod:`nibble_drake.systems.tire.pressure`), the left and right first orders run at
``f_L = v / (2 pi R_L)`` and ``f_R = v / (2 pi R_R)``: their relative phase
``phi(t) = 2 pi (f_R - f_L) t + phi_0`` drifts, the axle has no periodic steady state, and
the steering-wheel acceleration is a beat,

    a(t) = Re(a_L e^{i 2 pi f_L t} + a_R e^{i 2 pi f_R t}),
    envelope |a_L + a_R e^{i phi}|, phi swept over [0, 2 pi) once per 1 / |f_R - f_L|,

``a_L`` the response to the left wheel's order-1 excitation alone at ``f_L``, ``a_R`` the
right's alone at ``f_R`` (each wheel weight's exact blocked hub force ``m R_H Omega^2
e^{ja} [j, -1]`` at its own wheel speed, on the linearised axle with each tire at its own
pressure). Its maximum and minimum are the in-phase-like and opposed-phase-like responses
of the locked axle (both weights at the same, or opposite, angle), which the envelope
visits once per beat period.

Two methods, as :mod:`~nibble_drake.analysis.linear.vehicle.response`:

- ``linear``: the friction stuck; exact superposition.
- ``periodic`` (default): the friction by its describing functions, quasi-statically: the
  beat (periods of ~10 s) is slow against the steering mode's decay (~0.2 s), so at each
  phi the friction contacts sit at the self-consistent first-harmonic amplitudes of the
  combined excitation (harmonic balance at the mean wheel frequency), and ``a_L``, ``a_R``
  are that equivalent-linear model's responses at ``f_L`` and ``f_R``. The ``alone``
  phasors are each wheel's own harmonic balance.

Units: SI inside (rad/s^2, Hz, m/s, rad); ``*_dps2`` keys in deg/s^2.
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake import units
from nibble_drake.analysis.linear.vehicle import response as vr
from nibble_drake.analysis.linear.vehicle.balance import _respond, solve_friction_amplitudes
from nibble_drake.analysis.linear.vehicle.linearize import linearize_vehicle
from nibble_drake.errors import InputError, SimulationError
from nibble_drake.systems.tire import pressure as tire_pressure

SIDES = ("left", "right")


@dc.dataclass
class DriftingAxle:
    """The beat of a drifting axle's order-1 steering-wheel acceleration.

    Attributes:
        speed: m/s. method: periodic|linear. friction_model: the linear model's.
        wheel_hz: side -> first wheel order, Hz. beat_hz: |f_R - f_L|, Hz.
        phases_rad: the relative phases phi swept (rad, right order-1 against left).
        sw_accel: |a_L + a_R e^{i phi}| per phase, rad/s^2 (the envelope).
        alone: side -> that wheel's order-1 SW acceleration phasor alone, rad/s^2.
        maximum, minimum: rad/s^2, the envelope's extremes; phase_of_maximum,
        phase_of_minimum: rad.
    """

    speed: float
    method: str
    friction_model: str
    wheel_hz: dict
    beat_hz: float
    phases_rad: np.ndarray
    sw_accel: np.ndarray
    alone: dict
    maximum: float
    minimum: float
    phase_of_maximum: float
    phase_of_minimum: float

    @property
    def beat_period_s(self):
        """s, 1 / beat_hz (inf for a locked axle)."""
        return math.inf if self.beat_hz == 0 else 1.0 / self.beat_hz

    def at(self, phase_rad):
        """rad/s^2: the envelope at the swept phase nearest ``phase_rad``."""
        d = np.angle(np.exp(1j * (self.phases_rad - phase_rad)))
        return float(self.sw_accel[int(np.argmin(np.abs(d)))])

    def to_dict(self):
        """JSON-ready summary (SI and deg/s^2 keys)."""
        return {
            "speed_mph": units.mps_to_mph(self.speed), "method": self.method,
            "friction": self.friction_model,
            "wheel_hz_left": self.wheel_hz["left"], "wheel_hz_right": self.wheel_hz["right"],
            "beat_hz": self.beat_hz,
            "beat_period_s": None if self.beat_hz == 0 else self.beat_period_s,
            "envelope_max_dps2": units.rad_to_deg(self.maximum),
            "envelope_min_dps2": units.rad_to_deg(self.minimum),
            "phase_of_max_deg": units.rad_to_deg(self.phase_of_maximum),
            "phase_of_min_deg": units.rad_to_deg(self.phase_of_minimum),
            "left_alone_dps2": units.rad_to_deg(abs(self.alone["left"])),
            "right_alone_dps2": units.rad_to_deg(abs(self.alone["right"])),
        }


def _rim_input(vlm, vehicle, side, grams, angle_rad):
    omega = vlm.speed / tire_pressure.rolling_radius(vehicle, side, vlm.condition)
    return vr.input_vector(vlm, {side: vr.rim_weight_phasor(
        mass_kg=units.g_to_kg(grams), omega=omega, rim_radius=vehicle.tire.rim_radius,
        angle_rad=angle_rad)})


def _sw(model, u, frequency_hz):
    _, y = _respond(model, u, frequency_hz)
    return complex(y[model.base.output_index(vr.OUTPUT)])


def _balanced(vlm, u, frequency_hz, initial=None):
    model, info = solve_friction_amplitudes(vlm, u, frequency_hz, initial=initial)
    if not info["converged"]:
        raise SimulationError(f"harmonic balance did not converge at "
                              f"{units.mps_to_mph(vlm.speed):.2f} mph (residual "
                              f"{info['residual']:.2g})")
    return model, info


def drifting_axle_envelope(vehicle, *, speed, left_g=28.0, right_g=28.0, left_angle_rad=0.0,
                           right_angle_rad=0.0, method="periodic", friction_model=None,
                           phases=72, vlm=None):
    """Beat envelope of the order-1 SW acceleration of the front axle whose wheels roll at
    their own rates (the module doc says what it is).

    Args:
        vehicle: :class:`~nibble_drake.params.Vehicle` (each tire at its
            ``tire.inflation_pressure``; equal pressures give a locked axle, whose envelope
            is the locked axle's response against the weights' relative angle).
        speed: m/s. left_g, right_g: wheel weights at the rim radius, g.
        left_angle_rad, right_angle_rad: the weights' angles at phi = 0, rad.
        method: "periodic" (friction by describing functions, quasi-static) or "linear"
            (friction stuck). friction_model: iwan|thesis|linear (default the vehicle's).
        phases: number of relative phases over [0, 2 pi).
        vlm: the axle's linear model at ``speed`` to reuse (``linearize_vehicle``).

    Returns:
        :class:`DriftingAxle` (envelope in rad/s^2).
    """
    vr.check_method(method)
    if not (int(phases) == phases and phases >= 4):
        raise InputError(f"phases: expected an integer >= 4, got {phases!r}")
    if vlm is None:
        vlm = linearize_vehicle(vehicle, model="axle", speed=float(speed),
                                friction_model=friction_model)
    if tuple(vlm.sides) != SIDES:
        raise InputError("drifting axle: expected the axle's linear model (left and right)")
    f = {s: tire_pressure.wheel_hz(vehicle, s, speed, vlm.condition) for s in SIDES}
    u = {"left": _rim_input(vlm, vehicle, "left", left_g, left_angle_rad),
         "right": _rim_input(vlm, vehicle, "right", right_g, right_angle_rad)}
    phi = 2.0 * math.pi * np.arange(int(phases)) / int(phases)
    if method == "linear":
        stuck = vlm.with_amplitudes({n: 0.0 for n in vlm.contacts})
        alone = {s: _sw(stuck, u[s], f[s]) for s in SIDES}
        env = np.abs(alone["left"] + alone["right"] * np.exp(1j * phi))
    else:
        alone = {}
        for s in SIDES:
            model, _ = _balanced(vlm, u[s], f[s])
            alone[s] = _sw(model, u[s], f[s])
        f_mean = 0.5 * (f["left"] + f["right"])
        env = np.zeros(phi.size)
        warm = None
        for k, p in enumerate(phi):
            e = complex(math.cos(p), math.sin(p))
            model, info = _balanced(vlm, u["left"] + e * u["right"], f_mean, initial=warm)
            warm = {n: a for n, a in info["amplitudes"].items() if a > 0} or None
            env[k] = abs(_sw(model, u["left"], f["left"]) + e * _sw(model, u["right"], f["right"]))
    kmax, kmin = int(np.argmax(env)), int(np.argmin(env))
    return DriftingAxle(speed=float(speed), method=method, friction_model=vlm.friction_model,
                        wheel_hz=f, beat_hz=abs(f["right"] - f["left"]), phases_rad=phi,
                        sw_accel=env, alone=alone, maximum=float(env[kmax]),
                        minimum=float(env[kmin]), phase_of_maximum=float(phi[kmax]),
                        phase_of_minimum=float(phi[kmin]))
