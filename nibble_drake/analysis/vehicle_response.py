"""Fast order-1 steering-wheel response of the vehicle over a speed sweep (linearised).

The time-domain vehicle run costs ~20-30 s of wall time per simulated second, far too slow
for sensitivity and tolerance studies of hundreds of evaluations. This module gives the
same order-1 quantity from the linearised vehicle instead:

1. :func:`linear_vehicle` builds :func:`~nibble_drake.diagrams.corner.build_vehicle_model`
   with a **uniform tire** and ``friction="linear"`` (both friction contacts **stuck**:
   linear springs, no slip, no friction loss) and linearises it (AutoDiffXd through every
   subsystem, :func:`~nibble_drake.analysis.linear.linearize`) at the curb context, from
   ``hub_force_input_{side}`` ([Fx, Fz] N) to ``sw_angular_acceleration`` (rad/s^2). With
   a uniform tire the curb state is an equilibrium (the hub spin is prescribed).
2. A wheel weight ``m`` at the rim radius ``R_H`` and angle ``a`` is exactly a rotating hub
   force ``m R_H Omega^2 (-sin(Omega t + a), -cos(Omega t + a))`` (the tire model's own rim
   force, :mod:`nibble_drake.systems.tire`), i.e. the phasor ``F = m R_H Omega^2 e^{ja}
   [j, -1]`` with ``f(t) = Re(F e^{j Omega t})``. Measured HSU force variation is the
   phasor ``A e^{-j phase}`` per direction (:mod:`nibble_drake.systems.force_variation`).
3. The order-1 steering-wheel acceleration is ``|H(j Omega) F|`` with ``H = C (j Omega I -
   A)^-1 B + D`` at the wheel frequency ``Omega = v / R`` (R the rolling radius).

What it assumes: small motion about curb (the linearisation), friction stuck (no
describing-function amplitude dependence), and the rim weight's second-order couplings
(its share of hub inertia, the hub-twist modulation of its angle) dropped. With linear
friction it agrees with the time-domain run (``simulate_vehicle(friction="linear")``) to
within a few percent (tested). With the refitted Iwan friction the time domain is about
twice as high at the 400 deg/s^2 level (816.9 deg/s^2 for 13.6 g at 80 mph, corner): the
element microslips, the steering-wheel mode softens toward the wheel band. Friction slip
needs a describing-function response; see docs/sensitivity.md.

Speed enters the linearisation only through the tire's prescribed spin; the matrices are
found to be identical at all speeds for the F-150 (hub spin prescribed, no speed-dependent
tire terms), so :func:`speed_sweep` linearises at the two ends of the sweep and reuses one
model when they agree (to 1e-10 relative), otherwise it linearises at every speed.

For HSU-driven runs (``tire="force_source"``) the tire is replaced by the measured blocked
forces (:class:`~nibble_drake.systems.force_variation.ForceVariationSource`), as
``simulate_vehicle(force_variation=...)`` does, and the HSU phasors drive the hub input.
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake import units
from nibble_drake.analysis.linear import frf_matrix, linearize
from nibble_drake.errors import InputError
from nibble_drake.params import HsuResults, Nonuniformity

MODELS = {"corner": ("left",), "axle": ("left", "right")}
TIRES = ("rigid_ring", "force_source")
OUTPUT = "sw_angular_acceleration"


@dc.dataclass
class LinearVehicle:
    """One linearisation of the vehicle: ``x' = A x + B f``, ``sw_accel = C x + D f``.

    Attributes:
        A, B, C, D: matrices; input f = [Fx, Fz] N at the hub of ``side``; output the
            steering-wheel angular acceleration, rad/s^2.
        speed: m/s at which it was linearised. side: the driven corner.
        rolling_radius: m (wheel frequency = speed / rolling_radius / 2 pi).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    speed: float
    side: str
    rolling_radius: float

    def frf(self, omega):
        """H(j omega) (1 x 2 complex, rad/s^2 per N) at each ``omega`` (rad/s): (k, 2)."""
        return frf_matrix(self.A, self.B, self.C, self.D, np.asarray(omega) / (2 * np.pi))[:, 0, :]

    def matrices(self):
        return self.A, self.B, self.C, self.D


def linear_vehicle(vehicle, *, speed, model="corner", tire="rigid_ring", side="left"):
    """Linearise the vehicle (uniform tire, stuck friction) at curb; see the module doc.

    Args:
        vehicle: :class:`~nibble_drake.params.Vehicle`.
        speed: m/s.
        model: "corner" or "axle".
        tire: "rigid_ring" (uniform rigid-ring tire) or "force_source" (tire replaced by
            the HSU force source with zero force variation).
        side: the corner whose hub force input is the input.

    Returns:
        :class:`LinearVehicle`.
    """
    from nibble_drake.diagrams.corner import build_vehicle_model

    if model not in MODELS:
        raise InputError(f"--model: expected corner or axle, got {model!r}")
    if tire not in TIRES:
        raise InputError(f"tire: expected one of {', '.join(TIRES)}, got {tire!r}")
    sides = MODELS[model]
    if side not in sides:
        raise InputError(f"side: {side!r} is not in the {model} model")
    fv = {s: HsuResults(harmonics=[]) for s in sides} if tire == "force_source" else None
    vm = build_vehicle_model(vehicle, sides=sides, speed=float(speed), friction="linear",
                             nonuniformity={s: Nonuniformity() for s in sides},
                             force_variation=fv)
    ctx = vm.default_context()
    lin = linearize(vm.diagram, ctx, input_ports=[f"hub_force_input_{side}"],
                    output_ports=[OUTPUT], method="autodiff")
    return LinearVehicle(A=lin.A, B=lin.B, C=lin.C, D=lin.D, speed=float(speed), side=side,
                         rolling_radius=float(vehicle.tire.rolling_radius))


def _same(a, b, rtol=1e-10):
    for x, y in zip(a.matrices(), b.matrices(), strict=True):
        scale = max(float(np.max(np.abs(x))) if x.size else 0.0, 1e-300)
        if x.shape != y.shape or float(np.max(np.abs(x - y), initial=0.0)) > rtol * scale:
            return False
    return True


def linear_models(vehicle, speeds, *, check_speed_dependence=True, **kwargs):
    """One :class:`LinearVehicle` per speed (m/s); one shared model when the ends agree.

    ``check_speed_dependence=False`` skips the check and shares the first speed's model
    (for many evaluations of a vehicle family already checked, e.g. a Sobol' study).
    """
    speeds = [float(s) for s in speeds]
    if not speeds:
        raise InputError("--speeds-mph: expected at least one speed")
    first = linear_vehicle(vehicle, speed=speeds[0], **kwargs)
    if len(speeds) == 1 or not check_speed_dependence:
        return [first] * len(speeds)
    last = linear_vehicle(vehicle, speed=speeds[-1], **kwargs)
    if _same(first, last):
        return [first] * len(speeds)
    return [first] + [linear_vehicle(vehicle, speed=s, **kwargs) for s in speeds[1:-1]] + [last]


# ------------------------------------------------------------------ excitation phasors
def rim_weight_phasor(*, mass_kg, omega, rim_radius, angle_rad=0.0):
    """[Fx, Fz] complex phasor (N) of a wheel weight at the rim: m R_H Omega^2 e^{ja} [j, -1]."""
    amp = mass_kg * rim_radius * omega * omega
    e = complex(math.cos(angle_rad), math.sin(angle_rad))
    return amp * e * np.array([1j, -1.0])


def hsu_phasor(hsu, *, speed, order=1):
    """[Fx, Fz] complex phasor (N) of the HSU harmonics of ``order`` at ``speed`` (m/s)."""
    from nibble_drake.systems.force_variation import scaled_amplitude

    f = np.zeros(2, dtype=complex)
    for h in hsu.harmonics:
        if h.order != order:
            continue
        axis = 0 if h.direction == "tangential" else 1
        amp = scaled_amplitude(h, speed=speed, reference_speed=hsu.reference_speed)
        f[axis] += amp * complex(math.cos(h.phase), -math.sin(h.phase))
    return f


# ------------------------------------------------------------------ sweep
@dc.dataclass
class SweepResponse:
    """Order-1 steering-wheel acceleration over a speed sweep (linear model).

    Attributes:
        speeds_mph, wheel_hz: the grid.
        sw_accel_dps2: order-1 amplitude, deg/s^2, per speed.
        phasor: complex sw acceleration phasor (rad/s^2) per speed.
        frf: (k, 2) complex H at the wheel frequency (rad/s^2 per N of Fx, Fz).
        shared_linearisation: True when one linearisation served every speed.
    """

    speeds_mph: np.ndarray
    wheel_hz: np.ndarray
    sw_accel_dps2: np.ndarray
    phasor: np.ndarray
    frf: np.ndarray
    shared_linearisation: bool

    def to_dict(self):
        return {"speeds_mph": self.speeds_mph.tolist(), "wheel_hz": self.wheel_hz.tolist(),
                "sw_accel_order1_dps2": self.sw_accel_dps2.tolist(),
                "shared_linearisation": self.shared_linearisation}


def frf_over_speeds(vehicle, speeds_mph, *, model="corner", tire="rigid_ring", side="left",
                    check_speed_dependence=True):
    """(omega rad/s per speed, H (k, 2), shared) of the linearised vehicle at the wheel order."""
    speeds_mph = np.atleast_1d(np.asarray(speeds_mph, dtype=float))
    v = units.mph_to_mps(speeds_mph)
    omega = v / vehicle.tire.rolling_radius
    lins = linear_models(vehicle, v, model=model, tire=tire, side=side,
                         check_speed_dependence=check_speed_dependence)
    shared = all(lv is lins[0] for lv in lins)
    if shared:
        H = lins[0].frf(omega)
    else:
        H = np.vstack([lv.frf([w]) for lv, w in zip(lins, omega, strict=True)])
    return omega, H, shared


def speed_sweep(vehicle, speeds_mph, *, imbalance_g=None, imbalance_angle_deg=0.0,
                hsu=None, model="corner", side="left", check_speed_dependence=True):
    """Order-1 SW acceleration (deg/s^2) of a rim weight or of HSU results over speeds.

    Exactly one of ``imbalance_g`` (wheel weight at R_H, rigid-ring tire) and ``hsu``
    (:class:`~nibble_drake.params.HsuResults`, force-source tire) is given.
    """
    if (imbalance_g is None) == (hsu is None):
        raise InputError("speed sweep: give exactly one of imbalance_g and hsu")
    tire = "rigid_ring" if hsu is None else "force_source"
    speeds_mph = np.atleast_1d(np.asarray(speeds_mph, dtype=float))
    omega, H, shared = frf_over_speeds(vehicle, speeds_mph, model=model, tire=tire, side=side,
                                       check_speed_dependence=check_speed_dependence)
    if hsu is None:
        F = np.array([rim_weight_phasor(mass_kg=units.g_to_kg(imbalance_g), omega=w,
                                        rim_radius=vehicle.tire.rim_radius,
                                        angle_rad=units.deg_to_rad(imbalance_angle_deg))
                      for w in omega])
    else:
        F = np.array([hsu_phasor(hsu, speed=units.mph_to_mps(s)) for s in speeds_mph])
    y = np.sum(H * F, axis=1)
    return SweepResponse(speeds_mph=speeds_mph, wheel_hz=omega / (2 * np.pi),
                         sw_accel_dps2=units.rad_to_deg(np.abs(y)), phasor=y, frf=H,
                         shared_linearisation=shared)
