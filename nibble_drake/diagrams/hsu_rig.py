"""High Speed Uniformity (HSU) machine: the tire on a fixed spindle against a drum.

The drum surface is the road (the contact patch and its no-slip condition are
on the drum; its curvature is neglected), the spindle holds the hub at its
nominal position (``hub_state`` = 0) and what the spindle's load cells measure
is ``hub_force``. T1H/R1H (T2H/R2H) are the first (second) wheel-order
amplitudes of the tangential (Fx) and radial (Fz) hub force.
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from nibble_drake.errors import SimulationError
from nibble_drake.systems.tire import (
    SOURCES,
    NonuniformTire,
    ring_parameters,
    set_periodic_initial_state,
)

AUTO_EXPLICIT_ABOVE_HZ = 8.0
"""Default integrator: runge_kutta3 above this wheel frequency, radau3 below.

Measured (2-core VM, accuracy 1e-5, 1 mm run-out): at 75 mph RK3 1.7 s and
radau3 6.2 s; at 20 mph RK3 7.7 s and radau3 2.6 s (the 10^4 N m s/rad
torsional damper on the hub makes the explicit step ~50 us; the implicit
scheme pays its finite-difference Jacobian instead, which wins when the
wheel period is long)."""

EXPORTED = ("hub_force", "hub_spin_torque", "ring_state", "contact_force",
            "hub_force_rim_mass", "energy", "sidewall")


def build_hsu_rig(*, tire, nonuniformity, speed, static_load, model="integration",
                  time_variant=True, hub_spin="free", split_contributions=False,
                  log_period=None, logged=None):
    """The HSU rig Diagram: a fixed hub (``ConstantVectorSource`` of zeros) and the tire.

    Args:
        tire: :class:`~nibble_drake.params.TireParams`.
        nonuniformity: :class:`~nibble_drake.params.Nonuniformity`.
        speed: drum surface speed, m/s.
        static_load: radial test load on the drum, N.
        model, time_variant, hub_spin, split_contributions: see
            :class:`~nibble_drake.systems.tire.NonuniformTire_`.
        log_period: if given, the outputs named in ``logged`` (default: all) are
            logged at this period (s); the loggers are in ``diagram.loggers``
            (dict by port name).

    Returns:
        The built Diagram; its outputs are the tire's, exported under the same names.
    """
    builder = DiagramBuilder()
    tire_sys = builder.AddNamedSystem("tire", NonuniformTire(
        tire=tire, nonuniformity=nonuniformity, speed=speed, condition="road",
        hub_spin=hub_spin, static_load=static_load, model=model,
        time_variant=time_variant, split_contributions=split_contributions))
    hub = builder.AddNamedSystem("spindle", ConstantVectorSource(np.zeros(4)))
    builder.Connect(hub.get_output_port(), tire_sys.GetInputPort("hub_state"))
    names = list(EXPORTED)
    if split_contributions:
        names += [f"hub_force_{s}" for s in SOURCES]
    loggers = {}
    for name in names:
        port = tire_sys.GetOutputPort(name)
        builder.ExportOutput(port, name)
        if log_period is not None and (logged is None or name in logged):
            loggers[name] = LogVectorOutput(port, builder, log_period)
    diagram = builder.Build()
    diagram.set_name("hsu_rig")
    diagram.loggers = loggers
    return diagram


def fit_harmonics(t, y, omega, orders=(1, 2)):
    """Least-squares mean and harmonics of y(t) at multiples of omega.

    ``y = mean + sum_h A_h cos(h omega t - phase_h)``; call it on samples that
    span an integer number of periods (then the fit is the Fourier series).

    Returns:
        (mean, {h: (amplitude, phase_rad)}).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    cols = [np.ones_like(t)]
    for h in orders:
        cols += [np.cos(h * omega * t), np.sin(h * omega * t)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), y, rcond=None)
    out = {}
    for i, h in enumerate(orders):
        a, b = coef[1 + 2 * i], coef[2 + 2 * i]
        out[h] = (float(math.hypot(a, b)), float(math.atan2(b, a)))
    return float(coef[0]), out


def settle_time(tire, model="integration"):
    """Time (s) after which the free response has decayed below ~3e-4 of its start.

    Eight times the longest Maxwell relaxation time c_i/k_i, at least 0.5 s.
    """
    rp = ring_parameters(tire, model)
    taus = [c / k for k, c in ((rp.kx1, rp.cx1), (rp.kx2, rp.cx2), (rp.kz1, rp.cz1),
                               (rp.kz2, rp.cz2), (rp.kt1, rp.ct1), (rp.kt2, rp.ct2)) if k > 0]
    return max([0.5] + [8.0 * tau for tau in taus])


@dc.dataclass
class HsuResult:
    """Steady-state hub-force harmonics on the HSU rig (N, rad), at one speed."""

    speed: float  # m/s
    omega: float  # rad/s, wheel spin rate
    t1h: float  # N, first-order tangential (Fx) amplitude
    r1h: float  # N, first-order radial (Fz) amplitude
    t2h: float  # N
    r2h: float  # N
    t1h_phase: float  # rad, Fx = T1H cos(Omega t - phase)
    r1h_phase: float  # rad
    t2h_phase: float  # rad
    r2h_phase: float  # rad
    mean_fx: float  # N
    mean_fz: float  # N (the static load)
    contributions: dict = dc.field(default_factory=dict)  # source -> (T1H, R1H)


def simulate_hsu(*, tire, nonuniformity, speed, static_load, model="integration",
                 time_variant=True, hub_spin="free", split_contributions=False,
                 settle=None, periods=None, accuracy=1e-5,
                 integration_scheme=None,
                 samples_per_period=64, periodic_start=True):
    """Run the HSU rig to steady state and fit the hub-force harmonics.

    ``integration_scheme`` None picks by wheel frequency
    (:data:`AUTO_EXPLICIT_ABOVE_HZ`). Starts from the periodic state of the time-invariant twin
    (``periodic_start``, see :func:`~nibble_drake.systems.tire.set_periodic_initial_state`)
    or from rest, simulates ``settle`` seconds (default: 0.3 s from the
    periodic start, :func:`settle_time` from rest), then an integer number of
    wheel periods (default: at least 4 and at least 0.25 s) whose samples are
    fitted for orders 1 and 2.

    Returns:
        :class:`HsuResult`.
    """
    rp = ring_parameters(tire, model)
    omega = speed / rp.radius
    if not omega > 0:
        raise SimulationError("HSU rig: speed must be > 0 to define wheel orders")
    period = 2 * math.pi / omega
    if integration_scheme is None:
        integration_scheme = "radau3" if period > 1.0 / AUTO_EXPLICIT_ABOVE_HZ \
            else "runge_kutta3"
    if periods is None:
        periods = max(4, int(math.ceil(0.25 / period)))
    if settle is None:
        settle = 0.3 if periodic_start else settle_time(tire, model)
    settle = period * math.ceil(settle / period)
    dt = period / samples_per_period
    names = ["rim_mass"] + (list(SOURCES) if split_contributions else [])
    diagram = build_hsu_rig(tire=tire, nonuniformity=nonuniformity, speed=speed,
                            static_load=static_load, model=model, time_variant=time_variant,
                            hub_spin=hub_spin, split_contributions=split_contributions,
                            log_period=dt,
                            logged=["hub_force"] + [f"hub_force_{n}" for n in names])
    simulator = Simulator(diagram)
    if periodic_start:
        set_periodic_initial_state(diagram.GetSubsystemByName("tire"),
                                   simulator.get_mutable_context())
    ApplySimulatorConfig(SimulatorConfig(integration_scheme=integration_scheme,
                                         accuracy=accuracy, max_step_size=period / 8,
                                         use_error_control=True), simulator)
    simulator.Initialize()
    t_end = settle + periods * period
    try:
        simulator.AdvanceTo(t_end)
    except RuntimeError as e:
        raise SimulationError(f"HSU rig at {speed:.3f} m/s: {str(e).splitlines()[0]}") from None
    context = simulator.get_context()

    def tail(name):
        log = diagram.loggers[name].FindLog(context)
        t, y = log.sample_times(), log.data()
        keep = t >= settle - 1e-9
        n = periods * samples_per_period
        t, y = t[keep][:n], y[:, keep][:, :n]
        return t, y

    t, f = tail("hub_force")
    if not np.all(np.isfinite(f)):
        raise SimulationError(f"HSU rig at {speed:.3f} m/s: non-finite hub force")
    mx, hx = fit_harmonics(t, f[0], omega)
    mz, hz = fit_harmonics(t, f[1], omega)
    contributions = {}
    for name in names:
        tc, fc = tail(f"hub_force_{name}")
        _, cx = fit_harmonics(tc, fc[0], omega)
        _, cz = fit_harmonics(tc, fc[1], omega)
        contributions[name] = (cx[1][0], cz[1][0])
    return HsuResult(speed=speed, omega=omega, t1h=hx[1][0], r1h=hz[1][0], t2h=hx[2][0],
                     r2h=hz[2][0], t1h_phase=hx[1][1], r1h_phase=hz[1][1],
                     t2h_phase=hx[2][1], r2h_phase=hz[2][1], mean_fx=mx, mean_fz=mz,
                     contributions=contributions)
