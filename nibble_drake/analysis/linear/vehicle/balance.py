"""Order-1 response of the vehicle's linear model, and its first-harmonic balance.

**Order-1 response** (:func:`order1_response`). The nonuniformity enters as its blocked
hub force (:mod:`~nibble_drake.analysis.linear.vehicle.excitation`). ``method="linear"``
uses the friction stuck or at given amplitudes; ``method="periodic"`` is first-harmonic
balance: the friction amplitudes are iterated until each contact's describing function is
evaluated at the amplitude the response produces (:func:`solve_friction_amplitudes`).
The quasi-Floquet multipliers of the describing-function model tell whether that orbit is
stable.

Units: SI inside; phasors ``y(t) = Re(Y e^{j Omega t})``, t = 0 the wheel-angle origin.
"""

import math
import time

import numpy as np

from nibble_drake import units
from nibble_drake.analysis.linear.vehicle.excitation import excitation_vector
from nibble_drake.analysis.linear.vehicle.friction import FRICTION_MODELS, ThesisMeshStiffness
from nibble_drake.analysis.linear.vehicle.linearize import linearize_vehicle
from nibble_drake.analysis.linear.vehicle.model import _side_name
from nibble_drake.errors import InputError, SimulationError


# ------------------------------------------------------------- harmonic balance
def _respond(vlm, u, frequency_hz):
    A, B, C, D = vlm.matrices(frequency_hz)
    n = A.shape[0]
    if not frequency_hz > 0:  # standing still: no wheel order (A has zero eigenvalues)
        return np.zeros(n, dtype=complex), np.zeros(C.shape[0], dtype=complex)
    x = np.linalg.solve(2j * math.pi * frequency_hz * np.eye(n) - A, B @ u)
    return x, C @ x + D @ u


def _amplitudes_of(vlm, x, y, names):
    """The amplitude each named contact's describing function takes, from the response."""
    out = []
    for n in names:
        c = vlm.contacts[n]
        if c.amplitude_output is not None:
            out.append(abs(y[vlm.base.output_index(c.amplitude_output)]))
        else:
            out.append(abs(x[c.state_index]))
    return np.array(out)


def solve_friction_amplitudes(vlm, u, frequency_hz, *, tol=1e-8, max_iter=200, initial=None):
    """Self-consistent first-harmonic friction amplitudes (harmonic balance).

    Solves ``a_c = |X_z,c(a)|`` for every contact c, X the state phasor of the linear
    model whose contacts carry their describing functions at ``a``, by Newton on
    ``log a`` (finite-difference Jacobian) from the stuck response, falling back to a
    damped fixed-point iteration.

    A contact whose describing function takes the amplitude of an output (the thesis's
    rack-pinion spring ``k_mesh2(F_TR)``, ``amplitude_output="rack_force"``) is solved by
    :func:`_solve_force_driven`: ``F = |Y_rack_force(F)|``, the other contacts made
    self-consistent at each F.

    ``initial`` (contact name -> amplitude > 0): the Newton start instead of the stuck
    response (a warm start, e.g. a nearby solution; deflection contacts only).

    Returns:
        (model at the solution, info dict with ``amplitudes``, ``iterations``,
        ``residual``, ``converged``; for a force-driven contact also ``roots``).
    """
    forced = [n for n, c in vlm.contacts.items() if c.amplitude_output is not None]
    if forced:
        return _solve_force_driven(vlm, u, frequency_hz, forced, tol=tol, max_iter=max_iter)
    return _solve_deflections(vlm, u, frequency_hz, list(vlm.contacts), tol=tol,
                              max_iter=max_iter, initial=initial)


def _solve_deflections(vlm, u, frequency_hz, names, *, tol=1e-8, max_iter=200, initial=None):
    """Newton on ``log a`` for the contacts ``names`` (deflection amplitudes); the other
    contacts stay at ``vlm``'s amplitudes."""
    if not names:
        model = vlm.with_amplitudes({}, reference_frequency_hz=frequency_hz)
        return model, {"amplitudes": {}, "iterations": 0, "residual": 0.0, "converged": True}

    def amps_of(model):
        x, y = _respond(model, u, frequency_hz)
        return _amplitudes_of(model, x, y, names)

    def g(la):
        model = vlm.with_amplitudes(dict(zip(names, np.exp(la), strict=True)),
                                    reference_frequency_hz=frequency_hz)
        return np.log(np.maximum(amps_of(model), 1e-300)) - la

    if initial is not None and all(initial.get(n, 0.0) > 0 for n in names):
        a0 = np.array([initial[n] for n in names], dtype=float)
    else:
        a0 = amps_of(vlm.with_amplitudes({n: 0.0 for n in names},
                                         reference_frequency_hz=frequency_hz))
    if not np.all(a0 > 0):
        return vlm.with_amplitudes({n: 0.0 for n in names},
                                   reference_frequency_hz=frequency_hz), {
            "amplitudes": dict.fromkeys(names, 0.0), "iterations": 0, "residual": 0.0,
            "converged": True}
    la = np.log(a0)
    r = g(la)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - reported
        if np.max(np.abs(r)) < tol:
            break
        J = np.empty((la.size, la.size))
        h = 1e-6
        for j in range(la.size):
            e = np.zeros(la.size)
            e[j] = h
            J[:, j] = (g(la + e) - r) / h
        try:
            step = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            step = 0.5 * r
        step = np.clip(step, -1.0, 1.0)
        lam = 1.0
        while lam > 1e-3:
            r_new = g(la + lam * step)
            if np.max(np.abs(r_new)) < np.max(np.abs(r)):
                break
            lam *= 0.5
        else:  # no Newton descent: damped fixed point
            r_new = g(la + 0.5 * r)
            step, lam = 0.5 * r, 1.0
        la = la + lam * step
        r = r_new
    amps = dict(zip(names, np.exp(la).tolist(), strict=True))
    model = vlm.with_amplitudes(amps, reference_frequency_hz=frequency_hz)
    res = float(np.max(np.abs(r)))
    return model, {"amplitudes": amps, "iterations": it, "residual": res,
                   "converged": bool(res < max(tol, 1e-6))}


_FORCE_GRID = np.geomspace(1e-2, 1e2, 81)
"""Bracketing grid of the force-driven harmonic balance, in units of the stuck response."""


def _solve_force_driven(vlm, u, frequency_hz, forced, *, tol=1e-8, max_iter=200, grid=None):
    """Harmonic balance of a contact whose stiffness is a law of an output amplitude.

    With F the amplitude the law takes (the thesis: the tie-rod force amplitude, N) and
    ``Y(F)`` the response of the model with that contact at F and every other contact
    self-consistent (:func:`_solve_deflections`), the solutions are the roots of
    ``g(F) = |Y(F)| - F``. ``g(0) > 0`` (a response); the roots are bracketed on the
    grid ``F0 * grid`` (F0 = |Y(0)|) and refined by Brent's method. The one taken is the
    smallest: the time-domain element's estimator starts at F = 0 and rises while
    ``|Y(F)| > F``, so it settles on the first root (where g falls through zero, stable
    for the slow estimator loop); all roots are reported (``roots``; more than one means
    a jump region).
    """
    from scipy.optimize import brentq

    if len(forced) != 1:
        raise InputError(f"friction contacts {forced}: at most one contact can take an "
                         "output amplitude")
    name = forced[0]
    c = vlm.contacts[name]
    others = [n for n in vlm.contacts if n != name]
    out_i = vlm.base.output_index(c.amplitude_output)
    calls = [0]

    def solve_at(F):
        calls[0] += 1
        m = vlm.with_amplitudes({name: F}, reference_frequency_hz=frequency_hz)
        m, inner = _solve_deflections(m, u, frequency_hz, others, tol=tol, max_iter=max_iter)
        _, y = _respond(m, u, frequency_hz)
        return abs(y[out_i]), m, inner

    F0, m0, inner0 = solve_at(0.0)
    if not F0 > 0:
        return m0, {"amplitudes": {name: 0.0, **inner0["amplitudes"]}, "iterations": 1,
                    "residual": 0.0, "converged": bool(inner0["converged"]), "roots": [0.0]}

    def g(F):
        return solve_at(F)[0] - F

    Fs = F0 * np.asarray(_FORCE_GRID if grid is None else grid, dtype=float)
    gs = np.array([g(F) for F in Fs])
    if gs[0] <= 0:
        raise SimulationError(f"harmonic balance ({name}): no root above "
                              f"{Fs[0]:.3g} {c.amplitude_unit}")
    roots = []
    for k in np.flatnonzero(np.sign(gs[:-1]) != np.sign(gs[1:])):
        roots.append(float(brentq(g, Fs[k], Fs[k + 1], xtol=1e-12 * Fs[k + 1],
                                  rtol=1e-12, maxiter=100)))
    if not roots:
        raise SimulationError(f"harmonic balance ({name}): |Y(F)| > F up to "
                              f"{Fs[-1]:.3g} {c.amplitude_unit}; no self-consistent "
                              "amplitude")
    F = roots[0]
    Y, model, inner = solve_at(F)
    res = abs(Y - F) / F
    amps = {name: F, **inner["amplitudes"]}
    return model, {"amplitudes": amps, "iterations": calls[0], "residual": float(res),
                   "converged": bool(res < max(tol, 1e-6) and inner["converged"]),
                   "roots": roots}


def _summary(vlm, u, frequency_hz):
    x, y = _respond(vlm, u, frequency_hz)
    lin = vlm.base
    left = vlm.sides[0]

    def out(name):
        return y[lin.output_index(name)]

    def hub(side, comp):
        # The tire's hub force = its response to the hub motion + the blocked force.
        name = _side_name("hub_force_x" if comp == 0 else "hub_force_z", side)
        inp = _side_name("hub_fore_aft_force" if comp == 0 else "hub_vertical_force", side)
        return out(name) + u[lin.input_index(inp)]

    sw = out("sw_accel")
    res = {
        "sw_accel_order1_dps2": units.rad_to_deg(abs(sw)),
        "sw_accel_order1_phase_deg": float(np.degrees(np.angle(sw))),
        "tie_rod_force_order1_N": float(abs(out("tie_rod_force"))),
        "t1h_N": float(abs(hub(left, 0))),
        "r1h_N": float(abs(hub(left, 1))),
        "rack_force_order1_N": float(abs(out("rack_force"))),
    }
    for side in vlm.sides:
        res[f"tie_rod_force_order1_{side}_N"] = float(abs(out(_side_name("tie_rod_force",
                                                                          side))))
    return res, x, y


def order1_response(vehicle, *, model="corner", speed=None, nonuniformity=None,
                    friction="stuck", friction_model=None, method="linear", condition=None,
                    linear_model=None):
    """Order-1 (wheel-frequency) steady response to the tire nonuniformity, no transient.

    Args:
        vehicle: :class:`~nibble_drake.params.Vehicle`.
        model: "corner" or "axle". speed: m/s (default the operating speed).
        nonuniformity: side -> :class:`~nibble_drake.params.Nonuniformity` (default the
            vehicle's operating ones).
        friction: a friction model name ("iwan", "linear"; as for
            :func:`~nibble_drake.analysis.time_domain.vehicle_run.simulate_vehicle`), or for method
            "linear" the friction state: "stuck" or contact -> amplitude.
        friction_model: "iwan", "thesis" or "linear" (default the vehicle file's).
        method: "linear" (FRF at the wheel frequency times the blocked hub forces) or
            "periodic" (first-harmonic balance with the friction's describing functions,
            amplitudes iterated to self-consistency).
        linear_model: a :class:`VehicleLinearModel` to reuse (same speed and model).

    Returns:
        dict with ``sw_accel_order1_dps2``, ``tie_rod_force_order1_N`` (and per side),
        ``t1h_N``, ``r1h_N``, ``rack_force_order1_N``, ``friction_amplitudes``,
        ``wheel_hz``, ``speed_mph``, ``method``, ``wall_time_s`` (+ harmonic-balance info;
        with the thesis friction ``thesis_mesh``: the tie-rod force amplitude F_TR (N) the
        eq. 5.7 stiffness is taken at, that stiffness, eq. 5.6's f_n and the extra
        damping).
    """
    if method not in ("linear", "periodic"):
        raise InputError(f"--method: expected linear or periodic, got {method!r}")
    if isinstance(friction, str) and friction in FRICTION_MODELS:
        friction_model, friction = friction, "stuck"  # a model name, as simulate_vehicle's
    start = time.perf_counter()
    vlm = linear_model or linearize_vehicle(vehicle, model=model, speed=speed,
                                            condition=condition, friction_model=friction_model)
    if nonuniformity is None:
        nonuniformity = {s: getattr(vehicle.operating, s) for s in vlm.sides}
    u = excitation_vector(vlm, nonuniformity)
    f = vlm.wheel_hz
    info = {}
    if method == "periodic":
        vlm, info = solve_friction_amplitudes(vlm, u, f)
        if not info["converged"]:
            raise SimulationError(f"harmonic balance did not converge at "
                                  f"{units.mps_to_mph(vlm.speed):.1f} mph (residual "
                                  f"{info['residual']:.2g})")
    else:
        if isinstance(friction, dict):
            vlm = vlm.with_amplitudes(friction)
        elif friction not in ("stuck", None):
            raise InputError(f"friction: expected 'stuck' or contact -> amplitude, got "
                             f"{friction!r}")
        vlm = vlm.with_amplitudes({}, reference_frequency_hz=f)
    res, x, _ = _summary(vlm, u, f)
    res.update({
        "speed_mph": units.mps_to_mph(vlm.speed), "wheel_hz": f, "model": vlm.model,
        "method": method, "friction": vlm.friction_model,
        "friction_amplitudes": {n: float(abs(x[c.state_index]))
                                for n, c in vlm.contacts.items()},
        "friction_amplitude_units": {n: c.unit for n, c in vlm.contacts.items()},
        "wall_time_s": time.perf_counter() - start,
    })
    for n, c in vlm.contacts.items():
        if isinstance(c.law, ThesisMeshStiffness):
            F = vlm.amplitudes.get(n, 0.0)
            res["thesis_mesh"] = {"tie_rod_force_amplitude_N": F,
                                  "stiffness_nm_per_rad": c.law(F),
                                  "resonance_hz": c.law.resonance_hz(F),
                                  "extra_damping_nm_s_per_rad": c.viscous_damping}
    if info:
        res["harmonic_balance"] = {k: v for k, v in info.items() if k != "amplitudes"}
        mults = quasi_floquet_multipliers(vlm)
        res["floquet_multipliers_abs_max"] = float(np.max(np.abs(mults)))
    return res


def nonzero_eigenvalues(vlm):
    """Eigenvalues (1/s) of the describing-function model at its amplitudes, without the
    zero ones: constant offsets (the wheel's spin angle, friction states, a standing
    tire's lateral contact) that neither grow nor decay."""
    lam = np.linalg.eigvals(vlm.linear_model().A)
    return lam[np.abs(lam) > 1e-6]


def quasi_floquet_multipliers(vlm):
    """``exp(lambda T)`` of the describing-function model over one wheel period T.

    The Floquet multipliers of the orbit in the quasi-linear (describing-function)
    approximation: inside the unit circle = the harmonic-balance orbit is stable.
    Zero eigenvalues (constant offsets, multipliers 1) are left out.
    """
    T = 1.0 / vlm.wheel_hz if vlm.wheel_hz > 0 else 0.0
    return np.exp(nonzero_eigenvalues(vlm) * T)


# --------------------------------------------------------------------- operating friction
def operating_friction_model(vehicle, *, model="corner", speed=None, nonuniformity=None,
                             condition=None, friction_model=None):
    """The linear model with the friction at the self-consistent amplitudes of the
    operating nonuniformity at ``speed`` (e.g. the 28 g case), and the HB info."""
    vlm = linearize_vehicle(vehicle, model=model, speed=speed, condition=condition,
                            friction_model=friction_model)
    if nonuniformity is None:
        nonuniformity = {s: getattr(vehicle.operating, s) for s in vlm.sides}
    u = excitation_vector(vlm, nonuniformity)
    return solve_friction_amplitudes(vlm, u, vlm.wheel_hz)
