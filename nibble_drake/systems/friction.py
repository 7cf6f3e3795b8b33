"""Friction elements of the steering, each a Drake system wired beside the steering.

Two contacts carry friction (thesis eq. 5.8-5.11):

- rack-housing, force ``f_rh`` (N) on the relative motion ``x - y`` of rack and housing;
- rack-pinion, torque ``f_rp`` (N m), which the thesis lets act on the steering-wheel
  side against ground (eq. 5.11): it is driven by the steering-wheel rate.

Three models (``friction.model`` in the vehicle file):

- ``iwan`` (default, physical): a pre-sliding Iwan element at the rack-pinion place: a
  bank of Bouc-Wen-smoothed Jenkins elements (spring + slider, no events) with a residual
  spring; the slip density is either discrete (fitted element stiffnesses on a log grid of
  slip angles, ``form: discrete``, the default) or Segalman's four parameters (``form:
  segalman``). Its stiffness falls and its hysteresis grows with amplitude, so the
  resonance softens with force from zero. Rack-housing: one smoothed Jenkins element
  (K_mesh, f_r).
- ``thesis``: the thesis's compliant friction: at the rack-pinion place a Jenkins element
  whose stiffness is k_mesh2 = (2 pi f_n(F_TR))^2 I_sw (eq. 5.6 + 5.7), F_TR the tie-rod
  force amplitude; the rack-housing element as for iwan. F_TR comes either from a parameter
  (the rig knows its shaker amplitude) or from a running first-harmonic amplitude estimator
  of the tie-rod force (two states: running mean and running mean square of the deviation,
  time constant ``estimator_time_constant``), for the integrated vehicle. Whether the
  0.452 N m breakaway is applied is ``apply_rack_pinion_breakaway`` (default false: eq. 5.7
  says the element "behaves as if part of a linear system", and with the breakaway applied
  the element slips at the 15 lbf check; see docs/decisions.md, Steering).
- ``linear``: both contacts stuck, linear springs (the iwan's stuck stiffness at the
  rack-pinion place, K_mesh at rack-housing): no friction loss, a control.

The smoothed Jenkins element (Bouc-Wen with beta = gamma, exponent n) has the elastic
deflection z as its state: force k z, and dz/dt = v - (|v| |r|^(n-1) r + v |r|^n) / 2,
r = z / delta, delta = f / k its slip displacement: elastic (dz/dt = v) while unloading
or well below the slip force, saturating at |k z| = f. Power dissipated: k z (v - dz/dt).
"""

import functools
import math

import numpy as np
import pydrake.math as pmath
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from nibble_drake.errors import InputError
from nibble_drake.params import IwanFrictionParams, ThesisFrictionParams
from nibble_drake.units import LBF_TO_N

MODELS = ("iwan", "thesis", "linear")


# ------------------------------------------------------------- element laws
def smoothed_jenkins_rate(v, z, delta, n):
    """dz/dt of a Bouc-Wen-smoothed Jenkins element (branch-free; any scalar type).

    Args:
        v: relative velocity across the element (m/s or rad/s).
        z: elastic deflection of its spring (m or rad).
        delta: slip displacement f/k (m or rad), > 0.
        n: smoothing exponent (>= 1; n -> inf is the exact Jenkins element).
    """
    r = z / delta
    # |r| <= 1 on every true trajectory; the clip at 4 only keeps an explicit
    # integrator's rejected trial steps finite (4^n, not an overflow).
    r = pmath.max(pmath.min(r, 4.0), -4.0)
    ar = abs(r)
    return v - 0.5 * (abs(v) * ar ** (n - 1.0) * r + v * ar**n)


def iwan_elements(p: IwanFrictionParams):
    """Discretise a Segalman 4-parameter Iwan element (``form: segalman``) into elements.

    Slip-displacement density rho(phi) = R phi^chi on (0, phi_max] (stiffness K_c) plus a
    macroslip element of stiffness S = beta K_c at phi_max. K_T = K_c + S; the breakaway
    F_S = K_c phi_max (chi+1)/(chi+2) + S phi_max. The continuous part is cut into
    ``n_elements`` equal-stiffness quantile bins, each one Jenkins element at the bin's
    stiffness-weighted mean slip displacement, so K_T and F_S are kept exactly.

    Returns:
        (stiffness, slip_force) arrays, in the contact's units (N/m, N or N m/rad, N m).
    """
    kc = p.stiffness / (1.0 + p.beta)
    s = p.beta * kc
    phi_max = iwan_phi_max(p)
    n = int(p.n_elements)
    edges = np.linspace(0.0, 1.0, n + 1)
    u0, u1 = edges[:-1], edges[1:]
    e = 1.0 / (p.chi + 1.0)  # phi / phi_max = u^e for stiffness quantile u
    phi = phi_max * (u1 ** (e + 1) - u0 ** (e + 1)) / ((e + 1) * (u1 - u0))
    k = np.full(n, kc / n)
    if s > 0:
        k = np.append(k, s)
        phi = np.append(phi, phi_max)
    return k, k * phi


def iwan_bank(p: IwanFrictionParams):
    """The Iwan element's Jenkins elements plus its residual linear spring (infinite slip).

    Returns:
        (stiffness, slip_force) arrays; the residual spring, if any, is last.
    """
    if p.form == "discrete":
        # The lists give the shape of the slip density; ``stiffness`` (sum of the element
        # stiffnesses) and ``breakaway`` (sum of their slip forces) its magnitude, so
        # both stay the physical knobs of the element (the fitted file has scale 1).
        k = np.asarray(p.element_stiffness, dtype=float)
        phi = np.asarray(p.element_slip, dtype=float)
        k = k * (p.stiffness / np.sum(k))
        phi = phi * (p.breakaway / np.sum(k * phi))
        keep = k > 0
        k, f = k[keep], (k * phi)[keep]
    elif p.form == "segalman":
        k, f = iwan_elements(p)
    else:
        raise InputError(f"friction.iwan.form: expected discrete or segalman, got {p.form!r}")
    if p.residual_stiffness > 0:
        k = np.append(k, p.residual_stiffness)
        f = np.append(f, math.inf)
    return k, f


def iwan_summary(p: IwanFrictionParams):
    """Stuck stiffness, residual stiffness and breakaway (sum of slip forces) of the element."""
    k, f = iwan_bank(p)
    slips = np.isfinite(f)
    return {"stuck_stiffness": float(np.sum(k)), "residual_stiffness": float(np.sum(k[~slips])),
            "breakaway": float(np.sum(f[slips]))}


def iwan_phi_max(p: IwanFrictionParams):
    """Largest slip displacement phi_max of the Iwan element (m or rad)."""
    kc = p.stiffness / (1.0 + p.beta)
    return p.breakaway / (kc * (p.chi + 1.0) / (p.chi + 2.0) + p.beta * kc)


def empirical_resonance_hz(force_n, p: ThesisFrictionParams):
    """Eq. 5.6: measured steering-wheel resonance f_n (Hz) at tie-rod force amplitude (N)."""
    return p.empirical_f0_hz * np.exp(-p.empirical_decay_per_lbf * force_n / LBF_TO_N)


def thesis_mesh_stiffness(force_n, p: ThesisFrictionParams, sw_inertia):
    """Eq. 5.7: k_mesh2 = omega_n^2 I_sw (N m/rad), omega_n from eq. 5.6 in rad/s."""
    return (2.0 * math.pi * empirical_resonance_hz(force_n, p)) ** 2 * sw_inertia


# ---------------------------------------------------- describing functions
def jenkins_describing_function(a):
    """Complex stiffness per unit element stiffness of an exact Jenkins element.

    For a displacement amplitude ``a`` in units of the slip displacement: 1 while stuck
    (a <= 1); above, (theta - sin(2 theta)/2)/pi + 4j (a-1)/(pi a^2), cos theta = 1 - 2/a.
    """
    a = np.maximum(np.asarray(a, dtype=float), 1.0)
    th = np.arccos(1.0 - 2.0 / a)
    return (th - 0.5 * np.sin(2 * th)) / np.pi + 4j * (a - 1.0) / (np.pi * a**2)


@functools.lru_cache(maxsize=8)
def _smoothed_table(n):
    """Tabulated describing function of the smoothed Jenkins element of exponent n."""
    from scipy.integrate import solve_ivp

    a_grid = np.geomspace(1e-2, 1e3, 121)
    g = np.empty(a_grid.size, dtype=complex)
    m = 256
    tau = np.linspace(0.0, 2 * np.pi, m, endpoint=False)
    for i, a in enumerate(a_grid):
        def rhs(t, z, a=a):
            return [smoothed_jenkins_rate(a * math.cos(t), z[0], 1.0, n)]

        # Two cycles from the virgin state settle the Masing loop; sample the third.
        sol = solve_ivp(rhs, (0.0, 6 * np.pi), [0.0], method="LSODA", rtol=1e-9,
                        atol=1e-12 * max(a, 1.0), t_eval=4 * np.pi + tau, max_step=0.05)
        z = sol.y[0]
        # x = a sin(t): in-phase coefficient over sin, quadrature over cos.
        b1 = 2.0 / m * np.sum(z * np.sin(tau))
        a1 = 2.0 / m * np.sum(z * np.cos(tau))
        g[i] = (b1 + 1j * a1) / a
    return a_grid, g


def smoothed_jenkins_describing_function(a, n):
    """Complex stiffness per unit element stiffness of the smoothed (Bouc-Wen) element.

    Tabulated once per exponent by integrating the element law under x = a sin(t) (the
    exact model the time-domain systems run); interpolated in log(a).
    """
    a_grid, g = _smoothed_table(float(n))
    a = np.asarray(a, dtype=float)
    la = np.log(np.clip(a, a_grid[0], a_grid[-1]))
    lg = np.log(a_grid)
    re = np.interp(la, lg, g.real)
    im = np.interp(la, lg, g.imag)
    return re + 1j * im


def bank_complex_stiffness(amplitude, stiffness, slip_force, n=None):
    """Complex stiffness (describing function) of a Jenkins bank at a displacement amplitude.

    Args:
        amplitude: displacement amplitude(s) across the bank (m or rad), any shape.
        stiffness, slip_force: the elements (arrays); infinite slip force = linear spring.
        n: smoothing exponent (None: exact Jenkins elements).
    """
    k = np.asarray(stiffness, dtype=float)
    f = np.asarray(slip_force, dtype=float)
    amplitude = np.asarray(amplitude, dtype=float)
    a = amplitude[..., None] / (f / k)
    if n is None:
        g = jenkins_describing_function(a)
    else:
        g = smoothed_jenkins_describing_function(a, n)
    g = np.where(np.isfinite(f), g, 1.0 + 0.0j)
    return np.sum(k * g, axis=-1)


# ----------------------------------------------------------------- systems
@TemplateSystem.define("JenkinsBank_")
def JenkinsBank_(T):
    """A parallel bank of smoothed Jenkins elements (or stuck springs), one contact.

    Input ``velocity`` (m/s or rad/s): relative velocity across the contact. Outputs (state
    only): ``force`` (N or N m, the force the contact transmits, = sum k_i z_i, opposing
    positive relative displacement), ``elastic_energy`` (J), and ``dissipation_rate`` (W,
    >= 0, depends on the input). An element with infinite slip force is a linear spring.
    """

    class Impl(LeafSystem_[T]):
        def _construct(self, stiffness=(1.0,), slip_force=(math.inf,), smoothing_exponent=8.0,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._k = np.asarray(stiffness, dtype=float)
            self._f = np.asarray(slip_force, dtype=float)
            self._n = float(smoothing_exponent)
            if self._k.shape != self._f.shape or self._k.size == 0:
                raise InputError("friction element: stiffness and slip_force must be "
                                 "non-empty arrays of the same length")
            self._delta = self._f / self._k
            self._slips = np.isfinite(self._delta)
            self.DeclareContinuousState(self._k.size)
            self._v = self.DeclareVectorInputPort("velocity", 1)
            xc = {self.xc_ticket()}
            self.DeclareVectorOutputPort("force", 1, self._calc_force,
                                         prerequisites_of_calc=xc)
            self.DeclareVectorOutputPort("elastic_energy", 1, self._calc_energy,
                                         prerequisites_of_calc=xc)
            self.DeclareVectorOutputPort("dissipation_rate", 1, self._calc_dissipation)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._k, other._f, other._n, converter=converter)

        def _z(self, context):
            return context.get_continuous_state_vector().CopyToVector()

        def _rates(self, context):
            v = self._v.Eval(context)[0]
            z = self._z(context)
            out = []
            for i in range(self._k.size):
                if self._slips[i]:
                    out.append(smoothed_jenkins_rate(v, z[i], self._delta[i], self._n))
                else:
                    out.append(v + 0.0 * z[i])
            return v, z, np.array(out)

        def DoCalcTimeDerivatives(self, context, derivatives):
            derivatives.get_mutable_vector().SetFromVector(self._rates(context)[2])

        def _calc_force(self, context, output):
            output.SetAtIndex(0, self._k @ self._z(context))

        def _calc_energy(self, context, output):
            z = self._z(context)
            output.SetAtIndex(0, 0.5 * (self._k @ (z * z)))

        def _calc_dissipation(self, context, output):
            v, z, zdot = self._rates(context)
            output.SetAtIndex(0, (self._k * z) @ (v - zdot))

    return Impl


JenkinsBank = JenkinsBank_[None]


@TemplateSystem.define("ThesisMeshFriction_")
def ThesisMeshFriction_(T):
    """The thesis's rack-pinion compliant friction with the eq. 5.6/5.7 stiffness.

    One Jenkins element of stiffness k_mesh2(F_TR) = (2 pi f_n(F_TR))^2 I_sw (N m/rad)
    between the steering wheel and ground (eq. 5.11), breakaway ``rack_pinion_breakaway``
    (N m) if ``apply_rack_pinion_breakaway``, else a spring. F_TR (N) is the tie-rod force
    amplitude: ``force_amplitude`` when ``amplitude_source`` is "parameter"; when it is
    "estimator" it is estimated from the input ``tie_rod_force`` by a running mean m and a
    running mean square s of the deviation (first-order filters of time constant tau):
    F_TR = sqrt(2 s), exact for a settled sinusoid plus a constant preload.

    ``extra_damping`` (N m s/rad) adds a viscous torque (see ``total_column_damping``).

    Input ``velocity`` (rad/s, steering-wheel rate), ``tie_rod_force`` (N, estimator only).
    Outputs: ``force`` (N m, state only unless extra_damping),
    ``tie_rod_force_amplitude`` (N, state only),
    ``stiffness`` (N m/rad, state only), ``elastic_energy`` (J).
    """

    class Impl(LeafSystem_[T]):
        def _construct(self, params: ThesisFrictionParams = None, sw_inertia=0.06,
                       extra_damping=0.0, converter=None):
            LeafSystem_[T].__init__(self, converter)
            p = params if params is not None else ThesisFrictionParams()
            self._c = float(extra_damping)
            if p.amplitude_source not in ("parameter", "estimator"):
                raise InputError("friction.thesis.amplitude_source: expected parameter or "
                                 f"estimator, got {p.amplitude_source!r}")
            self._p = p
            self._sw_inertia = float(sw_inertia)
            self._estimate = p.amplitude_source == "estimator"
            self.DeclareContinuousState(3 if self._estimate else 1)
            self._v = self.DeclareVectorInputPort("velocity", 1)
            self._force_in = (self.DeclareVectorInputPort("tie_rod_force", 1)
                              if self._estimate else None)
            xc = {self.xc_ticket()}
            # The viscous part (if any) reads the velocity input: not state-only then.
            self.DeclareVectorOutputPort(
                "force", 1, self._calc_force,
                prerequisites_of_calc=xc if self._c == 0.0 else {self.all_sources_ticket()})
            self.DeclareVectorOutputPort(
                "tie_rod_force_amplitude", 1, lambda c, o: o.SetAtIndex(0, self._amp(c)),
                prerequisites_of_calc=xc)
            self.DeclareVectorOutputPort(
                "stiffness", 1, lambda c, o: o.SetAtIndex(0, self._stiffness(c)),
                prerequisites_of_calc=xc)
            self.DeclareVectorOutputPort(
                "elastic_energy", 1,
                lambda c, o: o.SetAtIndex(0, 0.5 * self._stiffness(c) * self._x(c)[0] ** 2),
                prerequisites_of_calc=xc)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._p, other._sw_inertia, other._c, converter=converter)

        def _x(self, context):
            return context.get_continuous_state_vector().CopyToVector()

        def _calc_force(self, context, output):
            f = self._stiffness(context) * self._x(context)[0]
            if self._c != 0.0:
                f = f + self._c * self._v.Eval(context)[0]
            output.SetAtIndex(0, f)

        def _amp(self, context):
            if not self._estimate:
                return self._p.force_amplitude + 0.0 * self._x(context)[0]
            s = self._x(context)[2]
            # A small floor keeps sqrt differentiable at s = 0 (1e-3 N).
            return np.sqrt(2.0 * s + 1e-6)

        def _stiffness(self, context):
            p = self._p
            f = p.empirical_f0_hz * np.exp(-p.empirical_decay_per_lbf * self._amp(context)
                                           / LBF_TO_N)
            return (2.0 * math.pi * f) ** 2 * self._sw_inertia

        def DoCalcTimeDerivatives(self, context, derivatives):
            p = self._p
            x = self._x(context)
            v = self._v.Eval(context)[0]
            if p.apply_rack_pinion_breakaway:
                delta = p.rack_pinion_breakaway / self._stiffness(context)
                zdot = smoothed_jenkins_rate(v, x[0], delta, p.smoothing_exponent)
            else:
                zdot = v + 0.0 * x[0]
            rates = [zdot]
            if self._estimate:
                f = self._force_in.Eval(context)[0]
                tau = p.estimator_time_constant
                rates.append((f - x[1]) / tau)
                rates.append(((f - x[1]) ** 2 - x[2]) / tau)
            derivatives.get_mutable_vector().SetFromVector(np.array(rates))

    return Impl


ThesisMeshFriction = ThesisMeshFriction_[None]


# ------------------------------------------------------------------ wiring
def add_steering_friction(builder, steering, vehicle, *, model=None, force_amplitude_n=None,
                          tie_rod_force_port=None):
    """Add the friction systems of ``model`` and wire them to a steering system.

    Args:
        builder: the DiagramBuilder holding ``steering``.
        steering: a :class:`~nibble_drake.systems.steering.Steering` in the builder.
        vehicle: the :class:`~nibble_drake.params.Vehicle` (friction and steering params).
        model: "iwan", "thesis" or "linear"; None: ``vehicle.friction.model``.
        force_amplitude_n: thesis model only: overrides ``friction.thesis.force_amplitude``
            (the rig passes its shaker amplitude here).
        tie_rod_force_port: thesis model with ``amplitude_source: estimator``: the output
            port carrying the tie-rod force the estimator listens to.

    Returns:
        dict with "rack_housing" and "rack_pinion" friction systems.
    """
    import dataclasses as dc

    fr = vehicle.friction
    model = fr.model if model is None else model
    if model not in MODELS:
        raise InputError(f"--friction: expected one of {', '.join(MODELS)}, got {model!r}")
    iw = fr.iwan
    if model == "thesis":
        th = fr.thesis
        rh = JenkinsBank(stiffness=[th.rack_housing_stiffness],
                         slip_force=[th.rack_housing_breakaway],
                         smoothing_exponent=th.smoothing_exponent)
        if force_amplitude_n is not None:
            th = dc.replace(th, force_amplitude=float(force_amplitude_n),
                            amplitude_source="parameter")
        # T5.1's column damping 0.89 N m s/rad is an equivalent viscous value of the column
        # with its friction; the thesis's element is lossless, so its option keeps that
        # total: the element adds what the vehicle's (residual) C_b2 lacks.
        extra = max(0.0, th.total_column_damping - vehicle.steering.column_bearing_damping)
        rp = ThesisMeshFriction(params=th, sw_inertia=vehicle.steering.sw_inertia,
                                extra_damping=extra)
    elif model == "iwan":
        rh = JenkinsBank(stiffness=[iw.rack_housing_stiffness],
                         slip_force=[iw.rack_housing_breakaway],
                         smoothing_exponent=iw.smoothing_exponent)
        k, f = iwan_bank(iw)
        rp = JenkinsBank(stiffness=k, slip_force=f, smoothing_exponent=iw.smoothing_exponent)
        if iw.location == "rack_housing":  # the Iwan bank replaces the rack-housing element
            rh, rp = rp, None
    else:
        rh = JenkinsBank(stiffness=[iw.rack_housing_stiffness], slip_force=[math.inf])
        k, _ = iwan_bank(iw)
        rp = JenkinsBank(stiffness=[float(np.sum(k))], slip_force=[math.inf])
    rh.set_name("rack_housing_friction")
    builder.AddSystem(rh)
    builder.Connect(_relative_rate_port(builder, steering), rh.get_input_port(0))
    builder.Connect(rh.GetOutputPort("force"),
                    steering.GetInputPort("rack_housing_friction_force"))
    if rp is not None:
        rp.set_name("rack_pinion_friction")
        builder.AddSystem(rp)
        builder.Connect(steering.GetOutputPort("sw_angular_rate"), rp.GetInputPort("velocity"))
        builder.Connect(rp.GetOutputPort("force"),
                        steering.GetInputPort("rack_pinion_friction_torque"))
        if model == "thesis" and rp.num_input_ports() > 1:
            if tie_rod_force_port is None:
                raise InputError("friction.thesis.amplitude_source: estimator needs the "
                                 "tie-rod force signal (none given)")
            builder.Connect(tie_rod_force_port, rp.GetInputPort("tie_rod_force"))
    return {"rack_housing": rh, "rack_pinion": rp}


def _relative_rate_port(builder, steering):
    """A port carrying x' - y' (m/s), from the steering's relative-state output."""
    from pydrake.systems.primitives import MatrixGain

    sel = builder.AddSystem(MatrixGain(np.array([[0.0, 1.0]])))
    sel.set_name("rack_housing_slip_rate")
    builder.Connect(steering.GetOutputPort("rack_housing_relative_state"), sel.get_input_port())
    return sel.get_output_port()
