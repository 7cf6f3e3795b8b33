"""Periodic steady state of a time-periodic Drake Diagram without simulating the transient.

**Shooting.** For a system with period T (e.g. one wheel revolution), the flow map over
one period ``P(x) = x(t0 + T; x(t0) = x)`` has the periodic orbit as a fixed point.
Newton's method solves ``P(x) - x = 0`` with the monodromy matrix ``M = dP/dx``:

- ``method="autodiff"``: one run of ``Simulator_[AutoDiffXd]`` on ``system.ToAutoDiffXd()``
  with the state seeded by ``InitializeAutoDiff`` gives ``P(x)`` and ``M`` together
  (derivatives of the integrator's own steps, so exact for the discrete flow);
- ``method="differences"``: forward (or central) differences of ``P``, one extra run
  per state, each state perturbed in proportion to its own scale (states of very
  different size are fine).

The step solves ``(M - I) dx = -(P(x) - x)`` in the least-squares sense (a cyclic
coordinate with multiplier 1 makes ``M - I`` singular), limited to a trust region and
followed by a backtracking line search on the scaled residual, so slowly decaying modes
(multipliers near 1, which make a plain simulation slow) are removed in one step rather
than waited out. Where Newton gives no descent (far from the orbit of a strongly
nonlinear system, or stalled at a local minimum of the residual) plain simulation is
taken instead (1, 2, 4, ... periods while no real progress is made), and a trial run
whose state runs away is abandoned by a simulator monitor.
The eigenvalues of ``M`` at the solution are the Floquet multipliers: the orbit is
asymptotically stable when all lie inside the unit circle.

**First harmonic.** :func:`orbit_harmonic` samples a named output over one period of
the converged orbit with the same integrator and takes its Fourier coefficient.

**Describing functions.** :func:`describing_function` gives the equivalent stiffness
and damping of a scalar (possibly hysteretic) force law under ``x = A sin(theta)``
from numerical Fourier coefficients; :func:`jenkins_describing_function` is the closed
form for a Jenkins element (spring k in series with a slider of slip force f).
"""

import dataclasses as dc
import math
import time

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, InitializeAutoDiff
from pydrake.systems.analysis import (
    ApplySimulatorConfig,
    Simulator,
    Simulator_,
    SimulatorConfig,
)
from pydrake.systems.framework import EventStatus

from nibble_drake.analysis.ports import eval_selected_output, select_port
from nibble_drake.errors import SimulationError


def default_simulator_config(period):
    """runge_kutta5, accuracy 1e-9, at least 16 steps per period.

    Shooting needs a tight, smooth flow map, which a 5th-order explicit scheme gives
    cheaply on non-stiff systems (on the forced Duffing test radau3 at the same
    accuracy was 25-30 times slower, and 60-100 times slower under AutoDiff). Pass
    ``SimulatorConfig(integration_scheme="radau3", ...)`` for stiff Diagrams.
    """
    return SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-9,
                           max_step_size=period / 16.0, use_error_control=True)


@dc.dataclass
class PeriodicOrbit:
    """A periodic orbit found by shooting.

    Attributes:
        x0: continuous state at ``t0`` on the orbit.
        t0: start time of the period, s.
        period: T, s.
        monodromy: dP/dx at x0 (n x n); an estimate when ``monodromy_exact`` is False.
        floquet_multipliers: eigenvalues of the monodromy, by decreasing modulus.
        converged: residual below tolerance.
        iterations: Newton iterations taken.
        residual_history: scaled max-norm residual ``max |P(x)-x| / scale`` per iterate.
        fallback_periods: periods of plain simulation taken where Newton gave no
            descent (1, 2, 4, ... for consecutive such iterations).
        simulations: one-period runs in double precision.
        autodiff_simulations: one-period runs in AutoDiffXd (monodromy included).
        method: "autodiff" or "differences".
        wall_time_s: time spent.
        state_scales: the scales the residual was measured in.
        simulator_config: the integrator settings used (reused by :func:`orbit_harmonic`).
    """

    x0: np.ndarray
    t0: float
    period: float
    monodromy: np.ndarray
    floquet_multipliers: np.ndarray
    converged: bool
    iterations: int
    residual_history: list
    fallback_periods: int
    monodromy_exact: bool
    simulations: int
    autodiff_simulations: int
    method: str
    wall_time_s: float
    state_scales: np.ndarray
    simulator_config: object = None

    @property
    def spectral_radius(self):
        """Largest Floquet multiplier modulus (< 1: asymptotically stable)."""
        return float(np.max(np.abs(self.floquet_multipliers))) if self.x0.size else 0.0

    @property
    def stable(self):
        return self.spectral_radius < 1.0

    def floquet_exponents(self):
        """``log(mu) / T``, 1/s (principal branch)."""
        return np.log(self.floquet_multipliers.astype(complex)) / self.period

    def to_dict(self):
        return {
            "converged": self.converged, "iterations": self.iterations,
            "residual_history": [float(r) for r in self.residual_history],
            "fallback_periods": self.fallback_periods,
            "monodromy_exact": self.monodromy_exact,
            "simulations": self.simulations,
            "autodiff_simulations": self.autodiff_simulations, "method": self.method,
            "period_s": self.period, "wall_time_s": self.wall_time_s,
            "spectral_radius": self.spectral_radius, "stable": self.stable,
            "floquet_multipliers": [{"real": float(m.real), "imag": float(m.imag),
                                     "abs": float(abs(m))}
                                    for m in self.floquet_multipliers],
        }


class _Flow:
    """One-period flow map of a system from a context's time, parameters and inputs."""

    def __init__(self, system, context, period, config, autodiff_system, blowup_factor):
        self.system, self.context, self.period = system, context, float(period)
        self.t0 = context.get_time()
        self.config = config
        self._ctx = context.Clone()
        self._sim = Simulator(system, self._ctx)
        ApplySimulatorConfig(config, self._sim)
        self._sim.set_monitor(self._monitor)
        self._ad = autodiff_system
        self._ad_sim = None
        self.runs = 0
        self.ad_runs = 0
        self.blowup_factor = float(blowup_factor)
        self.bound = None  # per-state bound on |x| during a run (None: no check)

    def _monitor(self, context):
        if self.bound is None:
            return EventStatus.Succeeded()
        x = context.get_continuous_state_vector().CopyToVector()
        if x.dtype == object:
            x = np.array([v.value() for v in x])
        if not np.all(np.isfinite(x)) or np.any(np.abs(x) > self.bound):
            return EventStatus.Failed(self.system, "state left the bound of a shooting run")
        return EventStatus.Succeeded()

    def set_bound(self, x, scales):
        self.bound = self.blowup_factor * (np.abs(x) + scales) if scales is not None else None

    def value(self, x):
        self._ctx.SetTimeStateAndParametersFrom(self.context)
        self._ctx.SetContinuousState(x)
        self._sim.Initialize()
        self._sim.AdvanceTo(self.t0 + self.period)
        self.runs += 1
        return self._ctx.get_continuous_state_vector().CopyToVector()

    def value_and_jacobian_autodiff(self, x):
        if self._ad_sim is None:
            if self._ad is None:
                self._ad = self.system.ToAutoDiffXd()
            self._ad_ctx = self._ad.CreateDefaultContext()
            self._ad_sim = Simulator_[AutoDiffXd](self._ad, self._ad_ctx)
            ApplySimulatorConfig(self.config, self._ad_sim)
            self._ad_sim.set_monitor(self._monitor)
        ctx = self._ad_ctx
        ctx.SetTimeStateAndParametersFrom(self.context)
        self._ad.FixInputPortsFrom(self.system, self.context, ctx)
        ctx.SetContinuousState(InitializeAutoDiff(np.asarray(x, dtype=float)).ravel())
        self._ad_sim.Initialize()
        self._ad_sim.AdvanceTo(self.t0 + self.period)
        self.ad_runs += 1
        xt = ctx.get_continuous_state_vector().CopyToVector()
        n = xt.size
        val = np.array([v.value() for v in xt])
        jac = np.zeros((n, n))
        for i, v in enumerate(xt):
            d = np.asarray(v.derivatives(), dtype=float)
            jac[i, : d.size] = d
        return val, jac

    def jacobian_differences(self, x, px, scales, rel_step, central):
        n = x.size
        jac = np.zeros((n, n))
        for j in range(n):
            h = rel_step * max(abs(x[j]), scales[j])
            xp = x.copy()
            xp[j] += h
            if central:
                xm = x.copy()
                xm[j] -= h
                jac[:, j] = (self.value(xp) - self.value(xm)) / (2 * h)
            else:
                jac[:, j] = (self.value(xp) - px) / h
        return jac


def periodic_steady_state(system, context, *, period, method="autodiff", x_guess=None,
                          simulator_config=None, tolerance=1e-7, max_iterations=25,
                          state_scales=None, fd_relative_step=1e-5, fd_central=False,
                          autodiff_system=None, settle_periods=0, update="newton",
                          max_step_growth=10.0, blowup_factor=1e3, initial_monodromy=None,
                          compute_floquet=True):
    """Find the periodic orbit of a T-periodic system by Newton shooting.

    Args:
        system: a System<double> whose dynamics are periodic in time with ``period``.
        context: its context: t0 = context time, parameters, fixed inputs, and the
            initial guess of the state (unless ``x_guess``). Only the continuous state
            is solved for; discrete and abstract state restart from the context's
            values every period.
        period: T, s.
        method: ``"autodiff"`` or ``"differences"`` for the monodromy matrix.
        simulator_config: integrator for the one-period runs
            (default :func:`default_simulator_config`).
        tolerance: on ``max_i |P(x)_i - x_i| / scale_i``.
        state_scales: typical size of each state (default: from the first period,
            ``max(|x|, |P(x)|)`` per state, floored at 1e-6 of the largest).
        fd_relative_step: difference step relative to ``max(|x_j|, scale_j)``.
        settle_periods: plain simulation periods before Newton (for a better guess on
            strongly nonlinear systems).
        update: ``"newton"`` (exact monodromy at every iterate) or ``"broyden"`` (exact
            monodromy at the first and last iterate only, rank-one updates between, the
            line-search runs in plain double precision): fewer AutoDiff or
            difference runs when the Jacobian is costly.
        max_step_growth: a Newton step changes no state by more than this times
            ``max(|x_i|, scale_i)`` (a trust region against wild first steps).
        blowup_factor: a trial run is abandoned (and the step halved) when a state
            exceeds this times ``|x_i| + scale_i`` of its start, so a diverging trial
            cannot stall the integrator.

        initial_monodromy: a monodromy estimate to start from (e.g. the previous
            point's in a sweep) instead of computing one at the guess; with
            ``update="broyden"`` and ``compute_floquet=False`` no AutoDiff or
            difference run is made at all (the cheapest continuation step).
        compute_floquet: compute the exact monodromy at the solution when the last
            Jacobian is only an estimate (Broyden); if False, ``monodromy`` and the
            multipliers are the estimate's (then ``monodromy_exact`` is False).

    Raises:
        SimulationError: the one-period run from the initial guess itself failed.

    Returns:
        :class:`PeriodicOrbit`.
    """
    if method not in ("autodiff", "differences"):
        raise ValueError(f"method must be 'autodiff' or 'differences', not '{method}'")
    if update not in ("newton", "broyden"):
        raise ValueError(f"update must be 'newton' or 'broyden', not '{update}'")
    if not period > 0:
        raise ValueError("period must be > 0")
    start = time.perf_counter()
    config = simulator_config or default_simulator_config(period)
    flow = _Flow(system, context, period, config, autodiff_system, blowup_factor)
    x = (np.asarray(x_guess, dtype=float).copy() if x_guess is not None
         else context.get_continuous_state_vector().CopyToVector())
    n = x.size
    for _ in range(int(settle_periods)):
        x = flow.value(x)

    def evaluate(xv, with_jacobian):
        if method == "autodiff" and with_jacobian:
            return flow.value_and_jacobian_autodiff(xv)
        return flow.value(xv), None

    have_jac = initial_monodromy is not None
    if have_jac:
        jac0 = np.asarray(initial_monodromy, dtype=float)
        if jac0.shape != (n, n):
            raise ValueError(f"initial_monodromy must be {n} x {n}")
    try:
        px, jac = evaluate(x, not have_jac)
    except RuntimeError as exc:
        raise SimulationError(f"shooting: the first period from the initial guess failed: "
                              f"{exc}") from exc
    if state_scales is None:
        s = np.maximum(np.abs(x), np.abs(px))
        scales = np.maximum(s, 1e-6 * (s.max() if s.size and s.max() > 0 else 1.0))
    else:
        scales = np.asarray(state_scales, dtype=float)
        if scales.shape != x.shape or np.any(scales <= 0):
            raise ValueError(f"state_scales must be {n} positive values")
    jac_is_exact = True
    if have_jac:
        jac, jac_is_exact = jac0, False
    elif jac is None:
        jac = flow.jacobian_differences(x, px, scales, fd_relative_step, fd_central)

    def norm(r):
        return float(np.max(np.abs(r) / scales)) if r.size else 0.0

    def exact_jacobian(xv, pxv, jac_known):
        if jac_known is not None:
            return jac_known
        if method == "autodiff":
            return flow.value_and_jacobian_autodiff(xv)[1]
        return flow.jacobian_differences(xv, pxv, scales, fd_relative_step, fd_central)

    # G: Jacobian of the residual P(x) - x in scaled coordinates, S^-1 (M - I) S.
    def scaled_residual_jacobian(monodromy):
        return (monodromy - np.eye(n)) / scales[:, None] * scales[None, :]

    G = scaled_residual_jacobian(jac)
    history = []
    converged = False
    iterations = 0
    simulation_steps = 0
    fallback_streak = 0
    fallback_level = math.inf
    while True:
        r = px - x
        history.append(norm(r))
        if history[-1] <= tolerance:
            converged = True
            break
        if iterations >= max_iterations:
            break
        iterations += 1
        dx = np.linalg.lstsq(G, -r / scales, rcond=None)[0] * scales
        growth = float(np.max(np.abs(dx) / np.maximum(np.abs(x), scales)))
        if growth > max_step_growth:
            dx *= max_step_growth / growth
        merit = float(np.linalg.norm(r / scales))
        alpha = 1.0
        while True:
            x_try = x + alpha * dx
            flow.set_bound(x_try, scales)
            try:
                px_try, jac_try = evaluate(x_try, update == "newton")
                m_try = float(np.linalg.norm((px_try - x_try) / scales))
            except RuntimeError:  # the trial diverged (monitor) or the integrator failed
                px_try, jac_try, m_try = None, None, math.inf
            if m_try < (1.0 - 1e-4 * alpha) * merit:
                break
            alpha *= 0.5
            if alpha < 1 / 8:
                # Newton gives no descent here (far from the orbit of a strongly
                # nonlinear system): take one period of plain simulation instead,
                # x <- P(x), which contracts towards a stable orbit.
                # Failures without real progress in between (Newton stalled near a
                # local minimum of the residual) double the periods simulated.
                x_try, px_try, jac_try = px, None, None
                flow.set_bound(None, None)
                try:
                    for _ in range(2 ** fallback_streak - 1):
                        x_try = flow.value(x_try)
                    px_try, jac_try = evaluate(x_try, update == "newton")
                except RuntimeError:
                    px_try = None
                simulation_steps += 2 ** fallback_streak
                fallback_streak += 1
                fallback_level = history[-1]
                break
        flow.set_bound(None, None)
        if px_try is not None and norm(px_try - x_try) < 0.5 * fallback_level:
            fallback_streak = 0  # real progress since the last fallback
        if px_try is None:
            break  # no usable step: report as not converged
        if update == "newton":
            jac = exact_jacobian(x_try, px_try, jac_try)
            G = scaled_residual_jacobian(jac)
            jac_is_exact = True
        else:  # Broyden's rank-one update of G from the accepted step
            step = (x_try - x) / scales
            dr = ((px_try - x_try) - r) / scales
            G = G + np.outer(dr - G @ step, step) / max(float(step @ step), 1e-300)
            jac_is_exact = False
        x, px = x_try, px_try
        if state_scales is None:  # scales follow the orbit's size as it is found
            new_scales = np.maximum(scales, np.abs(x))
            G = G * scales[:, None] / new_scales[:, None] / scales[None, :] * new_scales[None, :]
            scales = new_scales
    if not jac_is_exact:
        if compute_floquet:  # Floquet multipliers from the exact monodromy at the orbit
            jac = exact_jacobian(x, px, None)
            jac_is_exact = True
        else:  # the Broyden estimate, back in unscaled coordinates
            jac = G * scales[:, None] / scales[None, :] + np.eye(n)
    mults = np.linalg.eigvals(jac) if n else np.zeros(0, dtype=complex)
    mults = mults[np.argsort(-np.abs(mults))]
    return PeriodicOrbit(x0=x, t0=flow.t0, period=float(period), monodromy=jac,
                         floquet_multipliers=mults, converged=converged,
                         iterations=iterations, residual_history=history,
                         fallback_periods=simulation_steps, monodromy_exact=jac_is_exact,
                         simulations=flow.runs, autodiff_simulations=flow.ad_runs,
                         method=method,
                         wall_time_s=time.perf_counter() - start, state_scales=scales,
                         simulator_config=config)


# --------------------------------------------------------------------------- harmonics
@dc.dataclass
class Harmonic:
    """One harmonic of a periodic signal: ``y(t) ~ mean + amplitude cos(k w (t - t0) + phase)``.

    Attributes:
        amplitude: in the output's units.
        phase_deg: degrees, relative to ``t0``.
        mean: the average over the period.
        order: k.
        times, values: the samples used (over exactly one period).
    """

    amplitude: float
    phase_deg: float
    mean: float
    order: int
    times: np.ndarray
    values: np.ndarray

    def to_dict(self):
        return {"amplitude": self.amplitude, "phase_deg": self.phase_deg,
                "mean": self.mean, "order": self.order}


def orbit_harmonic(system, context, orbit, output, *, order=1, n_samples=128,
                   simulator_config=None):
    """First (or ``order``-th) harmonic of a named scalar output over a periodic orbit.

    The orbit is re-simulated for one period from ``orbit.x0`` at ``orbit.t0`` with the
    integrator settings the orbit was found with (unless ``simulator_config`` is given),
    sampling the output at ``n_samples`` equally spaced times.

    Args:
        system, context: as given to :func:`periodic_steady_state`.
        orbit: the :class:`PeriodicOrbit`.
        output: output name with component, e.g. ``"sw_accel"`` or ``"state[0]"``.
    """
    sel = select_port(system, output, kind="output")
    if len(sel.components) != 1:
        raise ValueError(f"output '{output}' has {len(sel.components)} components; "
                         "select one with [i]")
    ctx = context.Clone()
    ctx.SetTime(orbit.t0)
    ctx.SetContinuousState(orbit.x0)
    sim = Simulator(system, ctx)
    config = simulator_config or orbit.simulator_config or default_simulator_config(
        orbit.period)
    ApplySimulatorConfig(config, sim)
    sim.Initialize()
    times = orbit.t0 + orbit.period * np.arange(n_samples) / n_samples
    values = np.empty(n_samples)
    for k, t in enumerate(times):
        sim.AdvanceTo(t)
        values[k] = float(eval_selected_output(system, ctx, sel)[0])
    return _fourier(times, values, orbit.t0, order)


def _fourier(times, values, t0, order):
    n = values.size
    theta = 2.0 * np.pi * order * np.arange(n) / n
    c = 2.0 / n * np.sum(values * np.exp(-1j * theta))
    return Harmonic(amplitude=float(abs(c)), phase_deg=float(np.degrees(np.angle(c))),
                    mean=float(values.mean()), order=int(order), times=times,
                    values=values)


def harmonic_fit(times, values, *, frequency_hz, order=1):
    """Least-squares fit of ``mean + a cos(k w t) + b sin(k w t)`` to samples.

    Use it on an integer number of periods of a settled tail. Returns
    ``(amplitude, phase_deg, mean)`` with ``y ~ mean + amplitude cos(k w t + phase)``.
    """
    t = np.asarray(times, dtype=float)
    y = np.asarray(values, dtype=float)
    w = 2.0 * np.pi * frequency_hz * order
    basis = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    mean, a, b = np.linalg.lstsq(basis, y, rcond=None)[0]
    c = complex(a, -b)
    return float(abs(c)), float(np.degrees(np.angle(c))), float(mean)


# --------------------------------------------------------------------------- describing fns
@dc.dataclass
class DescribingFunction:
    """Equivalent linear element of a force law under ``x = A sin(theta)``.

    ``F(theta) ~ k_eq A sin(theta) + d cos(theta)`` (first harmonic).

    Attributes:
        amplitude: A (m or rad).
        stiffness: k_eq, N/m (or N m/rad).
        quadrature_force: d, N (positive for a dissipative element).
        dissipation_per_cycle: ``pi A d``, J.
    """

    amplitude: float
    stiffness: float
    quadrature_force: float

    @property
    def dissipation_per_cycle(self):
        return math.pi * self.amplitude * self.quadrature_force

    def damping(self, omega):
        """Equivalent viscous damping ``c_eq = d / (omega A)`` at ``omega`` rad/s."""
        return self.quadrature_force / (omega * self.amplitude)


def describing_function(force_law, amplitude, *, n_samples=4096, warmup_cycles=1):
    """Describing function of a scalar force law from numerical Fourier coefficients.

    Args:
        force_law: callable mapping displacement samples ``x`` (a 1-D array starting at
            0 and rising, ``x = A sin(theta)`` over whole cycles) to the force samples;
            a hysteretic law processes them in order from its virgin state.
        amplitude: A > 0.
        n_samples: samples per cycle.
        warmup_cycles: cycles discarded before the analysed one (settles the loop).

    Returns:
        :class:`DescribingFunction`.
    """
    if not amplitude > 0:
        raise ValueError("amplitude must be > 0")
    cycles = int(warmup_cycles) + 1
    theta = 2.0 * np.pi * np.arange(cycles * n_samples + 1) / n_samples
    force = np.asarray(force_law(amplitude * np.sin(theta)), dtype=float)
    if force.shape != theta.shape:
        raise ValueError("force_law must return one force per displacement sample")
    th, f = theta[-n_samples - 1:-1], force[-n_samples - 1:-1]
    a1 = 2.0 / n_samples * np.sum(f * np.sin(th))
    b1 = 2.0 / n_samples * np.sum(f * np.cos(th))
    return DescribingFunction(amplitude=float(amplitude), stiffness=float(a1 / amplitude),
                              quadrature_force=float(b1))


def jenkins_force_law(stiffness, slip_force):
    """Force law of a Jenkins element (exact stop operator), for :func:`describing_function`.

    The spring force follows ``k dx`` and is clipped to ``[-f, f]`` (slider slips).
    """

    def law(x):
        x = np.asarray(x, dtype=float)
        out = np.empty_like(x)
        f_prev, x_prev = 0.0, 0.0
        for i, xi in enumerate(x):
            f_prev = min(max(f_prev + stiffness * (xi - x_prev), -slip_force), slip_force)
            x_prev = xi
            out[i] = f_prev
        return out

    return law


def jenkins_describing_function(amplitude, stiffness, slip_force):
    """Closed-form describing function of a Jenkins element (docs/analysis.md).

    With ``delta = f/k``: for ``A <= delta`` the element is stuck (``k_eq = k``, ``d = 0``);
    otherwise ``k_eq = (k/pi)(theta - sin(2 theta)/2)`` with ``cos(theta) = 1 - 2 delta/A``
    and ``d = 4 f (A - delta) / (pi A)``.
    """
    delta = slip_force / stiffness
    if amplitude <= delta:
        return DescribingFunction(float(amplitude), float(stiffness), 0.0)
    th = math.acos(1.0 - 2.0 * delta / amplitude)
    k_eq = stiffness / math.pi * (th - 0.5 * math.sin(2.0 * th))
    d = 4.0 * slip_force * (amplitude - delta) / (math.pi * amplitude)
    return DescribingFunction(float(amplitude), float(k_eq), float(d))


def dahl_force_law(stiffness, coulomb_force):
    """Force law of a Dahl element (exponent 1), exact per monotonic sample step.

    ``dF/dx = sigma (1 - sgn(dx) F / Fc)``: along a step of sign s the force relaxes
    exponentially towards ``s Fc`` with length ``Fc / sigma``.
    """
    sigma, fc = float(stiffness), float(coulomb_force)

    def law(x):
        x = np.asarray(x, dtype=float)
        out = np.empty_like(x)
        f_prev, x_prev = 0.0, 0.0
        for i, xi in enumerate(x):
            dx = xi - x_prev
            target = math.copysign(fc, dx) if dx != 0 else f_prev
            f_prev = target + (f_prev - target) * math.exp(-sigma * abs(dx) / fc)
            x_prev = xi
            out[i] = f_prev
        return out

    return law


def dahl_describing_function(amplitude, stiffness, coulomb_force):
    """Closed-form describing function of a Dahl element (docs/analysis.md).

    With ``s = sigma A / Fc``: ``k_eq = 2 sigma I1(s) / (s cosh s)`` and
    ``d = (4 Fc / pi)(1 - tanh(s) / s)``.
    """
    from scipy.special import i1

    s = stiffness * amplitude / coulomb_force
    k_eq = 2.0 * stiffness * float(i1(s)) / (s * math.cosh(s))
    d = 4.0 * coulomb_force / math.pi * (1.0 - math.tanh(s) / s)
    return DescribingFunction(float(amplitude), float(k_eq), float(d))


def cubic_spring_describing_function(amplitude, cubic_stiffness):
    """Describing function of ``F = k3 x^3``: ``k_eq = 3 k3 A^2 / 4``, no quadrature."""
    return DescribingFunction(float(amplitude), 0.75 * cubic_stiffness * amplitude ** 2, 0.0)


# --------------------------------------------------------------------------- harmonic balance
@dc.dataclass
class HarmonicBalanceSolution:
    """One single-harmonic solution with one describing-function element.

    Attributes:
        element_amplitude: A, amplitude of the element's displacement (m or rad).
        element: the element's :class:`DescribingFunction` at A.
        response: complex amplitude of the response output (``y ~ Re(Y e^{jwt})``).
        element_displacement: complex amplitude X of the element displacement.
        stable_branch: True where ``A - |X(A)|`` crosses zero upwards (the usual
            stable branch of a softening/hardening response; a heuristic, not a proof).
    """

    element_amplitude: float
    element: DescribingFunction
    response: complex
    element_displacement: complex
    stable_branch: bool

    @property
    def response_amplitude(self):
        return abs(self.response)


def harmonic_balance(lin, *, excitation_input, element_input, element_output,
                     response_output, frequency_hz, excitation_amplitude,
                     element_describing_function, amplitude_range=(1e-9, 1.0), n_grid=400):
    """First-harmonic balance of a linear model closed by one nonlinear element.

    ``lin`` is the linear part with the element removed. The element sees the
    displacement ``x`` at ``element_output`` and pushes back on the structure through
    ``element_input`` with ``-F_element``; under ``x = A sin`` its first harmonic is
    ``F_element = (k_eq(A) + j d(A)/A) X``. With ``H_..`` the FRFs of ``lin`` at
    ``w = 2 pi frequency_hz`` and P the excitation amplitude:

        X = H_xp P / (1 + H_xe (k_eq + j d/A)),    Y = H_yp P - H_ye (k_eq + j d/A) X

    and the solutions are the roots of ``A = |X(A)|``, bracketed on a logarithmic grid
    over ``amplitude_range`` and refined by Brent's method. Several roots (a multivalued
    response, e.g. a Duffing jump region) are all returned.

    Args:
        lin: :class:`~nibble_drake.analysis.linear.LinearModel`.
        excitation_input, element_input: input names of the excitation and of the force
            the element applies (same sign convention as the excitation).
        element_output, response_output: output names.
        element_describing_function: callable A -> :class:`DescribingFunction`.

    Returns:
        list of :class:`HarmonicBalanceSolution`, by increasing amplitude.
    """
    from scipy.optimize import brentq

    from nibble_drake.analysis.linear import frf_matrix

    ip, ie = lin.input_index(excitation_input), lin.input_index(element_input)
    ox, oy = lin.output_index(element_output), lin.output_index(response_output)
    H = frf_matrix(lin.A, lin.B[:, [ip, ie]], lin.C[[ox, oy], :],
                   lin.D[np.ix_([ox, oy], [ip, ie])], [frequency_hz])[0]
    (h_xp, h_xe), (h_yp, h_ye) = H
    p = float(excitation_amplitude)

    def x_of(a):
        df = element_describing_function(a)
        z = df.stiffness + 1j * df.quadrature_force / a
        return h_xp * p / (1.0 + h_xe * z), z, df

    def g(a):
        return a - abs(x_of(a)[0])

    lo, hi = amplitude_range
    grid = np.geomspace(lo, hi, n_grid)
    vals = np.array([g(a) for a in grid])
    out = []
    for k in range(n_grid - 1):
        if vals[k] == 0.0 or vals[k] * vals[k + 1] < 0:
            a = grid[k] if vals[k] == 0.0 else brentq(
                g, grid[k], grid[k + 1], xtol=1e-14 * grid[k + 1], rtol=1e-12)
            x, z, df = x_of(a)
            out.append(HarmonicBalanceSolution(
                element_amplitude=float(a), element=df,
                response=complex(h_yp * p - h_ye * z * x), element_displacement=complex(x),
                stable_branch=bool(vals[k + 1] > vals[k])))
    return out
