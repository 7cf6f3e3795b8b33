"""Typed parameters of a vehicle corner and its operating point.

All values are SI (m, kg, s, N, rad); the unit of each field is in its comment.
The dataclass defaults are the built-in 2004 Ford F-150 4x4 SuperCrew; the
packaged file ``vehicles/f150_2004.yaml`` repeats every value with its source
(thesis table or equation, or the reasoning where the thesis gives none), and a
test keeps the two identical.

Load files with :func:`nibble_drake.vehicle.load_vehicle`, which uses
``pydrake.common.yaml.yaml_load_typed`` so that misspelt keys are rejected and a
partial file merges over the defaults.
"""

import dataclasses as dc
import math


def _vec(*values):
    """A default_factory for a list-of-float field."""
    return dc.field(default_factory=lambda: [float(v) for v in values])


# --------------------------------------------------------------------- tire
@dc.dataclass
class SidewallElement:
    """One sidewall direction of the rigid-ring tire (thesis eq. 3.52-3.56).

    An elastic spring ``k`` and a viscous damper ``c_v`` in parallel with two
    Maxwell branches (spring ``k_i`` in series with damper ``c_i``), so
    F = k d + c_v d' + F_M1 + F_M2, dF_Mi/dt = -(k_i/c_i) F_Mi + k_i d'.
    Translational directions: N/m and N s/m; torsional: N m/rad, N m s/rad.
    """

    k: float = 1.0
    c_v: float = 0.0
    k1: float = 0.0
    c1: float = 1.0
    k2: float = 0.0
    c2: float = 1.0


@dc.dataclass
class LiteratureTireParams:
    """Table 3.1: literature tire used for tire Models 1-4 (model comparison)."""

    ring_mass: float = 7.57  # kg, m_T
    ring_radius: float = 0.272  # m, R
    ring_inertia: float = 0.408  # kg m^2, I_T
    hub_mass: float = 7.5  # kg, m_H
    hub_radius: float = 0.165  # m, R_H
    hub_inertia: float = 0.204  # kg m^2, I_H
    sidewall_stiffness: float = 1.91e6  # N/m, k
    sidewall_angular_stiffness: float = 35300.0  # N m/rad, k_theta
    contact_stiffness: float = 0.8e6  # N/m, k_T
    sidewall_damping: float = 1.91e5  # N s/m, c
    sidewall_angular_damping: float = 3530.0  # N m s/rad, c_theta
    contact_damping: float = 0.8e5  # N s/m, c_T
    camber_stiffness: float = 11460.0  # N/rad, k_c
    lateral_slip_stiffness: float = 15000.0  # N/rad, k_s
    spindle_length: float = 0.2  # m, R_s


REFERENCE_PRESSURE = 241316.5
"""Pa: the cold inflation pressure the tire data stand for, 35 psi (the thesis names none;
the 2004-era F-150's placard figure for its P-metric tires, docs/decisions.md "Inflation
pressure")."""


PRESSURE_RANGE = (0.3, 2.0)
"""Pressures a vehicle file may give, as fractions of the reference: outside, the tire is
flat or beyond its rating and no law here holds."""

PRESSURE_FITTED_RANGE = 0.3
"""|dpi| within which the pressure laws' coefficients were fitted (about +-30 % of the
nominal pressure, Besselink et al. 2010); beyond it they are extrapolated."""


@dc.dataclass
class InflationPressure:
    """Cold inflation pressure of each front tire, Pa (gauge)."""

    left: float = REFERENCE_PRESSURE  # Pa
    right: float = REFERENCE_PRESSURE  # Pa


@dc.dataclass
class TirePressureLaw:
    """Coefficients of the inflation-pressure laws (docs/decisions.md, "Inflation pressure").

    With ``dpi = (p - p0) / p0`` (p0 = ``TireParams.reference_pressure``), Magic Formula
    6.1/6.2 forms (Pacejka, *Tire and Vehicle Dynamics*, 3rd ed., 4.3.2 and 9.x; Besselink,
    Schmeitz, Pacejka 2010): the radial sidewall and contact stiffnesses (so the vertical
    stiffness Cz) scale by ``1 + pfz1 dpi``; the tangential and torsional sidewall stiffnesses
    by ``1 + pcfx3 dpi``; the cornering stiffness by ``(1 + ppy1 dpi) sin(pky4 atan(1 / (pky2
    (1 + ppy2 dpi)))) / sin(pky4 atan(1 / pky2))`` (at the nominal load); the relaxation
    length by that ratio over ``1 + pcfy3 dpi`` (sigma = K_ya / C_y); the aligning stiffness
    by the cornering ratio times sqrt(rho / rho0) (brush model, trail ~ contact length); the
    effective rolling radius by the MF-Swift law R_e = R_free - rho0 (dreff atan(breff rho /
    rho0) + freff rho / rho0), rho = Fz / Cz the loaded deflection. All dimensionless.
    """

    pfz1: float = 0.7098  # -, vertical stiffness (MF 6.1 PFZ1)
    pcfx3: float = 0.7098  # -, tangential/torsional carcass stiffness (MF-Swift 6.2 PCFX3)
    pcfy3: float = 0.7098  # -, lateral carcass stiffness (MF-Swift 6.2 PCFY3)
    ppy1: float = -0.6255  # -, cornering stiffness (MF 6.1 PPY1)
    ppy2: float = -0.06523  # -, load at the cornering-stiffness peak (MF 6.1 PPY2)
    pky2: float = 1.715  # -, MF 6.1 PKY2 (load of the cornering-stiffness peak / Fz0)
    pky4: float = 2.0005  # -, MF 6.1 PKY4 (curvature of K_ya(Fz))
    breff: float = 8.386  # -, MF-Swift BREFF (effective rolling radius)
    dreff: float = 0.25826  # -, MF-Swift DREFF
    freff: float = 0.07394  # -, MF-Swift FREFF

    def cornering_ratio(self, dpi):
        """K_ya(p) / K_ya(p0) of MF 6.1 (eq. 4.E25) at the nominal load, zero camber."""
        def k(d):
            return (1.0 + self.ppy1 * d) * math.sin(
                self.pky4 * math.atan(1.0 / (self.pky2 * (1.0 + self.ppy2 * d))))

        return k(dpi) / k(0.0)

    def deflection_ratio(self, dpi):
        """rho(p) / rho(p0), the loaded deflection at the same load: 1 / (1 + PFZ1 dpi)."""
        return 1.0 / (1.0 + self.pfz1 * dpi)

    def radius_change(self, dpi, rho0):
        """m: R_e(p) - R_e(p0) of MF-Swift's effective rolling radius, rho0 (m) the loaded
        deflection at p0: -rho0 (DREFF (atan(BREFF r) - atan(BREFF)) + FREFF (r - 1)),
        r = rho / rho0."""
        r = self.deflection_ratio(dpi)
        return -rho0 * (self.dreff * (math.atan(self.breff * r) - math.atan(self.breff))
                        + self.freff * (r - 1.0))

    def factors(self, dpi):
        """The stiffness multipliers at ``dpi``: radial, tangential, cornering, relaxation
        (sigma), aligning (dimensionless), by the laws of the class docstring."""
        corner = self.cornering_ratio(dpi)
        r = self.deflection_ratio(dpi) if 1.0 + self.pfz1 * dpi > 0 else math.nan
        return {"radial": 1.0 + self.pfz1 * dpi, "tangential": 1.0 + self.pcfx3 * dpi,
                "cornering": corner, "relaxation": corner / (1.0 + self.pcfy3 * dpi),
                "aligning": corner * math.sqrt(r) if r > 0 else math.nan}


@dc.dataclass
class TireParams:
    """Integration tire (Model 5): P275/65R18 rigid ring, Table 3.2.

    The values are those at ``reference_pressure``; ``inflation_pressure`` gives each front
    tire's pressure and :func:`nibble_drake.systems.tire.pressure.side_tire` the tire of a
    side at it (``pressure_law``).
    """

    ring_mass: float = 6.96  # kg, m_T (tread ring)
    rolling_radius: float = 0.38195  # m, R (effective rolling radius)
    ring_inertia: float = 0.739  # kg m^2, not tabulated (see vehicle file)
    hub_mass: float = 9.07  # kg, m_H (wheel/rim)
    rim_radius: float = 0.2286  # m, R_H (where wheel weights sit)
    hub_inertia: float = 0.474  # kg m^2, not tabulated (see vehicle file)
    tangential: SidewallElement = dc.field(
        default_factory=lambda: SidewallElement(
            k=264964.3334, c_v=6670.7504, k1=91588.8701, c1=24375.5594,
            k2=286308.7431, c2=7749.2858))
    radial: SidewallElement = dc.field(
        default_factory=lambda: SidewallElement(
            k=346079.9999, c_v=9995.0665, k1=288399.9994, c1=59044.2743,
            k2=288399.9989, c2=57455.4296))
    torsional: SidewallElement = dc.field(
        default_factory=lambda: SidewallElement(
            k=4045.7399, c_v=10000.0, k1=3174.4106, c1=547.1429,
            k2=2199.8953, c2=693.4091))
    contact_stiffness: float = 108593.1966  # N/m, k_T (contact patch, radial)
    contact_damping: float = 624.8562  # N s/m, c_T
    cornering_stiffness: float = 68755.0  # N/rad, C_alpha (not tabulated)
    aligning_stiffness: float = 0.0  # N m/rad, self-aligning moment per slip angle
    relaxation_length: float = 0.0  # m, lateral relaxation length sigma (0: steady F_y)
    reference_pressure: float = REFERENCE_PRESSURE  # Pa, the pressure the values above hold at
    inflation_pressure: InflationPressure = dc.field(default_factory=InflationPressure)
    pressure_law: TirePressureLaw = dc.field(default_factory=TirePressureLaw)
    literature: LiteratureTireParams = dc.field(default_factory=LiteratureTireParams)


# --------------------------------------------------------------- suspension
@dc.dataclass
class SuspensionGeometry:
    """Table 4.1 hard points, metres, each in the frame the thesis gives.

    Frames (thesis ch. 4, App. C): global G at the chassis reference midway
    between the lower-arm bushings, x forward, y outboard, z up. LA: lower-arm
    frame on its pivot axis (coincides with G at alpha_LCA = 0). UA: upper-arm
    frame on its pivot axis, origin at ``ua_origin`` in G. SP: knuckle frame at
    the lower ball joint, rotated by camber, caster and toe.
    """

    lca_ball_joint: list[float] = _vec(-0.065, 0.412, 0.0)  # LA
    uca_ball_joint: list[float] = _vec(-0.068, 0.193, 0.0)  # UA
    lca_cg: list[float] = _vec(-0.015, 0.314, 0.096)  # LA
    uca_cg: list[float] = _vec(-0.046, 0.074, 0.030)  # UA
    knuckle_upper_joint: list[float] = _vec(0.0, 0.0, 0.484)  # SP
    knuckle_tie_rod_joint: list[float] = _vec(0.131, 0.052, 0.093)  # SP
    tie_rod_inner_joint: list[float] = _vec(0.077, 0.088, 0.110)  # G
    strut_chassis_mount: list[float] = _vec(-0.057, 0.137, 0.504)  # G
    strut_lca_mount: list[float] = _vec(-0.020, 0.268, 0.023)  # LA
    knuckle_cg: list[float] = _vec(0.003, 0.025, 0.190)  # SP
    wheel_centre: list[float] = _vec(0.0, 0.061, 0.116)  # SP
    ua_origin: list[float] = _vec(-0.051, 0.099, 0.434)  # G


@dc.dataclass
class SuspensionParams:
    """Double-wishbone corner, Tables 4.1 and 4.2 (after Cherian)."""

    geometry: SuspensionGeometry = dc.field(default_factory=SuspensionGeometry)
    uca_mass: float = 3.4  # kg, M_UA
    lca_mass: float = 8.3  # kg, M_LA
    knuckle_mass: float = 21.8  # kg, M_SP
    wheel_assembly_mass: float = 52.0  # kg, M_T (tire + wheel, carried by knuckle)
    uca_inertia_xx: float = 1e-2  # kg m^2, about the pivot axis
    lca_inertia_xx: float = 9.74e-2  # kg m^2, about the pivot axis
    # kg m^2, knuckle inertia about its CG in SP: [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]
    knuckle_inertia: list[float] = _vec(0.09, 0.15, 0.09, 0.012, 3.4e-3, 4.6e-3)
    kingpin_inertia: float = 1.2  # kg m^2, I_t: tire/wheel about the kingpin axis
    spring_stiffness: float = 43300.0  # N/m, K_sp
    damper_coefficient: float = 2565.0  # N s/m, C_sp
    uca_bushing_axial_stiffness: float = 303000.0  # N/m, K_uca (fore-aft)
    lca_bushing_axial_stiffness: float = 497500.0  # N/m, K_lca (fore-aft)
    uca_bushing_axial_damping: float = 4560.0  # N s/m, C_uca
    lca_bushing_axial_damping: float = 9015.0  # N s/m, C_lca
    bushing_radial_to_axial_ratio: float = 30.0  # -, ch. 4
    radial_bushing_compliance: bool = True  # radial (y, z) bushing slides on both arms
    tie_rod_stiffness: float = 650000.0  # N/m, K_tr (axial)
    tie_rod_damping: float = 100.0  # N s/m, not tabulated (see vehicle file)
    tie_rod_free_length: float = 0.3482  # m (Table 4.2; checked at curb)
    ball_joint_stiffness: float = 2.0e7  # N/m, loop-closure penalty at upper joint
    ball_joint_damping: float = 2.0e3  # N s/m, loop-closure penalty damping
    corner_load: float = 6960.0  # N, static vertical tire load at curb
    wheel_travel_range: float = 0.05  # m, +- travel for kinematic reports
    curb_lca_angle: float = -0.0539  # rad, lower-arm angle at curb (tie-rod rule)
    corner_lateral_offset: float = 0.41  # m, vehicle centreline to corner frame


# ----------------------------------------------------------------- steering
@dc.dataclass
class SteeringParams:
    """Hydraulic rack-and-pinion steering, Table 5.1 (eq. 5.8-5.12)."""

    rack_mass: float = 5.38  # kg, M_r (rack + tie rods)
    housing_mass: float = 7.67  # kg, M_h
    housing_stiffness: float = 6.62e7  # N/m, K_h (housing-to-chassis bushing)
    housing_damping: float = 0.6  # N s/m, C_h (printed N s/rad)
    sw_inertia: float = 0.06  # kg m^2, I_sw (steering wheel + column)
    pinion_inertia: float = 1e-5  # kg m^2, I_p
    pinion_radius: float = 7.957e-3  # m, r_p
    rack_travel_per_rev: float = 0.050  # m, R_t
    column_mount_stiffness: float = 2.0  # N m/rad, K_b2
    column_bearing_damping: float = 0.3143  # N m s/rad, C_b2 (fitted residual)
    hydraulic_damping: float = 2000.0  # N s/m, C_d (rack-housing)
    torsion_bar_stiffness: float = 203.4  # N m/rad, K_tbar
    assist_rate: float = 108.28  # N/rad, B (rack force per torsion-bar angle)
    column_damping: float = 0.2  # N m s/rad, C_sc
    torsion_bar_damping: float = 0.08  # N m s/rad, C_tbar
    other_side_stiffness: float = 0.0  # N/m, rack held by the far tie rod (corner model)


# ----------------------------------------------------------------- friction
@dc.dataclass
class ThesisFrictionParams:
    """The thesis's compliant stick-slip friction (ch. 5, eq. 5.6-5.7).

    Rack-housing: one Jenkins element (stiffness, breakaway). Rack-pinion: a Jenkins
    element on the steering wheel (eq. 5.11) of stiffness k_mesh2 = (2 pi f_n)^2 I_sw
    (eq. 5.7), f_n from eq. 5.6 at the tie-rod force amplitude F_TR, which is
    ``force_amplitude`` ("parameter") or estimated from the tie-rod force ("estimator").
    """

    rack_housing_stiffness: float = 40671.0  # N/m, K_mesh (sticking rack-housing)
    rack_housing_breakaway: float = 44.48  # N, f_r (10 lbf)
    rack_pinion_breakaway: float = 0.452  # N m, f_sc
    apply_rack_pinion_breakaway: bool = False  # slip the eq. 5.7 element at f_sc?
    empirical_f0_hz: float = 21.286  # Hz, eq. 5.6 prefactor
    empirical_decay_per_lbf: float = 0.0281  # 1/lbf, eq. 5.6 exponent
    amplitude_source: str = "estimator"  # "parameter" or "estimator"
    force_amplitude: float = 66.723  # N, F_TR when amplitude_source is "parameter"
    estimator_time_constant: float = 0.3  # s, running-mean filters of the estimator
    smoothing_exponent: float = 8.0  # -, Bouc-Wen n of the smoothed sliders
    total_column_damping: float = 0.89  # N m s/rad, T5.1 C_b2 (column damping incl. friction)


@dc.dataclass
class IwanFrictionParams:
    """Pre-sliding Iwan element (a bank of smoothed Jenkins elements).

    ``form`` "discrete": Jenkins elements of stiffness ``element_stiffness`` slipping at
    displacements ``element_slip`` (a nonparametric slip density, the pre-sliding core of
    the Maxwell-slip / GMS model), scaled so that their stiffnesses sum to ``stiffness``
    and their slip forces to ``breakaway``; "segalman": Segalman's four parameters
    (``stiffness``, ``breakaway``, density exponent ``chi``, macroslip share ``beta``)
    cut into ``n_elements`` elements. ``residual_stiffness`` is a linear
    spring in parallel (stiffness left in gross sliding). Elements are Bouc-Wen smoothed
    (exponent ``smoothing_exponent``), no events. Units follow the contact: N m/rad, rad,
    N m at "mesh" (the thesis's rack-pinion place, on the steering wheel, eq. 5.11);
    N/m, m, N at "rack_housing".
    """

    location: str = "mesh"  # "mesh" or "rack_housing"
    form: str = "discrete"  # "discrete" or "segalman"
    # rad (or m): the log grid geomspace(1e-4, 4e-3, 6) of the fit
    element_slip: list[float] = _vec(0.0001, 0.000209128, 0.000437345, 0.00091461, 0.0019127,
                                     0.004)
    # N m/rad (or N/m), fitted: see the vehicle file
    element_stiffness: list[float] = _vec(463.19, 56.75, 276.26, 143.17, 83.31, 32.14)
    residual_stiffness: float = 224.61  # N m/rad or N/m, parallel linear spring
    stiffness: float = 1054.82  # N m/rad or N/m, K_T: stuck stiffness of the slipping part
    breakaway: float = 0.59786  # N m or N, F_S: sum of the elements' slip forces
    chi: float = 0.31  # -, slip-density exponent, -1 < chi < 1 (segalman)
    beta: float = 0.0  # -, macroslip share (segalman)
    n_elements: int = 12  # - (segalman)
    smoothing_exponent: float = 3.0  # -, Bouc-Wen n
    rack_housing_stiffness: float = 40671.0  # N/m, stuck rack-housing element
    rack_housing_breakaway: float = 44.48  # N


@dc.dataclass
class FrictionParams:
    """Which friction model the steering uses, and each model's parameters."""

    model: str = "iwan"  # "iwan" (default, physical), "thesis", "linear"
    thesis: ThesisFrictionParams = dc.field(default_factory=ThesisFrictionParams)
    iwan: IwanFrictionParams = dc.field(default_factory=IwanFrictionParams)


# ------------------------------------------------------------------ sensors
@dc.dataclass
class SensorParams:
    """Instrumentation of Appendix D (Ayglon): 0-50 Hz sensors, dSPACE DAQ."""

    bandwidth_hz: float = 50.0  # Hz, low-pass cut-off (-3 dB, Butterworth assumed)
    accelerometer_filter_order: int = 2  # -, 2nd-order low pass
    gyro_filter_order: int = 3  # -, 3rd-order low pass
    strain_gauge_filter_order: int = 2  # -, assumed like the accelerometers
    strain_gauge_gain: float = 1.0  # -, calibration gain of the tie-rod gauges
    sample_rate_hz: float = 1000.0  # Hz, MicroAutoBox logging rate (assumed)
    accel_noise_rms: float = 0.05  # m/s^2
    gyro_noise_rms: float = 0.002  # rad/s
    sw_accel_noise_rms: float = 0.1  # rad/s^2
    force_noise_rms: float = 2.0  # N


# -------------------------------------------------------- operating point
@dc.dataclass
class Nonuniformity:
    """Nonuniformity of one tire/wheel assembly.

    Angles are measured in the wheel's spin direction from the contact point
    at t = 0.
    """

    rim_mass: float = 0.0  # kg, wheel weight at the rim radius R_H
    rim_angle: float = 0.0  # rad
    tread_mass: float = 0.0  # kg, imbalance mass on the tread ring (thesis m)
    tread_angle: float = 0.0  # rad
    runout_amplitude: float = 0.0  # m, first-harmonic radial run-out A_R
    runout_angle: float = 0.0  # rad, alpha_RO
    stiffness_variation_1h: float = 0.0  # -, first-harmonic radial stiffness ratio
    stiffness_variation_1h_angle: float = 0.0  # rad
    stiffness_variation_2h: float = 0.0  # -, second-harmonic radial stiffness ratio
    stiffness_variation_2h_angle: float = 0.0  # rad


@dc.dataclass
class ForceVariationHarmonic:
    """One harmonic of a High Speed Uniformity (HSU) result, at its reference speed.

    The hub force is ``amplitude * scale(Omega) * cos(order * Omega t - phase)``
    along ``direction``; ``source`` says how it scales with speed (see
    :mod:`nibble_drake.systems.force_variation`).
    """

    direction: str = "radial"  # "radial" (Fz, up) or "tangential" (Fx, forward)
    order: int = 1  # wheel order (1 = T1H/R1H, 2 = T2H/R2H)
    amplitude: float = 0.0  # N, at the reference speed
    phase: float = 0.0  # rad
    source: str = "fixed"  # "imbalance" (~Omega^2), "runout", "stiffness", "fixed"


@dc.dataclass
class HsuResults:
    """HSU machine results of one tire: force-variation harmonics at a reference speed."""

    reference_speed: float = 33.528  # m/s, drum surface speed of the measurement
    harmonics: list[ForceVariationHarmonic] = dc.field(default_factory=list)


@dc.dataclass
class OperatingPoint:
    """Straight running at constant speed, with each wheel's nonuniformity."""

    speed: float = 33.528  # m/s (75 mph)
    condition: str = "road"  # "road" (contact patch) or "shop" (on stands)
    left: Nonuniformity = dc.field(
        default_factory=lambda: Nonuniformity(rim_mass=0.028))
    right: Nonuniformity = dc.field(default_factory=Nonuniformity)


# ------------------------------------------------------------------ vehicle
@dc.dataclass
class Vehicle:
    """A vehicle's front corner(s): every parameter the models read."""

    name: str = "2004 Ford F-150 4x4 SuperCrew"
    tire: TireParams = dc.field(default_factory=TireParams)
    suspension: SuspensionParams = dc.field(default_factory=SuspensionParams)
    steering: SteeringParams = dc.field(default_factory=SteeringParams)
    friction: FrictionParams = dc.field(default_factory=FrictionParams)
    sensors: SensorParams = dc.field(default_factory=SensorParams)
    operating: OperatingPoint = dc.field(default_factory=OperatingPoint)
