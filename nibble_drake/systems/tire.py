"""The nonuniform rigid-ring tire (thesis ch. 3 Model 5 and ch. 6 eq. 6.1-6.18).

A planar rigid tread ring on a hub, in the wheel plane of the corner frame
(x forward, z up). The hub (wheel centre) position and velocity are inputs
(the suspension moves it); the wheel turns at the mean speed of the vehicle,
``Omega = v / R``, so the wheel angle is ``Omega t`` plus small perturbations.

Coordinates (all perturbations from the static rolling state, SI):

- ``x_T, z_T`` (m): the ring centre's *absolute* displacement from the hub's
  nominal position (not relative to the hub), so the hub acceleration never
  enters the ring's equations: the ring sees the hub only through the
  sidewall's deflection ``delta = ring - hub`` and its rate. No output has
  direct feedthrough from hub acceleration.
- ``phi_T`` (rad): ring rotation perturbation, positive in the spin direction.
- ``phi_H`` (rad): hub (rim) rotation perturbation, positive in the spin
  direction; a tire-internal DOF when the hub spins freely on its bearing
  (``hub_spin="free"``), absent when the driveline holds it at ``Omega t``
  (``hub_spin="driven"``).

Road (or drum) condition: a no-slip contact (the contact point of the ring has
the road's velocity) gives ``x_T = R phi_T``, so the road generalized
coordinates are ``[phi_T, z_T(, phi_H)]``; a contact-patch spring ``k_T`` and
damper ``c_T`` carry the static load ``W`` and the radial run-out (eq. 6.4-6.6)
and the optional first/second-harmonic stiffness variation of ``k_T``. Shop
condition (wheel in the air on jack stands): no contact; ``[x_T, z_T, phi_T
(, phi_H)]``.

Sidewall (eq. 3.52-3.66): tangential (x), radial (z) and torsional
(``phi_T - phi_H``) elements, each an elastic spring and viscous damper in
parallel with two Maxwell branches, dF_i/dt = -(k_i/c_i) F_i + k_i d(delta)/dt.

Nonuniformities (angles measured in the spin direction from the contact point
at t = 0; a feature at angle ``a`` sits at ``Omega t + a`` from the contact):
tread-ring imbalance mass ``m`` at the ring radius, counterbalance (wheel
weight) ``m_w`` at the rim radius ``R_H``, radial run-out ``A_R cos(Omega t +
phi_T + alpha_RO)`` at the contact, and contact stiffness
``k_T (1 + s1 cos(psi + b1) + s2 cos(2 (psi + b2)))`` with ``psi = Omega t +
phi_T``. Gravity on the ring and the masses is left out (a constant or a
0.3 N first-order force beside ~50 N of centrifugal force), and the wheel
weight's own translational inertia is left to the hub mass of the plant.
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from nibble_drake.errors import InputError
from nibble_drake.params import Nonuniformity, TireParams

CONDITIONS = ("road", "shop")
HUB_SPINS = ("free", "driven")
MODELS = ("integration", "model1")
ALL_SOURCES = ("rim_mass", "tread_mass", "runout", "stiffness_variation")
"""The nonuniformities a tire block can carry."""
SOURCES = ("tread_mass", "runout", "stiffness_variation", "hub_motion")
"""The blocked-force copies carried when ``split_contributions`` is on."""

# Sidewall Maxwell state order inside a block.
_MAXWELL = ("x1", "x2", "z1", "z2", "t1", "t2")


@dc.dataclass(frozen=True)
class RingParameters:
    """The numbers the rigid-ring equations read (SI), from either tire set.

    Translational sidewall values in N/m and N s/m, torsional in N m/rad and
    N m s/rad. Maxwell branches with ``k = 0`` are absent.
    """

    ring_mass: float  # kg, m_T
    radius: float  # m, R (ring radius = rolling radius)
    ring_inertia: float  # kg m^2, I_T about the ring centre
    hub_inertia: float  # kg m^2, I_H (rim/hub about the spin axis, without wheel weights)
    rim_radius: float  # m, R_H
    kx: float
    cx: float
    kx1: float
    cx1: float
    kx2: float
    cx2: float
    kz: float
    cz: float
    kz1: float
    cz1: float
    kz2: float
    cz2: float
    kt: float
    ct: float
    kt1: float
    ct1: float
    kt2: float
    ct2: float
    contact_stiffness: float  # N/m, k_T
    contact_damping: float  # N s/m, c_T


def ring_parameters(tire: TireParams, model: str = "integration") -> RingParameters:
    """The ring parameters of ``model``: "integration" (Table 3.2, Model 5 with
    Maxwell branches) or "model1" (Table 3.1 literature tire, plain springs and
    dampers, as used for Models 1-4)."""
    if model == "integration":
        tg, rd, ts = tire.tangential, tire.radial, tire.torsional
        return RingParameters(
            ring_mass=tire.ring_mass, radius=tire.rolling_radius,
            ring_inertia=tire.ring_inertia, hub_inertia=tire.hub_inertia,
            rim_radius=tire.rim_radius,
            kx=tg.k, cx=tg.c_v, kx1=tg.k1, cx1=tg.c1, kx2=tg.k2, cx2=tg.c2,
            kz=rd.k, cz=rd.c_v, kz1=rd.k1, cz1=rd.c1, kz2=rd.k2, cz2=rd.c2,
            kt=ts.k, ct=ts.c_v, kt1=ts.k1, ct1=ts.c1, kt2=ts.k2, ct2=ts.c2,
            contact_stiffness=tire.contact_stiffness, contact_damping=tire.contact_damping)
    if model == "model1":
        lit = tire.literature
        k, c = lit.sidewall_stiffness, lit.sidewall_damping
        return RingParameters(
            ring_mass=lit.ring_mass, radius=lit.ring_radius, ring_inertia=lit.ring_inertia,
            hub_inertia=lit.hub_inertia, rim_radius=lit.hub_radius,
            kx=k, cx=c, kx1=0.0, cx1=1.0, kx2=0.0, cx2=1.0,
            kz=k, cz=c, kz1=0.0, cz1=1.0, kz2=0.0, cz2=1.0,
            kt=lit.sidewall_angular_stiffness, ct=lit.sidewall_angular_damping,
            kt1=0.0, ct1=1.0, kt2=0.0, ct2=1.0,
            contact_stiffness=lit.contact_stiffness, contact_damping=lit.contact_damping)
    raise InputError(f"tire model: expected one of {', '.join(MODELS)}, got {model!r}")


def _check_choice(name, value, allowed):
    if value not in allowed:
        raise InputError(f"{name}: expected one of {', '.join(allowed)}, got {value!r}")


def _solve(a, b):
    """Solve the small symmetric positive-definite system a x = b.

    Gaussian elimination without pivoting (valid for SPD mass matrices),
    written on Python scalars so that it works for float, AutoDiffXd and
    symbolic Expression alike.
    """
    n = len(b)
    a = [list(row) for row in a]
    b = list(b)
    for k in range(n):
        for i in range(k + 1, n):
            f = a[i][k] / a[k][k]
            for j in range(k, n):
                a[i][j] = a[i][j] - f * a[k][j]
            b[i] = b[i] - f * b[k]
    x = [0.0] * n
    for i in reversed(range(n)):
        s = b[i]
        for j in range(i + 1, n):
            s = s - a[i][j] * x[j]
        x[i] = s / a[i][i]
    return x


class RingModel:
    """The tire's equations of motion, independent of Drake's system machinery.

    ``evaluate`` maps (time, one state block, hub state) to the block's time
    derivative and every physical output. The TemplateSystem below calls it
    once for the full tire and once per blocked-force copy.

    Args:
        ring: the :class:`RingParameters`.
        nonuniformity: the wheel's :class:`~nibble_drake.params.Nonuniformity`.
        speed: vehicle (road or drum surface) speed, m/s; Omega = speed / R.
        condition: "road" (contact patch, also the HSU drum) or "shop" (no contact).
        hub_spin: "free" (hub rotation perturbation is a DOF) or "driven".
        static_load: vertical load W carried by the contact patch, N (road only).
        time_variant: False drops the time-variant coefficients (the tread
            mass's rotating inertia coupling, the ring perturbation inside the
            rotating arguments): the Model 1 linear system of Stutts et al.
    """

    def __init__(self, *, ring, nonuniformity, speed, condition="road", hub_spin="free",
                 static_load=0.0, time_variant=True):
        _check_choice("condition", condition, CONDITIONS)
        _check_choice("hub_spin", hub_spin, HUB_SPINS)
        if not (math.isfinite(speed) and speed >= 0):
            raise InputError(f"speed: expected a finite speed >= 0 m/s, got {speed}")
        self.ring = ring
        self.nu = nonuniformity
        self.speed = float(speed)
        self.omega = self.speed / ring.radius
        self.condition = condition
        self.hub_spin = hub_spin
        self.road = condition == "road"
        self.static_load = float(static_load) if self.road else 0.0
        self.time_variant = bool(time_variant)
        # Physical coordinates p = [x_T, z_T, phi_T, phi_H] = S q.
        r = ring.radius
        if self.road:
            cols = [[0.0, 1.0, 0.0, 0.0], [r, 0.0, 1.0, 0.0]]  # z_T, phi_T
            self.coordinate_names = ["z_T", "phi_T"]
        else:
            cols = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]]
            self.coordinate_names = ["x_T", "z_T", "phi_T"]
        if hub_spin == "free":
            cols.append([0.0, 0.0, 0.0, 1.0])
            self.coordinate_names.append("phi_H")
        # 4 x n as Python floats (numpy scalars do not mix well with AutoDiffXd).
        self.S = [[float(col[i]) for col in cols] for i in range(4)]
        self.n = len(cols)
        # Sparse form of S: for each physical coordinate, its (q index, coefficient) pairs.
        self._terms = [[(j, self.S[i][j]) for j in range(self.n) if self.S[i][j] != 0.0]
                       for i in range(4)]
        self.block_size = 2 * self.n + len(_MAXWELL)

    # ----------------------------------------------------------- helpers
    def _phys(self, q):
        """Physical coordinates [x_T, z_T, phi_T, phi_H] from generalized q."""
        zero = 0.0 * q[0]
        out = []
        for terms in self._terms:
            v = zero
            for j, c in terms:
                v = v + (q[j] if c == 1.0 else c * q[j])
            out.append(v)
        return out

    def static_deflection(self):
        """Static contact compression W / k_T (m) and sidewall deflection W / k_z (m)."""
        return (self.static_load / self.ring.contact_stiffness,
                self.static_load / self.ring.kz)

    def periodic_block(self, *, t0=0.0, sources=ALL_SOURCES, samples=32):
        """Periodic steady state of one block, hub held, at time ``t0``.

        Solved in the frequency domain on the twin of this model with the
        time-variant coefficients dropped (``time_variant=False``; then
        f(t, x) = A x + b(t), exactly so unless a stiffness variation makes the
        contact stiffness itself periodic, whose parametric part is frozen at
        t0): A by central differences, b's harmonics by FFT over one wheel
        period, and x_k = (i k Omega - A)^-1 b_k. For the full model it is an
        initial state whose remaining transient is second order in the
        nonuniformity, so a simulation started from it settles in a few periods
        instead of many Maxwell relaxation times.
        """
        twin = RingModel(ring=self.ring, nonuniformity=self.nu, speed=self.speed,
                         condition=self.condition, hub_spin=self.hub_spin,
                         static_load=self.static_load, time_variant=False)
        nb = self.block_size
        hub = np.zeros(4)
        x0 = np.zeros(nb)

        def f(t, x):
            return np.array(twin.evaluate(t, x, hub, sources=sources, with_hub=False)["xdot"],
                            dtype=float)

        if self.omega <= 0:
            return x0
        scale = 1e-6
        A = np.column_stack([(f(t0, x0 + scale * e) - f(t0, x0 - scale * e)) / (2 * scale)
                             for e in np.eye(nb)])
        period = 2 * math.pi / self.omega
        ts = t0 + period * np.arange(samples) / samples
        b = np.array([f(t, x0) for t in ts])  # samples x nb
        bk = np.fft.fft(b, axis=0) / samples
        x = np.zeros(nb, dtype=complex)
        for k in range(samples):
            kk = k if k <= samples // 2 else k - samples
            lhs = 1j * kk * self.omega * np.eye(nb) - A
            xk = np.linalg.lstsq(lhs, bk[k], rcond=None)[0]
            x = x + xk  # evaluated at t0 (the samples start at t0)
        return np.real(x)

    # ------------------------------------------------------------ physics
    def evaluate(self, t, block, hub, *, sources=ALL_SOURCES, with_hub=True):
        """Derivative of one state block and the physical outputs.

        Args:
            t: time, s.
            block: [q (n), qdot (n), Maxwell forces (6)].
            hub: hub_state [x_H, z_H, xdot_H, zdot_H] (m, m/s).
            sources: which nonuniformities act on this block.
            with_hub: False holds the hub at its nominal position (a blocked copy).

        Returns:
            dict with ``xdot`` (list), ``hub_force`` [Fx, Fz] (N, on the hub),
            ``hub_spin_torque`` (N m, on the hub), ``contact_force`` [Ft, Fn]
            (N, road on ring, Ft along +x, Fn up), ``ring_state`` [x_T, z_T,
            phi_T, phi_H, xdot_T, zdot_T, phidot_T, phidot_H], ``kinetic``
            and ``potential`` perturbation energies (J), ``deflection``
            [dx, dz, dtheta], ``deflection_rate`` and ``maxwell`` forces.
        """
        rp, nu, n = self.ring, self.nu, self.n
        W = self.static_load
        Om = self.omega
        tv = self.time_variant
        q = list(block[:n])
        qd = list(block[n:2 * n])
        fm = list(block[2 * n:2 * n + 6])
        is_float = isinstance(block[0], float | np.floating)
        if is_float:  # Python floats: several times faster than numpy scalars here
            block = [float(v) for v in block]
            hub = None if hub is None else [float(v) for v in hub]
            sin, cos = math.sin, math.cos
        else:
            sin, cos = np.sin, np.cos
        zero = 0.0 * block[0]
        xT, zT, phT, phH = self._phys(q)
        vxT, vzT, wT, wH = self._phys(qd)
        if with_hub:
            xH, zH, vxH, vzH = hub[0], hub[1], hub[2], hub[3]
        else:
            xH = zH = vxH = vzH = zero
        m = nu.tread_mass if "tread_mass" in sources else 0.0
        mw = nu.rim_mass if "rim_mass" in sources else 0.0
        a_ro = nu.runout_amplitude if "runout" in sources else 0.0
        s1 = nu.stiffness_variation_1h if "stiffness_variation" in sources else 0.0
        s2 = nu.stiffness_variation_2h if "stiffness_variation" in sources else 0.0
        R, RH = rp.radius, rp.rim_radius
        theta = Om * t  # mean wheel angle

        # Sidewall deflections (ring relative to hub) and their rates.
        d = [xT - xH, zT - zH, phT - phH]
        dd = [vxT - vxH, vzT - vzH, wT - wH]
        ks = [(rp.kx, rp.cx, rp.kx1, rp.cx1, rp.kx2, rp.cx2),
              (rp.kz, rp.cz, rp.kz1, rp.cz1, rp.kz2, rp.cz2),
              (rp.kt, rp.ct, rp.kt1, rp.ct1, rp.kt2, rp.ct2)]
        element = []
        fm_dot = []
        pot = zero
        for i, (k, c, k1, c1, k2, c2) in enumerate(ks):
            f1, f2 = fm[2 * i], fm[2 * i + 1]
            fm_dot += [-(k1 / c1) * f1 + k1 * dd[i], -(k2 / c2) * f2 + k2 * dd[i]]
            element.append(k * d[i] + c * dd[i] + f1 + f2)
            pot = pot + 0.5 * k * d[i] * d[i]
            for kk, ff in ((k1, f1), (k2, f2)):
                if kk > 0:
                    pot = pot + 0.5 * ff * ff / kk
        ex, ez, et = element
        ez_total = ez + W  # the radial sidewall carries the static load

        # Physical applied forces on [ring x, ring z, ring spin, hub spin].
        fp = [-ex, -ez_total, -et, et]
        fn = zero
        if self.road:
            kT, cT = rp.contact_stiffness, rp.contact_damping
            psi = theta + (phT if tv else zero)
            wpsi = Om + (wT if tv else zero)
            arg = psi + nu.runout_angle
            z_ro = a_ro * cos(arg)
            zd_ro = -a_ro * sin(arg) * wpsi
            eps = (s1 * cos(psi + nu.stiffness_variation_1h_angle)
                   + s2 * cos(2.0 * (psi + nu.stiffness_variation_2h_angle)))
            deps = (-s1 * sin(psi + nu.stiffness_variation_1h_angle)
                    - 2.0 * s2 * sin(2.0 * (psi + nu.stiffness_variation_2h_angle)))
            d0 = W / kT
            comp = d0 + z_ro - zT  # total contact compression
            comp_rate = zd_ro - vzT
            f_el = kT * (1.0 + eps) * comp
            fn = f_el + cT * comp_rate
            fp[1] = fp[1] + fn
            if tv:  # -dV/dphi_T - dR/dphidot_T of the contact (eq. 6.11-6.12, 6.18)
                fp[2] = fp[2] - 0.5 * kT * deps * comp * comp \
                    + fn * a_ro * sin(arg)
            dev = z_ro - zT
            pot = pot + 0.5 * kT * dev * dev

        # Mass matrix of [x_T, z_T, phi_T, phi_H] and centrifugal terms.
        mt = rp.ring_mass
        ih = rp.hub_inertia + nu.rim_mass * RH * RH  # wheel weights always on the rim
        if tv:
            psim = theta + phT + nu.tread_angle
            wm = Om + wT
        else:
            psim = theta + nu.tread_angle + zero
            wm = Om + zero
        rx, rz = -sin(psim), -cos(psim)  # outward unit vector
        tx, tz = -cos(psim), sin(psim)  # spin-direction tangent
        cpl = m * R if tv else 0.0
        Mp = [[mt + m + zero, zero, cpl * tx, zero],
              [zero, mt + m + zero, cpl * tz, zero],
              [cpl * tx, cpl * tz, rp.ring_inertia + m * R * R + zero, zero],
              [zero, zero, zero, ih + zero]]
        cen = m * R * wm * wm
        bp = [cen * rx, cen * rz, zero, zero]

        # Generalized equations M q'' = S^T (f + b).
        rhs = [fp[i] + bp[i] for i in range(4)]
        terms = self._terms
        Mq = [[zero] * n for _ in range(n)]
        Q = [zero] * n
        for i in range(4):
            for a, ca in terms[i]:
                Q[a] = Q[a] + ca * rhs[i]
                for j in range(4):
                    mij = Mp[i][j]
                    for b, cb in terms[j]:
                        Mq[a][b] = Mq[a][b] + ca * cb * mij
        qdd = _solve(Mq, Q)
        pdd = self._phys(qdd)
        # No-slip reaction of the road on the ring (tangential, +x).
        ft = zero
        if self.road:
            ft = sum(Mp[0][j] * pdd[j] for j in range(4)) - rhs[0]

        # Force of the tire on the hub: sidewall + wheel-weight centrifugal force.
        aH = pdd[3]
        if tv:
            psiw = theta + phH + nu.rim_angle
            ww = Om + wH
        else:
            psiw = theta + nu.rim_angle + zero
            ww = Om + zero
            aH = zero
        fw_x = mw * RH * (ww * ww * (-sin(psiw)) - aH * (-cos(psiw)))
        fw_z = mw * RH * (ww * ww * (-cos(psiw)) - aH * sin(psiw))
        kin = zero
        pd = [vxT, vzT, wT, wH]
        for i in range(4):
            for j in range(4):
                kin = kin + 0.5 * pd[i] * Mp[i][j] * pd[j]
        return {
            "xdot": qd + qdd + fm_dot,
            "hub_force": [ex + fw_x, ez_total + fw_z],
            "rim_force": [fw_x, fw_z],
            "hub_spin_torque": et,
            "contact_force": [ft, fn],
            "ring_state": [xT, zT, phT, phH, vxT, vzT, wT, wH],
            "kinetic": kin,
            "potential": pot,
            "deflection": d,
            "deflection_rate": dd,
            "maxwell": fm,
        }


def model1_steady_state(tire: TireParams, *, speed, tread_mass, tread_angle=0.0):
    """Closed-form steady state of Model 1 (Stutts et al.; thesis eq. 3.15-3.19).

    The literature tire of Table 3.1 on a fixed hub, no-slip on the road,
    plain springs and dampers, a mass ``tread_mass`` (kg) on the tread ring at
    ``tread_angle`` (rad), time-variant terms dropped: with q = [phi_H, phi_T,
    z_T] (this package's signs: rotations positive in the spin direction),

        M = diag(I_H, I_T + (m_T + m) R^2 + m R^2, m_T + m)
        K = [[k_th, -k_th, 0], [-k_th, k_th + R^2 k, 0], [0, 0, k + k_T]]
        C = the same with c_th, c, c_T
        Q = m R Omega^2 Re(e^{i(Omega t + a)} [0, i R, -1])

    (the thesis's thin ring has I_T = m_T R^2). The steady state is
    q = Re(q_hat e^{i Omega t}) with (K - Omega^2 M + i Omega C) q_hat = Q_hat,
    and the hub force is the sidewall's, Fx = (k + i Omega c) R phi_T,
    Fz = (k + i Omega c) z_T.

    Args:
        tire: the :class:`~nibble_drake.params.TireParams` (its ``literature`` set is used).
        speed: road speed, m/s (Omega = speed / R).
        tread_mass: kg. tread_angle: rad.

    Returns:
        dict: ``omega`` (rad/s), ``q_hat`` (complex [phi_H, phi_T, z_T]),
        ``t1h``, ``r1h`` (N), ``t1h_phase``, ``r1h_phase`` (rad, F = A cos(Omega t - phase)).
    """
    lit = tire.literature
    R, m, mt = lit.ring_radius, tread_mass, lit.ring_mass
    k, c = lit.sidewall_stiffness, lit.sidewall_damping
    kth, cth = lit.sidewall_angular_stiffness, lit.sidewall_angular_damping
    kT, cT = lit.contact_stiffness, lit.contact_damping
    om = speed / R
    M = np.diag([lit.hub_inertia, lit.ring_inertia + (mt + m) * R * R + m * R * R, mt + m])
    K = np.array([[kth, -kth, 0.0], [-kth, kth + R * R * k, 0.0], [0.0, 0.0, k + kT]])
    C = np.array([[cth, -cth, 0.0], [-cth, cth + R * R * c, 0.0], [0.0, 0.0, c + cT]])
    Q = m * R * om * om * np.exp(1j * tread_angle) * np.array([0.0, 1j * R, -1.0])
    q = np.linalg.solve(K - om * om * M + 1j * om * C, Q)
    fx = (k + 1j * om * c) * R * q[1]
    fz = (k + 1j * om * c) * q[2]
    return {"omega": om, "q_hat": q, "t1h": abs(fx), "r1h": abs(fz),
            "t1h_phase": -float(np.angle(fx)), "r1h_phase": -float(np.angle(fz))}


@TemplateSystem.define("NonuniformTire_")
def NonuniformTire_(T):
    """Scalar-type family of the nonuniform rigid-ring tire LeafSystem."""

    class Impl(LeafSystem_[T]):
        """The nonuniform rigid-ring tire (a TemplateSystem: float, AutoDiffXd, Expression).

        Input port:
            ``hub_state`` [x_H, z_H, xdot_H, zdot_H] (m, m/s): wheel-centre
            displacement from its nominal position and velocity, corner frame.

        Output ports:
            ``hub_force`` [Fx, Fz] (N): force of the tire on the hub, including
            the static load W (Fz) and the wheel weights' centrifugal force.
            ``hub_spin_torque`` [T] (N m): sidewall torque on the hub about the
            spin axis (spin direction positive).
            ``ring_state`` [x_T, z_T, phi_T, phi_H, xdot_T, zdot_T, phidot_T,
            phidot_H] (m, rad, m/s, rad/s): depends on state only.
            ``contact_force`` [Ft, Fn] (N): road on ring (Ft along +x, Fn up).
            ``hub_force_rim_mass`` [Fx, Fz] (N): the wheel weights' share.
            ``energy`` [kinetic, potential] (J): perturbation energies.
            ``sidewall`` [dx, dz, dth, dxdot, dzdot, dthdot, Fx1, Fx2, Fz1,
            Fz2, Mt1, Mt2]: deflections (m, rad), rates and Maxwell forces (N, N m).
            With ``split_contributions``: ``hub_force_tread_mass``,
            ``hub_force_runout``, ``hub_force_stiffness_variation`` (each the
            blocked force with the hub held and only that source acting) and
            ``hub_force_hub_motion`` (a uniform tire driven by the hub motion),
            all [Fx, Fz] N without the static load; to first order in the
            nonuniformities they sum with ``hub_force_rim_mass`` and W to
            ``hub_force``.
        """

        def _construct(self, tire=None, nonuniformity=None, speed=0.0, condition="road",
                       hub_spin=None, static_load=0.0, model="integration",
                       time_variant=True, split_contributions=False, converter=None):
            LeafSystem_[T].__init__(self, converter)
            tire = TireParams() if tire is None else tire
            nonuniformity = Nonuniformity() if nonuniformity is None else nonuniformity
            if hub_spin is None:
                hub_spin = "free" if condition == "road" else "driven"
            self._args = (tire, nonuniformity, speed, condition, hub_spin, static_load,
                          model, time_variant, split_contributions)
            self.model = RingModel(ring=ring_parameters(tire, model), nonuniformity=nonuniformity,
                                   speed=speed, condition=condition, hub_spin=hub_spin,
                                   static_load=static_load, time_variant=time_variant)
            self.split = bool(split_contributions)
            nb = self.model.block_size
            self._nblocks = 1 + (len(SOURCES) if self.split else 0)
            self.DeclareContinuousState(nb * self._nblocks)
            self._hub = self.DeclareVectorInputPort("hub_state", 4)
            deps = {self.xc_ticket(), self.time_ticket(),
                    self.input_port_ticket(self._hub.get_index())}
            # One evaluation of the equations per context, shared by the derivatives
            # and every output (a list: the full tire, then the blocked copies).
            self._evaluation = self.DeclareCacheEntry(
                "tire equations evaluated", ValueProducer(
                    allocate=lambda: AbstractValue.Make([]), calc=self._calc_evaluation),
                prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("hub_force", 2, self._calc_hub_force,
                                         prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("hub_spin_torque", 1, self._calc_torque,
                                         prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("ring_state", 8, self._calc_ring_state,
                                         prerequisites_of_calc={self.xc_ticket()})
            self.DeclareVectorOutputPort("contact_force", 2, self._calc_contact,
                                         prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("hub_force_rim_mass", 2, self._calc_rim,
                                         prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("energy", 2, self._calc_energy,
                                         prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("sidewall", 12, self._calc_sidewall,
                                         prerequisites_of_calc=deps)
            if self.split:
                for i, name in enumerate(SOURCES):
                    self.DeclareVectorOutputPort(
                        f"hub_force_{name}", 2,
                        lambda context, output, i=i: self._calc_copy(context, output, i),
                        prerequisites_of_calc=deps)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._args, converter=converter)

        # ------------------------------------------------------ evaluation
        def _calc_evaluation(self, context, value):
            m = self.model
            nb = m.block_size
            x = context.get_continuous_state_vector().CopyToVector()
            t = context.get_time()
            hub = self._hub.Eval(context)
            results = [m.evaluate(t, x[:nb], hub)]
            if self.split:
                for i, name in enumerate(SOURCES):
                    block = x[nb * (i + 1):nb * (i + 2)]
                    if name == "hub_motion":
                        results.append(m.evaluate(t, block, hub, sources=()))
                    else:
                        results.append(m.evaluate(t, block, None, sources=(name,),
                                                  with_hub=False))
            value.set_value(results)

        def _main(self, context):
            return self._evaluation.Eval(context)[0]

        def _copy(self, context, i):
            return self._evaluation.Eval(context)[i + 1]

        def DoCalcTimeDerivatives(self, context, derivatives):
            xdot = []
            for r in self._evaluation.Eval(context):
                xdot += list(r["xdot"])
            derivatives.get_mutable_vector().SetFromVector(np.array(xdot))

        def _calc_hub_force(self, context, output):
            output.SetFromVector(np.array(self._main(context)["hub_force"]))

        def _calc_torque(self, context, output):
            output.SetFromVector(np.array([self._main(context)["hub_spin_torque"]]))

        def _calc_ring_state(self, context, output):
            m = self.model
            x = context.get_continuous_state_vector().CopyToVector()
            q, qd = x[:m.n], x[m.n:2 * m.n]
            output.SetFromVector(np.array(m._phys(list(q)) + m._phys(list(qd))))

        def _calc_contact(self, context, output):
            output.SetFromVector(np.array(self._main(context)["contact_force"]))

        def _calc_rim(self, context, output):
            output.SetFromVector(np.array(self._main(context)["rim_force"]))

        def _calc_energy(self, context, output):
            r = self._main(context)
            output.SetFromVector(np.array([r["kinetic"], r["potential"]]))

        def _calc_sidewall(self, context, output):
            r = self._main(context)
            output.SetFromVector(np.array(list(r["deflection"]) + list(r["deflection_rate"])
                                          + list(r["maxwell"])))

        def _calc_copy(self, context, output, i):
            r = self._copy(context, i)
            f = r["hub_force"]
            output.SetFromVector(np.array([f[0], f[1] - self.model.static_load]))

    return Impl


NonuniformTire = NonuniformTire_[None]


def set_periodic_initial_state(tire_system, context):
    """Set a tire's continuous state (in its own or a Diagram's context) to the
    hub-held periodic steady state of its time-invariant twin, at the context's
    time (see :meth:`RingModel.periodic_block`)."""
    m = tire_system.model
    t0 = context.get_time()
    blocks = [m.periodic_block(t0=t0)]
    if tire_system.split:
        for name in SOURCES:
            blocks.append(np.zeros(m.block_size) if name == "hub_motion"
                          else m.periodic_block(t0=t0, sources=(name,)))
    tire_system.GetMyMutableContextFromRoot(context).SetContinuousState(np.concatenate(blocks))
"""The tire LeafSystem for float (``NonuniformTire_[AutoDiffXd]`` etc. for others)."""


def make_tire(vehicle, side="left", *, condition=None, speed=None, **options):
    """The tire of one corner of a vehicle at its operating point.

    Args:
        vehicle: :class:`~nibble_drake.params.Vehicle`.
        side: "left" or "right" (which ``operating`` nonuniformity).
        condition: "road" or "shop" (default ``vehicle.operating.condition``).
        speed: m/s (default ``vehicle.operating.speed``).
        options: passed to :class:`NonuniformTire_` (hub_spin, model, ...).

    The static load is ``suspension.corner_load`` on the road, 0 in the shop.
    """
    _check_choice("side", side, ("left", "right"))
    op = vehicle.operating
    condition = op.condition if condition is None else condition
    _check_choice("condition", condition, CONDITIONS)
    load = vehicle.suspension.corner_load if condition == "road" else 0.0
    options.setdefault("static_load", load)
    return NonuniformTire(tire=vehicle.tire, nonuniformity=getattr(op, side),
                          speed=op.speed if speed is None else speed, condition=condition,
                          **options)

