"""One corner's multibody plant: arms, bushings, knuckle and wheel (thesis ch. 4, App. C).

:func:`add_corner` adds one double-wishbone corner (the left one, or its mirror image on
the right) to a MultibodyPlant at its rigid curb kinematics and returns the
:class:`CornerHandles` of what it added; :func:`wheel_inertia` is the wheel assembly's
central inertia, chosen to match the vehicle file's kingpin inertia. The joints and
force elements are listed in :mod:`nibble_drake.systems.suspension`.

Units: SI (kg, m, kg m^2, rad; bushings N/m and N s/m). Vectors in the corner frame
unless their name ends in ``_K`` (knuckle body frame), ``_L`` (lower-arm body frame),
``_U`` (upper-arm body frame) or ``_W`` (world).
"""

import dataclasses as dc

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import (
    BallRpyJoint,
    FixedOffsetFrame,
    LinearBushingRollPitchYaw,
    PrismaticJoint,
    PrismaticSpring,
    RevoluteJoint,
    SpatialInertia,
    UnitInertia,
    WeldJoint,
)

from nibble_drake.errors import InputError
from nibble_drake.systems.suspension.kinematics import (
    MIRROR,
    CornerKinematics,
    _rot_x,
    _side_sign,
    kinematic_configuration,
)


@dc.dataclass
class CornerHandles:
    """What :func:`add_corner` added for one side (indices into the plant)."""

    side: str
    lca_slide: object
    lca_pivot: object
    uca_slide: object
    uca_pivot: object
    knuckle_ball: object
    lca_body: object
    uca_body: object
    knuckle_body: object
    upper_joint_bushing: object
    kin: CornerKinematics  # left-corner-frame kinematics at curb (unmirrored)
    origin_W: np.ndarray  # corner-frame origin in world (m)
    S: np.ndarray  # corner-frame -> world rotation part (I or the mirror)
    spin_axis_K: np.ndarray  # wheel spin axis in the knuckle body frame
    wheel_centre_K: np.ndarray  # m, knuckle body frame
    tie_rod_outer_K: np.ndarray  # m, knuckle body frame
    strut_lca_L: np.ndarray  # m, lower-arm body frame
    upper_joint_K: np.ndarray  # m, knuckle body frame
    upper_joint_U: np.ndarray  # m, upper-arm body frame
    radial_joints: dict = dc.field(default_factory=dict)  # name -> PrismaticJoint

    def to_world(self, p_corner):
        """A corner-frame point in world coordinates."""
        return self.origin_W + self.S @ np.asarray(p_corner, float)

    def to_corner(self, p_world):
        """A world point in corner-frame coordinates."""
        return self.S @ (np.asarray(p_world, float) - self.origin_W)


def _inertia_about_com(mass, I_com):
    I = np.asarray(I_com, float)
    return SpatialInertia(mass, np.zeros(3), UnitInertia(
        I[0, 0] / mass, I[1, 1] / mass, I[2, 2] / mass,
        I[0, 1] / mass, I[0, 2] / mass, I[1, 2] / mass))


def wheel_inertia(vehicle, kin):
    """Central inertia of the wheel assembly in the corner frame (kg m^2).

    Spin axis = corner y at curb. The diametral moment is chosen so the
    assembly's moment about the kingpin axis (parallel-axis term included)
    equals ``suspension.kingpin_inertia`` (T4.2 I_t = 1.2 kg m^2), with the
    spin moment twice the diametral one (thin ring/disc ratio).
    """
    s = vehicle.suspension
    k = (kin.upper_joint - kin.lower_joint) / np.linalg.norm(kin.upper_joint - kin.lower_joint)
    a = np.array([0.0, 1.0, 0.0])
    r = kin.wheel_centre - kin.lower_joint
    d2 = float(r @ r - (r @ k) ** 2)
    ka2 = float(k @ a) ** 2
    i_diam = (s.kingpin_inertia - s.wheel_assembly_mass * d2) / (1.0 + ka2)
    if i_diam <= 0:
        raise InputError("suspension.kingpin_inertia: expected more than the wheel mass's "
                         f"parallel-axis term {s.wheel_assembly_mass * d2:.3f} kg m^2")
    return i_diam * (np.eye(3) - np.outer(a, a)) + 2.0 * i_diam * np.outer(a, a)


def add_corner(plant, vehicle, *, side="left", chassis_body=None, include_tread_ring_mass=True):
    """Add one double-wishbone corner to ``plant`` (not yet finalised).

    Args:
        plant: a continuous MultibodyPlant (time_step 0).
        vehicle: :class:`nibble_drake.params.Vehicle`.
        side: "left" or "right" (the mirror image of the left).
        chassis_body: the body the arms pivot on; default world.
        include_tread_ring_mass: True for a rig without a tire model (the whole
            T4.2 wheel assembly mass M_T on the knuckle); False when a rigid-ring
            tire model carries its tread ring (interfaces: the knuckle must not
            also carry the ring mass).

    Returns:
        :class:`CornerHandles`.
    """
    sgn = _side_sign(side)
    s = vehicle.suspension
    g = s.geometry
    kin = kinematic_configuration(s, lca_angle=s.curb_lca_angle,
                                  rolling_radius=vehicle.tire.rolling_radius)
    S = np.eye(3) if sgn > 0 else MIRROR
    origin_W = np.array([0.0, sgn * s.corner_lateral_offset, 0.0])
    chassis = plant.world_body() if chassis_body is None else chassis_body

    def P(p):  # a left-corner-frame vector into this side's (world-oriented) coordinates
        return S @ np.asarray(p, float)

    def Rm(R):  # a left-corner rotation into this side's
        return RotationMatrix(S @ np.asarray(R) @ S)

    def frame(name, body, R, p):
        return plant.AddFrame(FixedOffsetFrame(name, body.body_frame(),
                                               RigidTransform(Rm(R), P(p))))

    def body(name, mass, com, I_com):
        inertia = _inertia_about_com(mass, S @ np.asarray(I_com, float) @ S)
        # shift: SpatialInertia about the body origin with the CoM at com
        inertia = inertia.Shift(-P(com))
        return plant.AddRigidBody(f"{side}_{name}", inertia)

    # Links between stacked bushing slides: 1 mg, negligible (every slide carries an arm).
    tiny = SpatialInertia(1e-6, np.zeros(3), UnitInertia(1e-4, 1e-4, 1e-4))
    x_axis = np.array([1.0, 0.0, 0.0])
    rev_axis = sgn * x_axis  # mirrored rotation about x has the opposite sense

    radial = {}

    def pivot_chain(arm, name, origin, k_axial, c_axial):
        """chassis -> [radial y, z bushing slides] -> axial slide -> revolute -> arm."""
        parent = plant.AddFrame(FixedOffsetFrame(f"{side}_{name}_pivot_on_chassis",
                                                 chassis.body_frame(), RigidTransform(origin)))
        if s.radial_bushing_compliance:
            ratio = s.bushing_radial_to_axial_ratio
            for axis_name, axis in (("radial_y", S @ np.array([0.0, 1.0, 0.0])),
                                    ("radial_z", np.array([0.0, 0.0, 1.0]))):
                link = plant.AddRigidBody(f"{side}_{name}_{axis_name}_link", tiny)
                j = plant.AddJoint(PrismaticJoint(
                    f"{side}_{name}_{axis_name}", parent, link.body_frame(), axis,
                    damping=ratio * c_axial))
                plant.AddForceElement(PrismaticSpring(j, 0.0, ratio * k_axial))
                radial[f"{name}_{axis_name}"] = j
                parent = link.body_frame()
        slider = plant.AddRigidBody(f"{side}_{name}_slider", tiny)
        slide = plant.AddJoint(PrismaticJoint(
            f"{side}_{name}_slide", parent, slider.body_frame(), x_axis, damping=c_axial))
        pivot = plant.AddJoint(RevoluteJoint(
            f"{side}_{name}_pivot", slider.body_frame(), arm.body_frame(), rev_axis))
        plant.AddForceElement(PrismaticSpring(slide, 0.0, k_axial))
        return slide, pivot

    # --- lower arm: LA frame (origin on the pivot axis, design orientation)
    # Only the moment about the pivot axis acts (the arm only turns about x);
    # the other two are set equal to it for a physically valid tensor.
    lca = body("lca", s.lca_mass, g.lca_cg, s.lca_inertia_xx * np.eye(3))
    lca_slide, lca_pivot = pivot_chain(lca, "lca", origin_W, s.lca_bushing_axial_stiffness,
                                       s.lca_bushing_axial_damping)
    # --- upper arm: UA frame at ua_origin
    uca = body("uca", s.uca_mass, g.uca_cg, s.uca_inertia_xx * np.eye(3))
    uca_slide, uca_pivot = pivot_chain(uca, "uca", origin_W + P(g.ua_origin),
                                       s.uca_bushing_axial_stiffness,
                                       s.uca_bushing_axial_damping)

    # --- knuckle: body frame = SP frame at curb (origin at the lower ball joint)
    ki = np.asarray(s.knuckle_inertia, float)
    I_sp = np.array([[ki[0], ki[3], ki[4]], [ki[3], ki[1], ki[5]], [ki[4], ki[5], ki[2]]])
    knuckle = body("knuckle", s.knuckle_mass, g.knuckle_cg, I_sp)
    R_LK = _rot_x(kin.lca_angle).T @ kin.R_knuckle  # knuckle in the lower arm at curb
    F_b = frame(f"{side}_lower_ball_joint_on_lca", lca, R_LK, g.lca_ball_joint)
    knuckle_ball = plant.AddJoint(BallRpyJoint(f"{side}_lower_ball_joint", F_b,
                                               knuckle.body_frame()))

    # --- wheel assembly welded to the knuckle at the wheel centre
    R_KW = kin.R_knuckle.T  # corner-frame axes expressed in the knuckle frame
    m_wheel = s.wheel_assembly_mass - (0.0 if include_tread_ring_mass
                                       else vehicle.tire.ring_mass)
    I_wheel_K = R_KW @ wheel_inertia(vehicle, kin) @ R_KW.T
    wheel = plant.AddRigidBody(f"{side}_wheel", _inertia_about_com(
        m_wheel, S @ I_wheel_K @ S))
    plant.AddJoint(WeldJoint(f"{side}_spindle", knuckle.body_frame(), wheel.body_frame(),
                             RigidTransform(P(g.wheel_centre))))

    # --- upper ball joint: loop closed by a bushing with zero torque gains
    R_UK = _rot_x(kin.uca_angle).T @ kin.R_knuckle
    F_a = frame(f"{side}_upper_ball_joint_on_uca", uca, R_UK, g.uca_ball_joint)
    F_c = frame(f"{side}_upper_ball_joint_on_knuckle", knuckle, np.eye(3),
                g.knuckle_upper_joint)
    kb, db = s.ball_joint_stiffness, s.ball_joint_damping
    bushing = plant.AddForceElement(LinearBushingRollPitchYaw(
        F_a, F_c, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [kb, kb, kb], [db, db, db]))

    # default configuration = curb kinematics
    lca_pivot.set_default_angle(kin.lca_angle)
    uca_pivot.set_default_angle(kin.uca_angle)
    return CornerHandles(
        side=side, lca_slide=lca_slide, lca_pivot=lca_pivot, uca_slide=uca_slide,
        uca_pivot=uca_pivot, knuckle_ball=knuckle_ball, lca_body=lca, uca_body=uca,
        knuckle_body=knuckle, upper_joint_bushing=bushing, kin=kin, origin_W=origin_W, S=S,
        radial_joints=radial,
        spin_axis_K=P(R_KW @ np.array([0.0, 1.0, 0.0])),
        wheel_centre_K=P(g.wheel_centre), tie_rod_outer_K=P(g.knuckle_tie_rod_joint),
        strut_lca_L=P(g.strut_lca_mount), upper_joint_K=P(g.knuckle_upper_joint),
        upper_joint_U=P(g.uca_ball_joint))
