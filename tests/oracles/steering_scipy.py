"""Independent plain-scipy oracle of the steering equations (thesis eq. 5.8-5.12).

Written from the thesis's equations as transcribed in ``parameters.md`` (Table 5.1,
eq. 5.8-5.12) and the vehicle parameters only; it does not use the toolkit's
steering or friction systems. Coordinates (SI): x rack (m), y rack housing (m),
theta_sw steering wheel (rad); the pinion angle is eliminated by the ideal mesh
r_p theta_p = x, which folds the pinion inertia into the rack as I_p / r_p^2 and
the mesh force F_p out of the equations:

    (M_r + I_p/r_p^2) x'' = F_tr - f_rh - C_d (x' - y') - B (th - x/r_p)
                            + [C_tbar (th' - x'/r_p) + K_tbar (th - x/r_p)] / r_p
    M_h y''  = f_rh + C_d (x' - y') + B (th - x/r_p) - K_h y - C_h y'
    I_sw th'' = C_tbar (x'/r_p - th') + K_tbar (x/r_p - th) - K_b2 th - C_b2 th' - f_rp

The column structural damping C_sc (Table 5.1, "other sources") is not in eq. 5.8-5.12
as transcribed; docs/decisions.md ("Table 5.1 readings") lumps it with C_tbar across the
torsion bar, so here C_tbar above stands for C_tbar + C_sc (the default
``c_sc_on="twist"``). ``c_sc_on="wheel"`` puts it on th' instead (that reading shifts the
wheel mode's damping and fails the cross-check, which shows the check can tell them apart).

Friction, "linear" case: both compliant friction contacts stuck, i.e. springs:
f_rh = k_rh (x - y) (rack-housing, N) and f_rp = k_rp th (rack-pinion element on the
wheel/column side, eq. 5.11, N m). With a finite breakaway a contact is one
elastic-perfectly plastic (Jenkins) element, spring k in series with a Coulomb slider of
breakaway F_s, regularised as a Bouc-Wen element of exponent n (this oracle's own form;
in the thesis case the rack-housing force stays far below f_r, so the form does not
matter there):

    f = k z,   z' = v (1 - H(v f) |f / F_s|^n)

(H the unit step: the slider creeps only while the element is loaded towards F_s).
"""

import dataclasses as dc
import math
import time

import numpy as np
from scipy.integrate import solve_ivp


@dc.dataclass
class OracleParams:
    """Steering parameters (SI) the oracle needs, taken from a vehicle."""

    m_r: float  # kg, rack + tie rods
    m_h: float  # kg, rack housing
    k_h: float  # N/m, housing bushing
    c_h: float  # N s/m
    i_sw: float  # kg m^2
    i_p: float  # kg m^2
    r_p: float  # m
    k_b2: float  # N m/rad
    c_b2: float  # N m s/rad
    c_d: float  # N s/m
    k_tbar: float  # N m/rad
    b: float  # N/rad, power-assist rate
    c_sc: float  # N m s/rad
    c_tbar: float  # N m s/rad
    k_rh: float  # N/m, rack-housing friction element's stiffness
    k_rp: float  # N m/rad, rack-pinion friction element's stiffness (on the wheel)
    f_rh: float = math.inf  # N, rack-housing breakaway (inf: stuck)
    f_rp: float = math.inf  # N m, rack-pinion breakaway (inf: stuck)
    n: float = 8.0  # -, Bouc-Wen exponent of the regularised sliders
    c_sc_on: str = "twist"  # where C_sc acts: "twist" (with C_tbar) or "wheel" (th')

    @classmethod
    def from_vehicle(cls, vehicle, *, k_rh, k_rp, f_rh=math.inf, f_rp=math.inf, n=8.0,
                     c_sc_on="twist"):
        s = vehicle.steering
        return cls(m_r=s.rack_mass, m_h=s.housing_mass, k_h=s.housing_stiffness,
                   c_h=s.housing_damping, i_sw=s.sw_inertia, i_p=s.pinion_inertia,
                   r_p=s.pinion_radius, k_b2=s.column_mount_stiffness,
                   c_b2=s.column_bearing_damping, c_d=s.hydraulic_damping,
                   k_tbar=s.torsion_bar_stiffness, b=s.assist_rate, c_sc=s.column_damping,
                   c_tbar=s.torsion_bar_damping, k_rh=k_rh, k_rp=k_rp, f_rh=f_rh, f_rp=f_rp,
                   n=n, c_sc_on=c_sc_on)


def _bouc_wen_rate(v, f, fs, n):
    """dz/dt of a regularised Jenkins element: v (1 - |f/F_s|^n) when loading, v when unloading."""
    if not math.isfinite(fs):
        return v
    loading = 1.0 if v * f > 0 else 0.0
    return v * (1.0 - loading * abs(f / fs) ** n)


def rhs(p: OracleParams, force):
    """The state derivative f(t, s) for s = [x, y, th, x', y', th', z_rh, z_rp]; force(t) in N."""
    m_eff = p.m_r + p.i_p / p.r_p**2
    c_twist = p.c_tbar + (p.c_sc if p.c_sc_on == "twist" else 0.0)
    c_wheel = p.c_b2 + (p.c_sc if p.c_sc_on == "wheel" else 0.0)

    def f(t, s):
        x, y, th, vx, vy, w, z_rh, z_rp = s
        f_rh = p.k_rh * z_rh
        f_rp = p.k_rp * z_rp
        twist = th - x / p.r_p
        twist_rate = w - vx / p.r_p
        hyd = p.c_d * (vx - vy)
        assist = p.b * twist
        tbar = p.k_tbar * twist + c_twist * twist_rate
        ax = (force(t) - f_rh - hyd - assist + tbar / p.r_p) / m_eff
        ay = (f_rh + hyd + assist - p.k_h * y - p.c_h * vy) / p.m_h
        aw = (-tbar - p.k_b2 * th - c_wheel * w - f_rp) / p.i_sw
        return [vx, vy, w, ax, ay, aw,
                _bouc_wen_rate(vx - vy, f_rh, p.f_rh, p.n),
                _bouc_wen_rate(w, f_rp, p.f_rp, p.n)]

    return f


def state_matrix(p: OracleParams):
    """A of the stuck (linear) model, s' = A s + b F_tr, by exact differentiation."""
    g = rhs(p, lambda t: 0.0)
    a = np.zeros((8, 8))
    for j in range(8):
        e = np.zeros(8)
        e[j] = 1.0
        a[:, j] = np.array(g(0.0, e)) - np.array(g(0.0, np.zeros(8)))
    return a


def sine_response(p: OracleParams, *, amplitude_n, frequency_hz, duration_s, t_eval=None,
                  rtol=1e-10, atol=1e-13):
    """Integrate from rest under F_tr = F_a sin(2 pi f t) with scipy Radau.

    Returns:
        dict: "t", "x", "y", "theta_sw", "rack_rate", "housing_rate", "sw_rate",
        "sw_angular_acceleration" (rad/s^2, from the equations at each t), "wall_s",
        "cpu_s" (s), "nfev".
    """
    w0 = 2 * math.pi * frequency_hz

    def force(t):
        return amplitude_n * math.sin(w0 * t)

    f = rhs(p, force)
    start, c0 = time.perf_counter(), time.process_time()
    sol = solve_ivp(f, (0.0, duration_s), np.zeros(8), method="Radau", rtol=rtol, atol=atol,
                    t_eval=t_eval, dense_output=False)
    wall, cpu = time.perf_counter() - start, time.process_time() - c0
    if not sol.success:
        raise RuntimeError(f"oracle: solve_ivp failed: {sol.message}")
    acc = np.array([f(t, s)[5] for t, s in zip(sol.t, sol.y.T, strict=True)])
    return {"t": sol.t, "x": sol.y[0], "y": sol.y[1], "theta_sw": sol.y[2],
            "rack_rate": sol.y[3], "housing_rate": sol.y[4], "sw_rate": sol.y[5],
            "sw_angular_acceleration": acc, "wall_s": wall, "cpu_s": cpu,
            "nfev": int(sol.nfev)}


def linear_case(vehicle):
    """Oracle parameters of the "linear" friction case: each contact its stuck spring.

    Rack-housing: the stuck rack-housing element's stiffness (N/m); rack-pinion (on the
    wheel): the Iwan element's total stuck stiffness plus its parallel residual spring
    (N m/rad). These are the vehicle file's values, not the toolkit's code.
    """
    iw = vehicle.friction.iwan
    return OracleParams.from_vehicle(vehicle, k_rh=iw.rack_housing_stiffness,
                                     k_rp=iw.stiffness + iw.residual_stiffness)


def thesis_case(vehicle, *, force_amplitude_n):
    """Oracle parameters of the "thesis" friction at a known tie-rod force amplitude (N).

    From docs/decisions.md ("The thesis friction option") and the vehicle file: the
    rack-pinion element on the wheel is a spring k_mesh2 = (2 pi f_n)^2 I_sw with
    f_n = f0 exp(-a F_TR[lbf]) (eq. 5.6, 5.7), its breakaway not applied by default; the
    rack-housing contact is a Jenkins element (K_mesh, f_r) regularised with the vehicle
    file's Bouc-Wen exponent; the wheel keeps the total viscous column damping (the
    element is lossless).
    """
    th = vehicle.friction.thesis
    f_lbf = force_amplitude_n / 4.4482216152605
    f_n = th.empirical_f0_hz * math.exp(-th.empirical_decay_per_lbf * f_lbf)
    k_rp = (2 * math.pi * f_n) ** 2 * vehicle.steering.sw_inertia
    p = OracleParams.from_vehicle(
        vehicle, k_rh=th.rack_housing_stiffness, k_rp=k_rp, f_rh=th.rack_housing_breakaway,
        f_rp=th.rack_pinion_breakaway if th.apply_rack_pinion_breakaway else math.inf,
        n=th.smoothing_exponent)
    return dc.replace(p, c_b2=th.total_column_damping)
