"""The lateral tire force at the contact point, its relaxation and the aligning moment.

Helpers of the calc methods of :class:`~nibble_drake.systems.suspension.loads.SuspensionLoads`,
written on numpy arrays of any of its scalar types (float, AutoDiffXd, Expression).
``consts`` is the loads system's constants dict (``_loads_constants``), ``corner`` one
corner's description (built by ``add_suspension``), ``R, p, w`` the knuckle's rotation,
position and angular velocity in world.

Without relaxation (``relaxation_length`` 0, the thesis's eq. 4.25) ``F_y = -C_alpha psi``,
psi the toe-in. With a relaxation length sigma > 0 the force is the standard first-order
(stretched-string) one, ``(sigma / V) dF_y/dt + F_y = -C_alpha (psi + v_cp / V)``, written
for any speed V >= 0 with one continuous state per corner, the lag
``w = (F_y + C_alpha psi) sigma / C_alpha`` (m, 0 in every static state):
``dw/dt = sigma dpsi/dt - v_cp - (V / sigma) w``. Standing (V = 0) it is a lateral spring
C_alpha / sigma on the contact point. The aligning moment ``K_M`` acts on the same lagged
slip ``-F_y / C_alpha`` (on the toe when C_alpha is 0).

Units: N, N m, m, m/s, rad, rad/s; F_y and v_cp along the corner's y axis (outboard +).
"""

import numpy as np


def relaxes(consts):
    """Whether the lateral force lags (relaxation length and cornering stiffness > 0)."""
    return consts["relaxation_length"] > 0 and consts["cornering_stiffness"] > 0


def contact_point_K(consts, corner, R, p):
    """The contact point (``rolling_radius`` below the wheel centre) in the knuckle frame (m)."""
    wc = p + R @ corner["wheel_centre_K"]
    cp = wc - np.array([0.0, 0.0, consts["rolling_radius"]])
    return R.T @ (cp - p)


def lateral_force(consts, toe, lag=None):
    """F_y (N) of a toe-in ``toe`` (rad), plus the relaxation lag's share (``lag``, m)."""
    fy = -consts["cornering_stiffness"] * toe
    if lag is not None:
        fy = fy + consts["cornering_stiffness"] / consts["relaxation_length"] * lag
    return fy


def toe_rate(corner, R, w):
    """Rate of the toe-in (rad/s) from the knuckle's angular velocity ``w`` (world)."""
    a = corner["S"] @ (R @ corner["spin_axis_K"])
    wa = corner["S"] @ w  # the corner frame is a reflection at most: w x a mirrors
    rot = corner["sign"] * np.array([wa[1] * a[2] - wa[2] * a[1], wa[2] * a[0] - wa[0] * a[2],
                                     wa[0] * a[1] - wa[1] * a[0]])
    return (a[1] * rot[0] - a[0] * rot[1]) / (a[0] * a[0] + a[1] * a[1])


def lag_rate(consts, dtoe, v_cp, lag):
    """dw/dt (m/s) of the relaxation lag ``lag`` (m) from the toe rate ``dtoe`` (rad/s) and
    the contact point's lateral velocity ``v_cp`` (m/s)."""
    sigma, speed = consts["relaxation_length"], consts["speed"]
    return sigma * dtoe - v_cp - speed / sigma * lag


def contact_loads(consts, corner, fy, toe):
    """(aligning moment, lateral force) at the contact point, world axes (N m, N)."""
    f_lat = corner["S"] @ np.array([0.0 * fy, fy, 0.0 * fy])
    slip = (-fy / consts["cornering_stiffness"] if consts["cornering_stiffness"] > 0
            else toe)  # the (lagged) slip the force answers to
    m_al = np.array([0.0 * toe, 0.0 * toe, corner["sign"] * consts["aligning_stiffness"] * slip])
    return m_al, f_lat
