"""Kinematics of one double-wishbone corner: its rigid configuration and alignment.

Holds the corner conventions (:data:`SIDES`, the left/right reflection :data:`MIRROR`,
:data:`GRAVITY`), :class:`CornerKinematics` and :func:`kinematic_configuration` (the
rigid-arm configuration at a given lower-arm angle, thesis App. C eqs. 4.21-4.23) and
:func:`alignment` (camber, caster, kingpin inclination, toe, scrub radius and mechanical
trail of a corner from its points). Plain numpy on floats, no Drake system.

Units: SI (m, rad). Points and vectors in the left corner frame (x forward, y outboard,
z up, origin on the lower-arm pivot axis midway between its bushings); the right corner
is its mirror image (y -> -y).
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake.errors import InputError

GRAVITY = 9.81  # m/s^2, Drake's default gravity magnitude
SIDES = ("left", "right")
MIRROR = np.diag([1.0, -1.0, 1.0])  # reflection y -> -y (left <-> right)


def _rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _side_sign(side):
    if side not in SIDES:
        raise InputError(f"sides: expected 'left' and/or 'right', got {side!r}")
    return 1.0 if side == "left" else -1.0


@dc.dataclass
class CornerKinematics:
    """Rigid kinematic configuration of the left corner (corner frame, SI).

    Attributes:
        lca_angle, uca_angle: arm rotations about their pivot axes (rad).
        camber_rotation, caster_rotation: the thesis's knuckle rotations
            theta (about x) and phi (about SP1 y) that align SP z with the
            kingpin (rad); toe psi = 0.
        R_knuckle: rotation of the knuckle (SP) frame in the corner frame.
        lower_joint, upper_joint, wheel_centre, tie_rod_outer, tie_rod_inner,
        strut_chassis, strut_lca, contact_point: points (m), corner frame.
    """

    lca_angle: float
    uca_angle: float
    camber_rotation: float
    caster_rotation: float
    R_knuckle: np.ndarray
    lower_joint: np.ndarray
    upper_joint: np.ndarray
    wheel_centre: np.ndarray
    tie_rod_outer: np.ndarray
    tie_rod_inner: np.ndarray
    strut_chassis: np.ndarray
    strut_lca: np.ndarray
    contact_point: np.ndarray

    @property
    def tie_rod_length(self):
        """Joint-to-joint tie-rod distance at zero toe (m)."""
        return float(np.linalg.norm(self.tie_rod_outer - self.tie_rod_inner))


def kinematic_configuration(suspension, *, lca_angle, rolling_radius):
    """The rigid-arm configuration with the lower arm at ``lca_angle`` (rad).

    The upper-arm angle closes the loop (ball-joint span = |SP_uj|); the
    knuckle SP frame is rotated by the thesis's camber theta and caster phi so
    that its z axis runs along the kingpin (lower -> upper ball joint), toe psi
    = 0 (App. C constraint eqs. 4.21-4.23). Everything in the left corner frame.
    """
    g = suspension.geometry
    lbj_la = np.asarray(g.lca_ball_joint, float)
    ubj_ua = np.asarray(g.uca_ball_joint, float)
    origin = np.asarray(g.ua_origin, float)
    span = float(np.linalg.norm(g.knuckle_upper_joint))
    lbj = _rot_x(lca_angle) @ lbj_la

    def gap(a):
        return float(np.linalg.norm(origin + _rot_x(a) @ ubj_ua - lbj)) - span

    # The branch nearest the design position: scan, then bisect.
    grid = np.linspace(-0.8, 0.8, 321)
    vals = np.array([gap(a) for a in grid])
    roots = [i for i in range(len(grid) - 1) if vals[i] * vals[i + 1] <= 0]
    if not roots:
        raise InputError("suspension.geometry: the arms cannot reach the ball-joint span "
                         f"{span * 1e3:.1f} mm with suspension.curb_lca_angle = {lca_angle}")
    i = min(roots, key=lambda j: abs(grid[j]))
    lo, hi = grid[i], grid[i + 1]
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if gap(lo) * gap(mid) <= 0:
            hi = mid
        else:
            lo = mid
    uca_angle = 0.5 * (lo + hi)
    ubj = origin + _rot_x(uca_angle) @ ubj_ua
    k = (ubj - lbj) / np.linalg.norm(ubj - lbj)
    caster_rotation = math.asin(k[0])
    camber_rotation = math.atan2(-k[1], k[2])
    R = _rot_x(camber_rotation) @ _rot_y(caster_rotation)
    wc = lbj + R @ np.asarray(g.wheel_centre, float)
    return CornerKinematics(
        lca_angle=float(lca_angle), uca_angle=float(uca_angle),
        camber_rotation=camber_rotation, caster_rotation=caster_rotation, R_knuckle=R,
        lower_joint=lbj, upper_joint=ubj, wheel_centre=wc,
        tie_rod_outer=lbj + R @ np.asarray(g.knuckle_tie_rod_joint, float),
        tie_rod_inner=np.asarray(g.tie_rod_inner_joint, float),
        strut_chassis=np.asarray(g.strut_chassis_mount, float),
        strut_lca=_rot_x(lca_angle) @ np.asarray(g.strut_lca_mount, float),
        contact_point=wc - np.array([0.0, 0.0, rolling_radius]))


def alignment(*, lower_joint, upper_joint, wheel_centre, spin_axis, rolling_radius):
    """Alignment of one corner from its points (corner frame; m, rad).

    Conventions (SAE-like, corner frame x forward, y outboard, z up): caster
    > 0 with the kingpin's top rearward; kingpin inclination > 0 with its top
    inboard; camber > 0 with the wheel's top outboard; toe > 0 toe-in (front
    of the wheel toward the centreline); scrub radius > 0 when the contact
    centre is outboard of the kingpin's ground point; mechanical trail > 0
    when the kingpin meets the ground ahead of the contact centre. The
    contact centre is ``rolling_radius`` straight below the wheel centre
    (thesis App. C, ``delta_z = uz - R``).
    """
    k = np.asarray(upper_joint, float) - np.asarray(lower_joint, float)
    k = k / np.linalg.norm(k)
    a = np.asarray(spin_axis, float) / np.linalg.norm(spin_axis)
    cp = np.asarray(wheel_centre, float) - np.array([0.0, 0.0, rolling_radius])
    s = (cp[2] - lower_joint[2]) / k[2]
    ground = np.asarray(lower_joint, float) + s * k
    return {
        "camber": math.asin(-a[2]),  # top outboard: the outboard axle end dips
        "caster": math.atan2(-k[0], k[2]),
        "kpi": math.atan2(-k[1], k[2]),
        "toe": math.atan2(a[0], a[1]),
        "scrub": float(cp[1] - ground[1]),
        "trail": float(ground[0] - cp[0]),
    }
