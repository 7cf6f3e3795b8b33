"""Periodic steady state of a time-periodic Drake Diagram by shooting, without the transient.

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
