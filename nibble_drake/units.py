"""Unit conversions at the edges of the toolkit.

Everything inside nibble_drake is SI (m, kg, s, N, rad). Engineers speak mph,
km/h, lbf, grams and degrees; those units appear only in command-line options
and report keys, always with the unit in the name (``--speed-mph``,
``--imbalance-g``, ``sw_accel_order1_dps2``). This module is the one place
where the conversion factors live.
"""

import math

MPH_TO_MPS = 0.44704
"""1 mile per hour in m/s (exact, international mile)."""

KMH_TO_MPS = 1.0 / 3.6
"""1 km/h in m/s."""

LBF_TO_N = 4.4482216152605
"""1 pound-force in newtons (exact definition, standard gravity)."""

G_TO_KG = 1e-3
"""1 gram in kilograms."""

MM_TO_M = 1e-3
"""1 millimetre in metres."""

DEG_TO_RAD = math.pi / 180.0
"""1 degree in radians."""


def mph_to_mps(v_mph):
    """Speed in mph to m/s."""
    return v_mph * MPH_TO_MPS


def mps_to_mph(v_mps):
    """Speed in m/s to mph."""
    return v_mps / MPH_TO_MPS


def kmh_to_mps(v_kmh):
    """Speed in km/h to m/s."""
    return v_kmh * KMH_TO_MPS


def mps_to_kmh(v_mps):
    """Speed in m/s to km/h."""
    return v_mps / KMH_TO_MPS


def lbf_to_n(f_lbf):
    """Force in lbf to N."""
    return f_lbf * LBF_TO_N


def n_to_lbf(f_n):
    """Force in N to lbf."""
    return f_n / LBF_TO_N


def g_to_kg(m_g):
    """Mass in grams to kg."""
    return m_g * G_TO_KG


def kg_to_g(m_kg):
    """Mass in kg to grams."""
    return m_kg / G_TO_KG


def deg_to_rad(a_deg):
    """Angle (or rate, or acceleration) in degrees to radians."""
    return a_deg * DEG_TO_RAD


def rad_to_deg(a_rad):
    """Angle (or rate, or acceleration) in radians to degrees."""
    return a_rad / DEG_TO_RAD


def kpa_to_pa(p_kpa):
    """Pressure in kPa to Pa."""
    return p_kpa * 1e3


def pa_to_kpa(p_pa):
    """Pressure in Pa to kPa."""
    return p_pa / 1e3


def wheel_frequency_hz(speed_mps, rolling_radius_m):
    """First wheel-order frequency (Hz) at a road speed, for a rolling radius.

    Args:
        speed_mps: vehicle speed, m/s.
        rolling_radius_m: effective rolling radius, m.
    """
    return speed_mps / (2.0 * math.pi * rolling_radius_m)
