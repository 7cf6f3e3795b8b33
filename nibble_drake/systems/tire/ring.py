"""The rigid-ring tire's equations, independent of Drake's system machinery.

Holds the parameter sets the equations read (:class:`RingParameters`,
:func:`ring_parameters`: the thesis's Table 3.2 integration tire or the Table 3.1
literature tire), :class:`RingModel` (one state block's time derivative and physical
outputs, its periodic steady state) and the closed-form Model 1 steady state
(:func:`model1_steady_state`). The coordinates, contact, sidewall and nonuniformities are
described in :mod:`nibble_drake.systems.tire`. Python scalars throughout, so that the
same code runs on float, AutoDiffXd and symbolic Expression.

Units: SI (m, rad, kg, N, N m, s); sidewall N/m, N s/m (torsional N m/rad, N m s/rad).
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake.errors import InputError
from nibble_drake.params import TireParams

CONDITIONS = ("road", "shop")
HUB_SPINS = ("free", "driven")
MODELS = ("integration", "model1")
ALL_SOURCES = ("rim_mass", "tread_mass", "runout", "stiffness_variation")
"""The nonuniformities a tire block can carry."""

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
    derivative and every physical output. The TemplateSystem
    :class:`~nibble_drake.systems.tire.NonuniformTire_` calls it once for the full tire
    and once per blocked-force copy.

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
