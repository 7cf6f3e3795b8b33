"""Fast order-1 steering-wheel response over a speed sweep: a thin layer on linear.vehicle.

The design studies (tolerance, sensitivity, populations) need hundreds to thousands of
order-1 responses; a time-domain run costs ~20-30 s of wall time per simulated second.
This module evaluates the same quantity on the linearised vehicle of
:mod:`nibble_drake.analysis.linear.vehicle` (the one linearisation path of the project):

1. :func:`linear_models`: one :class:`~nibble_drake.analysis.linear.vehicle.VehicleLinearModel`
   per speed (uniform tires, curb, the friction contacts carrying their describing
   functions). The F-150's matrices do not depend on speed (the hub spin is prescribed,
   the tire has no speed-dependent terms): the ends of the sweep are compared (to 1e-10)
   and one linearisation serves every speed, otherwise each speed is linearised.
2. The excitation is the blocked hub force injected at ``hub_force_input_{side}``
   (the tire stays in the model with its dynamic stiffness against hub motion): a wheel
   weight m at the rim radius R_H is exactly ``m R_H Omega^2 e^{ja} [j, -1]``
   (:func:`rim_weight_phasor`, equal to ``linear.vehicle.blocked_hub_force``, tested);
   a first-harmonic tangential force of amplitude T1H is ``[T1H, 0]``; HSU results give
   their measured phasors (:func:`hsu_phasor`).
3. :func:`order1` at the wheel frequency ``Omega = v / R``:

   - ``method="periodic"`` (default): first-harmonic balance with the vehicle's friction
     (the Iwan bank's describing function at the amplitude the response produces,
     ``linear.vehicle.solve_friction_amplitudes``). Amplitude dependent: within ~1.2 % of
     the time domain with the iwan friction.
   - ``method="linear"``: the friction **stuck** (the linear springs of the
     small-amplitude state), response proportional to the excitation. With the fitted
     iwan element this underestimates the response near the limiting speed about
     twofold (docs/sensitivity.md).

Units: SI inside; deg/s^2 and mph at the edges (``sw_accel_dps2``, ``speeds_mph``).
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake import units
from nibble_drake.analysis.linear import vehicle as vl
from nibble_drake.errors import InputError, SimulationError
from nibble_drake.systems.tire import pressure as tire_pressure

MODELS = vl.MODELS
METHODS = ("periodic", "linear")
DEFAULT_MODEL = "axle"
DEFAULT_METHOD = "periodic"
OUTPUT = "sw_accel"
INPUTS = ("hub_fore_aft_force", "hub_vertical_force")

METHOD_DESCRIPTIONS = {
    "periodic": "first-harmonic balance (periodic steady state) with the friction's "
                "describing functions at the self-consistent amplitudes",
    "linear": "linearised vehicle with the friction stuck (linear in the excitation)",
}


def response_model(method, friction_model):
    """One line naming the response model (for JSON outputs)."""
    if method == "linear":
        return "linearised vehicle, friction stuck (linear), curb"
    return (f"harmonic balance on the linearised vehicle, {friction_model} friction "
            "(describing functions), curb")


def check_method(method):
    if method not in METHODS:
        raise InputError(f"--method: expected one of {', '.join(METHODS)}, got {method!r}")
    return method


# ------------------------------------------------------------------ linear models
def _same(a, b, rtol=1e-10):
    for x, y in zip((a.base.A, a.base.B, a.base.C, a.base.D),
                    (b.base.A, b.base.B, b.base.C, b.base.D), strict=True):
        scale = max(float(np.max(np.abs(x))) if x.size else 0.0, 1e-300)
        if x.shape != y.shape or float(np.max(np.abs(x - y), initial=0.0)) > rtol * scale:
            return False
    return True


def wheel_hz(vehicle, speed, side="left", condition="road"):
    """Wheel (order-1) frequency, Hz, of ``side`` at ``speed`` m/s: v / (2 pi R_e), R_e the
    effective rolling radius of that side's tire at its inflation pressure (the reference
    tire's in the shop, :func:`~nibble_drake.systems.tire.pressure.rolling_radius`)."""
    return float(speed) / (2 * math.pi * tire_pressure.rolling_radius(vehicle, side, condition))


def linearize(vehicle, *, speed, model=DEFAULT_MODEL, friction_model=None, condition=None):
    """The :class:`~nibble_drake.analysis.linear.vehicle.VehicleLinearModel` at ``speed`` m/s."""
    if model not in MODELS:
        raise InputError(f"--model: expected corner or axle, got {model!r}")
    return vl.linearize_vehicle(vehicle, model=model, speed=float(speed), condition=condition,
                                friction_model=friction_model)


def at_speed(vlm, vehicle, speed):
    """``vlm`` (speed independent) re-labelled for ``speed`` m/s (wheel and reference Hz).

    The copy drops ``vehicle_model`` (built at the other speed): excitations are given
    as hub-force phasors here, never re-derived from that model's tire."""
    f = wheel_hz(vehicle, speed, condition=vlm.condition)
    return dc.replace(vlm, speed=float(speed), wheel_hz=f, reference_frequency_hz=f,
                      vehicle_model=None)


def linear_models(vehicle, speeds_mph, *, model=DEFAULT_MODEL, friction_model=None,
                  condition=None, check_speed_dependence=True, shared=None):
    """One linear model per speed (mph); one linearisation when the ends of the sweep agree.

    ``check_speed_dependence=False`` shares the first speed's linearisation without the
    check (for perturbed vehicles of a family already checked); ``shared`` forces the
    decision (True: share, False: every speed). Returns ``(models, shared)``.
    """
    speeds = [units.mph_to_mps(float(s)) for s in np.atleast_1d(speeds_mph)]
    if not speeds:
        raise InputError("--speeds-mph: expected at least one speed")
    kw = {"model": model, "friction_model": friction_model, "condition": condition}
    first = linearize(vehicle, speed=speeds[0], **kw)
    if abs(first.wheel_hz - wheel_hz(vehicle, speeds[0], condition=first.condition)) \
            > 1e-9 * first.wheel_hz:
        raise SimulationError("wheel frequency of the linear model disagrees with v / R")
    if shared is None:
        if len(speeds) == 1 or not check_speed_dependence:
            shared = True
        else:
            shared = _same(first, linearize(vehicle, speed=speeds[-1], **kw))
    if shared:
        return [at_speed(first, vehicle, s) for s in speeds], True
    return [first] + [linearize(vehicle, speed=s, **kw) for s in speeds[1:]], False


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


def input_vector(vlm, forces):
    """Input phasor vector of ``vlm`` from ``{side: [Fx, Fz] complex N}`` blocked hub forces."""
    lin = vlm.base
    u = np.zeros(len(lin.input_names), dtype=complex)
    for side, f in forces.items():
        if side not in vlm.sides:
            raise InputError(f"side {side!r}: not in the {vlm.model} model ({vlm.sides})")
        for name, value in zip(INPUTS, f, strict=True):
            u[lin.input_index(name if side == "left" else f"{name}_{side}")] += value
    return u


def imbalance_input(vlm, vehicle, grams, *, angle_rad=0.0, side="left"):
    """Input vector of a wheel weight of ``grams`` at the rim of ``side`` (vlm's speed)."""
    om = vlm.speed / tire_pressure.rolling_radius(vehicle, side, vlm.condition)
    return input_vector(vlm, {side: rim_weight_phasor(mass_kg=units.g_to_kg(grams), omega=om,
                                                      rim_radius=vehicle.tire.rim_radius,
                                                      angle_rad=angle_rad)})


# ------------------------------------------------------------------ one response
@dc.dataclass
class Order1:
    """Order-1 response of the linear model to one excitation.

    Attributes:
        sw_accel: complex steering-wheel angular acceleration phasor, rad/s^2.
        outputs: complex output phasors (all of ``vlm.base.output_names``).
        amplitudes: friction contact -> displacement amplitude (rad or m) at the solution.
        model: the linear model with its contacts at those amplitudes.
        info: harmonic-balance info (iterations, residual, converged), {} for linear.
    """

    sw_accel: complex
    outputs: np.ndarray
    amplitudes: dict
    model: object
    info: dict

    def growth_rate(self):
        """Largest real part of the linear model's nonzero eigenvalues at the solution,
        1/s (:func:`~nibble_drake.analysis.linear.vehicle.nonzero_eigenvalues`).

        Positive: the steady state computed here is not the one a run settles to; the
        model oscillates by itself (e.g. shimmy of the toe mode with a lagging lateral
        tire force). The same test as the quasi-Floquet multipliers' unit circle."""
        lam = vl.nonzero_eigenvalues(self.model)
        return float(np.max(lam.real)) if lam.size else 0.0

    @property
    def sw_accel_dps2(self):
        return units.rad_to_deg(abs(self.sw_accel))


def respond(vlm, u, frequency_hz):
    """(state phasors x, output phasors y) of ``vlm`` (contacts at its amplitudes)."""
    return vl._respond(vlm, u, frequency_hz)


def order1(vlm, u, *, method=DEFAULT_METHOD, frequency_hz=None):
    """Order-1 response to the input phasor ``u`` at the wheel frequency of ``vlm``."""
    check_method(method)
    f = vlm.wheel_hz if frequency_hz is None else float(frequency_hz)
    info = {}
    if method == "periodic":
        model, info = vl.solve_friction_amplitudes(vlm, u, f)
        if not info["converged"]:
            raise SimulationError(f"harmonic balance did not converge at "
                                  f"{units.mps_to_mph(vlm.speed):.2f} mph (residual "
                                  f"{info['residual']:.2g})")
    else:
        model = vlm.with_amplitudes({n: 0.0 for n in vlm.contacts}, reference_frequency_hz=f)
    x, y = respond(model, u, f)
    amps = {n: float(abs(x[c.state_index])) for n, c in model.contacts.items()}
    return Order1(sw_accel=complex(y[model.base.output_index(OUTPUT)]), outputs=y,
                  amplitudes=amps, model=model,
                  info={k: v for k, v in info.items() if k != "amplitudes"})


# ------------------------------------------------------------------ sweep
@dc.dataclass
class SweepResponse:
    """Order-1 steering-wheel acceleration over a speed sweep.

    Attributes:
        speeds_mph, wheel_hz: the grid.
        sw_accel_dps2: order-1 amplitude, deg/s^2, per speed.
        phasor: complex sw acceleration phasor (rad/s^2) per speed.
        friction_amplitudes: per speed, contact -> amplitude (rad or m).
        shared_linearisation: True when one linearisation served every speed.
        method, friction_model: how it was computed.
    """

    speeds_mph: np.ndarray
    wheel_hz: np.ndarray
    sw_accel_dps2: np.ndarray
    phasor: np.ndarray
    friction_amplitudes: list
    shared_linearisation: bool
    method: str
    friction_model: str

    def to_dict(self):
        return {"speeds_mph": self.speeds_mph.tolist(), "wheel_hz": self.wheel_hz.tolist(),
                "sw_accel_order1_dps2": self.sw_accel_dps2.tolist(),
                "friction_amplitudes": self.friction_amplitudes,
                "shared_linearisation": self.shared_linearisation, "method": self.method,
                "friction": self.friction_model}


def excitation(vlm, vehicle, *, imbalance_g=None, imbalance_angle_deg=0.0, hsu=None,
               t1h_N=None, side="left"):
    """Input vector of exactly one of: a rim weight (g), HSU results, a tangential T1H (N)."""
    given = [x is not None for x in (imbalance_g, hsu, t1h_N)]
    if sum(given) != 1:
        raise InputError("speed sweep: give exactly one of imbalance_g, hsu and t1h_N")
    if imbalance_g is not None:
        return imbalance_input(vlm, vehicle, imbalance_g,
                               angle_rad=units.deg_to_rad(imbalance_angle_deg), side=side)
    if hsu is not None:
        return input_vector(vlm, {side: hsu_phasor(hsu, speed=vlm.speed)})
    return input_vector(vlm, {side: np.array([complex(t1h_N), 0.0])})


def speed_sweep(vehicle, speeds_mph, *, imbalance_g=None, imbalance_angle_deg=0.0, hsu=None,
                t1h_N=None, model=DEFAULT_MODEL, side="left", method=DEFAULT_METHOD,
                friction_model=None, models=None, check_speed_dependence=True):
    """Order-1 SW acceleration (deg/s^2) over ``speeds_mph`` for one excitation.

    Exactly one of ``imbalance_g`` (wheel weight at R_H on ``side``), ``hsu``
    (:class:`~nibble_drake.params.HsuResults`: measured blocked forces) and ``t1h_N`` (a
    first-harmonic tangential blocked force, N, R1H = 0). ``models``: the
    :func:`linear_models` result to reuse (``(list, shared)``).
    """
    check_method(method)
    speeds_mph = np.atleast_1d(np.asarray(speeds_mph, dtype=float))
    if models is None:
        models = linear_models(vehicle, speeds_mph, model=model, friction_model=friction_model,
                               check_speed_dependence=check_speed_dependence)
    lins, shared = models
    ys, amps = [], []
    for vlm in lins:
        u = excitation(vlm, vehicle, imbalance_g=imbalance_g,
                       imbalance_angle_deg=imbalance_angle_deg, hsu=hsu, t1h_N=t1h_N,
                       side=side)
        r = order1(vlm, u, method=method)
        ys.append(r.sw_accel)
        amps.append(r.amplitudes)
    y = np.array(ys)
    return SweepResponse(speeds_mph=speeds_mph, wheel_hz=np.array([m.wheel_hz for m in lins]),
                         sw_accel_dps2=units.rad_to_deg(np.abs(y)), phasor=y,
                         friction_amplitudes=amps, shared_linearisation=shared, method=method,
                         friction_model=lins[0].friction_model)
