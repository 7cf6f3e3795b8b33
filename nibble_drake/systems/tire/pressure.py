"""Inflation pressure: what a front tire's pressure changes, by documented laws.

The tire parameters of the vehicle file (:class:`~nibble_drake.params.TireParams`) hold at
``tire.reference_pressure`` p0 (35 psi, the F-150's placard figure: the thesis names none).
Each front tire has its own pressure (``tire.inflation_pressure.left/right``, Pa) and
:func:`side_tire` gives the tire of a side at it: with ``dpi = (p - p0) / p0`` and the
coefficients ``tire.pressure_law`` (:class:`~nibble_drake.params.TirePressureLaw`), in the
Magic Formula 6.1/6.2 and MF-Swift forms (Pacejka, *Tire and Vehicle Dynamics*, 3rd ed.,
sec. 4.3.2 and ch. 9; Besselink, Schmeitz and Pacejka, VSD 48 suppl., 2010):

- radial sidewall (``radial.k``, ``k1``, ``k2``) and contact (``contact_stiffness``)
  stiffness x ``1 + PFZ1 dpi``: the rigid ring's vertical stiffness, those two in series,
  follows MF 6.1's ``Cz = Cz0 (1 + PFZ1 dpi)`` exactly;
- tangential and torsional sidewall stiffness x ``1 + PCFX3 dpi`` (MF-Swift 6.2's
  longitudinal carcass stiffness; the torsional one of the ring is the tangential one at
  the ring radius);
- cornering stiffness x :func:`cornering_stiffness_ratio` (MF 6.1 K_ya at the nominal load:
  ``(1 + PPY1 dpi) sin(PKY4 atan(1 / (PKY2 (1 + PPY2 dpi))))`` over its value at dpi = 0);
- relaxation length x that ratio / ``(1 + PCFY3 dpi)`` (MF-Swift: sigma = K_ya / C_y, C_y
  the lateral carcass stiffness);
- aligning stiffness x the cornering ratio x ``sqrt(rho / rho0)`` (brush model: the
  pneumatic trail is a third of the contact half-length, which grows as sqrt of the
  deflection);
- effective rolling radius by MF-Swift's law on the loaded deflection ``rho = Fz / Cz``:
  ``R_e = R_free - rho0 (DREFF atan(BREFF rho / rho0) + FREFF rho / rho0)``, so
  ``R_e(p) - R_e(p0) = -rho0 (DREFF (atan(BREFF r) - atan(BREFF)) + FREFF (r - 1))`` with
  ``r = rho / rho0 = 1 / (1 + PFZ1 dpi)`` and ``rho0 = W / Cz0``, W the corner load and Cz0
  the ring model's own vertical stiffness (so the deflection the law reads is the one the
  model carries).

Dampers, masses, inertias, the rim radius and the free radius are kept. At the reference
pressure the tire is returned unchanged (the published vehicle, bit for bit).

Units: Pa, m, N/m, N/rad, N m/rad; dimensionless ratios. Imports only the foundation
modules (``errors``, ``params``).
"""

import dataclasses as dc
import math

from nibble_drake.errors import InputError
from nibble_drake.params import PRESSURE_FITTED_RANGE, PRESSURE_RANGE

SIDES = ("left", "right")
FITTED_RANGE = PRESSURE_FITTED_RANGE
MIN_RATIO, MAX_RATIO = PRESSURE_RANGE


def pressure_deviation(tire, pressure):
    """dpi = (p - p0) / p0 of ``pressure`` (Pa) against ``tire.reference_pressure``."""
    return (float(pressure) - tire.reference_pressure) / tire.reference_pressure


def vertical_stiffness(tire):
    """N/m: the rigid ring's static vertical stiffness, radial sidewall in series with the
    contact patch, k_z k_T / (k_z + k_T)."""
    kz, kt = tire.radial.k, tire.contact_stiffness
    return kz * kt / (kz + kt)


def cornering_stiffness_ratio(law, dpi):
    """K_ya(p) / K_ya(p0) of MF 6.1 (eq. 4.E25) at the nominal load and zero camber."""
    return law.cornering_ratio(dpi)


def rolling_radius_change(tire, dpi, load):
    """m: R_e(p) - R_e(p0) by MF-Swift's effective-rolling-radius law (module doc) at the
    vertical load ``load`` (N); negative below the reference pressure."""
    return tire.pressure_law.radius_change(dpi, load / vertical_stiffness(tire))


def factors(tire, pressure, load):
    """The multipliers the laws give at ``pressure`` (Pa) and ``load`` (N): a dict with
    ``dpi``, ``radial``, ``tangential``, ``cornering``, ``relaxation``, ``aligning``
    (dimensionless), ``rolling_radius_change_m`` and ``deflection_m`` (W / Cz at p, m)."""
    law = tire.pressure_law
    dpi = pressure_deviation(tire, pressure)
    out = {"dpi": dpi, **law.factors(dpi)}
    out["rolling_radius_change_m"] = rolling_radius_change(tire, dpi, load)
    out["deflection_m"] = law.deflection_ratio(dpi) * load / vertical_stiffness(tire)
    return out


def tire_at_pressure(tire, pressure, *, load):
    """The tire ``tire`` (values at its reference pressure) at ``pressure`` Pa under the
    vertical load ``load`` N (for the rolling radius): a new
    :class:`~nibble_drake.params.TireParams` whose reference and both inflation pressures
    are ``pressure``; ``tire`` itself (unchanged) at the reference pressure."""
    pressure = float(pressure)
    if pressure == tire.reference_pressure:
        return tire
    p0 = tire.reference_pressure
    if not (math.isfinite(pressure) and MIN_RATIO * p0 <= pressure <= MAX_RATIO * p0):
        raise InputError(f"pressure: expected {MIN_RATIO:g}-{MAX_RATIO:g} x the reference "
                         f"{p0:g} Pa, got {pressure:g} Pa")
    f = factors(tire, pressure, load)
    bad = [k for k in ("radial", "tangential", "cornering", "relaxation") if not f[k] > 0]
    if bad:
        raise InputError(f"tire.pressure_law: the {bad[0]} factor at {pressure:g} Pa is "
                         f"{f[bad[0]]:.3g} (expected > 0)")

    def scaled(element, g):
        return dc.replace(element, k=element.k * g, k1=element.k1 * g, k2=element.k2 * g)

    return dc.replace(
        tire,
        radial=scaled(tire.radial, f["radial"]),
        contact_stiffness=tire.contact_stiffness * f["radial"],
        tangential=scaled(tire.tangential, f["tangential"]),
        torsional=scaled(tire.torsional, f["tangential"]),
        cornering_stiffness=tire.cornering_stiffness * f["cornering"],
        relaxation_length=tire.relaxation_length * f["relaxation"],
        aligning_stiffness=tire.aligning_stiffness * f["aligning"],
        rolling_radius=tire.rolling_radius + f["rolling_radius_change_m"],
        reference_pressure=pressure,
        inflation_pressure=dc.replace(tire.inflation_pressure, left=pressure, right=pressure))


def _check_side(side):
    if side not in SIDES:
        raise InputError(f"side: expected left or right, got {side!r}")


def side_tire(vehicle, side):
    """The tire of ``side`` ("left"/"right") of ``vehicle`` at its inflation pressure
    (``vehicle.tire`` itself when that is the reference pressure), under the corner load."""
    _check_side(side)
    return tire_at_pressure(vehicle.tire, getattr(vehicle.tire.inflation_pressure, side),
                            load=vehicle.suspension.corner_load)


def rolling_radius(vehicle, side, condition="road"):
    """m: the radius that turns ``side``'s wheel at the vehicle's speed: on the road the
    effective rolling radius of its tire at its pressure; in the shop (on jack stands, no
    contact) the reference tire's, whatever the pressure (the driveline turns both wheels at
    the rate of the target speed, App. D)."""
    if condition == "shop":
        return vehicle.tire.rolling_radius
    return side_tire(vehicle, side).rolling_radius


def wheel_speed(vehicle, side, speed, condition="road"):
    """rad/s: the angular speed of ``side``'s wheel at ``speed`` m/s, v / R (``rolling_radius``)."""
    return float(speed) / rolling_radius(vehicle, side, condition)


def wheel_hz(vehicle, side, speed, condition="road"):
    """Hz: the first wheel order of ``side`` at ``speed`` m/s, v / (2 pi R)."""
    return wheel_speed(vehicle, side, speed, condition) / (2.0 * math.pi)


def beat_hz(vehicle, speed, condition="road"):
    """Hz: |f_left - f_right|, the rate at which the two first orders drift in phase."""
    return abs(wheel_hz(vehicle, "left", speed, condition)
               - wheel_hz(vehicle, "right", speed, condition))


def pressures_differ(vehicle, condition="road"):
    """True when the two front wheels turn at different rates (on the road: their tires'
    pressures, so their rolling radii, differ; never in the shop)."""
    return rolling_radius(vehicle, "left", condition) != rolling_radius(vehicle, "right",
                                                                         condition)
