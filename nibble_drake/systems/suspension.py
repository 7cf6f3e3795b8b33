"""Double-wishbone front corner(s) as a Drake MultibodyPlant (thesis ch. 4, App. C).

Per corner (corner frame = thesis global frame: x forward, y outboard, z up,
origin on the lower-arm pivot axis midway between its bushings):

- lower and upper control arms, each on a ``PrismaticJoint`` along its pivot
  axis (the axial bushing compliance: ``PrismaticSpring`` + joint damping,
  thesis DX_LCA, DX_UCA), optionally preceded by two radial (y, z) slides
  with ``bushing_radial_to_axial_ratio`` times the axial stiffness and
  damping (``radial_bushing_compliance``), followed by a ``RevoluteJoint`` about that axis
  (alpha_LCA, alpha_UCA, zero at the Table 4.1 design position, positive
  when the outboard end rises);
- the knuckle (spindle) on a ``BallRpyJoint`` at the lower ball joint, whose
  roll-pitch-yaw are zero at the curb configuration (so no gimbal lock);
- the kinematic loop closed at the upper ball joint by a
  ``LinearBushingRollPitchYaw`` with zero torque gains (drake-idioms.md s.1);
- the wheel/tire assembly welded to the knuckle at the wheel centre (the
  wheel's spin is the tire's: no spin DOF);
- gravity.

The strut spring-damper, the tie rods, the hub forces, the lateral tire force
F_y = -C_alpha * toe_in at the contact point (thesis eq. 4.25-4.26) and its
aligning moment are applied by one TemplateSystem, :class:`SuspensionLoads`,
through the plant's applied-spatial-force input. It owns the tie rods because
their inner ends move with the rack, a state of the steering system.

Left and right corners come from one description: the right corner is the
mirror image of the left (y -> -y) about the vehicle centreline, each corner
frame ``corner_lateral_offset`` from it. World frame = vehicle frame: x
forward, y to the vehicle's left, z up.
"""

import dataclasses as dc
import functools
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RigidTransform_, RotationMatrix
from pydrake.math import atan2 as d_atan2
from pydrake.math import sqrt as d_sqrt
from pydrake.multibody.math import SpatialForce_, SpatialVelocity_
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.multibody.tree import (
    BallRpyJoint,
    BodyIndex,
    FixedOffsetFrame,
    LinearBushingRollPitchYaw,
    LinearSpringDamper,
    PrismaticJoint,
    PrismaticSpring,
    RevoluteJoint,
    SpatialInertia,
    UnitInertia,
    WeldJoint,
)
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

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


# ------------------------------------------------------------- kinematics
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


# ------------------------------------------------------------- the plant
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


# ------------------------------------------------------------- loads system
@TemplateSystem.define("SuspensionLoads_")
def SuspensionLoads_(T):
    """Loads exchanged between the corner plant(s) and the rest of the car."""

    # Template instantiations resolved once (the lookup costs more than the force).
    ExtForce = ExternallyAppliedSpatialForce_[T]
    SpatialForceT = SpatialForce_[T]

    def _as_T(x):
        if T is float:
            return np.asarray(x, float)
        return np.array([v if isinstance(v, T) else T(float(v)) for v in x], dtype=object)

    class Impl(LeafSystem_[T]):
        """Strut, tie rods, hub and lateral tire forces on the corner plant.

        Per side (``{side}`` = left/right), corner-frame vectors:

        Inputs:
            body_poses, body_spatial_velocities: the plant's outputs (abstract).
            {side}_hub_force: [Fx, Fz] (or [Fx, Fy, Fz]) N, the tire's force on
                the hub at the wheel centre, *added to* the static wheel load
                ``static_wheel_load`` (N, vertical) that this system applies.
            rack_state: [x_rack, xdot_rack] (m, m/s), + toward the vehicle's left.

        Outputs:
            spatial_forces: list of ExternallyAppliedSpatialForce for the plant.
            {side}_hub_state: [x, z, xdot, zdot] (m, m/s) wheel-centre
                displacement from its curb position (depends on state only).
            {side}_tie_rod_force: N, axial, tension positive.
            {side}_toe_angle: rad, toe-in positive, from the curb toe (state only).
            {side}_strut_force: N, spring + damper, compression positive.
            {side}_upper_joint_gap: m, 3-vector, knuckle minus upper-arm ball
                joint centre (world axes), the loop-closure error (state only).
            {side}_knuckle_yaw_rate: rad/s, the knuckle's angular velocity about
                the vehicle's vertical (right-hand, up), as a knuckle-mounted
                gyro reads it (App. D channel ``knuckle_yaw_rate``; state only).
            rack_force: N, net force of all tie rods on the rack along +x_rack.
            {side}_tire_lateral: [F_y (N), v_cp (m/s)]: the lateral tire force on
                the wheel at the contact point and the contact point's lateral
                velocity, both along the corner's y axis (outboard +).

        Numeric parameter 0: the strut free lengths (m), one per side.

        Lateral tire force. Without relaxation (``relaxation_length`` 0, the thesis's
        eq. 4.25) ``F_y = -C_alpha psi``, psi the toe-in. With a relaxation length
        sigma > 0 the force is the standard first-order (stretched-string) one,
        ``(sigma / V) dF_y/dt + F_y = -C_alpha (psi + v_cp / V)``, written for any
        speed V >= 0 with one continuous state per corner, the lag
        ``w = (F_y + C_alpha psi) sigma / C_alpha`` (m, 0 in every static state):
        ``dw/dt = sigma dpsi/dt - v_cp - (V / sigma) w``. Standing (V = 0) it is a
        lateral spring C_alpha / sigma on the contact point. The aligning moment
        ``K_M`` acts on the same lagged slip ``-F_y / C_alpha``.
        """

        def _construct(self, corners, consts, strut_free_lengths, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._args = (corners, consts, strut_free_lengths)
            self._corners = corners
            self._c = consts
            self._poses = self.DeclareAbstractInputPort(
                "body_poses", AbstractValue.Make([RigidTransform_[T]()])).get_index()
            self._vels = self.DeclareAbstractInputPort(
                "body_spatial_velocities",
                AbstractValue.Make([SpatialVelocity_[T]()])).get_index()
            nf = consts["hub_force_size"]
            self._hub_in = {c["side"]: self.DeclareVectorInputPort(
                f"{c['side']}_hub_force", nf).get_index() for c in corners}
            self._rack = self.DeclareVectorInputPort("rack_state", 2).get_index()
            self._param = self.DeclareNumericParameter(
                BasicVector_[T](np.asarray(strut_free_lengths, float)))
            kin = {self.input_port_ticket(self._poses), self.input_port_ticket(self._vels)}
            pose_only = {self.input_port_ticket(self._poses)}
            everything = {self.all_input_ports_ticket(), self.all_parameters_ticket()}
            self.DeclareAbstractOutputPort(
                "spatial_forces",
                lambda: AbstractValue.Make([ExternallyAppliedSpatialForce_[T]()]),
                self._calc_forces, prerequisites_of_calc=everything)
            for i, c in enumerate(corners):
                side = c["side"]
                self.DeclareVectorOutputPort(
                    f"{side}_hub_state", 4, functools.partial(self._calc_hub_state, i),
                    prerequisites_of_calc=kin)
                self.DeclareVectorOutputPort(
                    f"{side}_tie_rod_force", 1, functools.partial(self._calc_tie_rod, i),
                    prerequisites_of_calc=kin | {self.input_port_ticket(self._rack)})
                self.DeclareVectorOutputPort(
                    f"{side}_toe_angle", 1, functools.partial(self._calc_toe, i),
                    prerequisites_of_calc=pose_only)
                self.DeclareVectorOutputPort(
                    f"{side}_strut_force", 1, functools.partial(self._calc_strut, i),
                    prerequisites_of_calc=kin | {self.all_parameters_ticket()})
                self.DeclareVectorOutputPort(
                    f"{side}_upper_joint_gap", 3, functools.partial(self._calc_gap, i),
                    prerequisites_of_calc=pose_only)
                self.DeclareVectorOutputPort(
                    f"{side}_knuckle_yaw_rate", 1, functools.partial(self._calc_yaw_rate, i),
                    prerequisites_of_calc=kin)
            self.DeclareVectorOutputPort(
                "rack_force", 1, self._calc_rack_force,
                prerequisites_of_calc=kin | {self.input_port_ticket(self._rack)})
            self._relax = consts["relaxation_length"] > 0 and consts["cornering_stiffness"] > 0
            state = {self.xc_ticket()} if self._relax else set()
            for i, c in enumerate(corners):
                self.DeclareVectorOutputPort(
                    f"{c['side']}_tire_lateral", 2, functools.partial(self._calc_lateral, i),
                    prerequisites_of_calc=kin | state)
            if self._relax:
                self.DeclareContinuousState(len(corners))

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._args, converter=converter)

        # ---- kinematics at type T
        def _kin(self, context, i):
            c = self._corners[i]
            poses = self.get_input_port(self._poses).Eval(context)
            vels = self.get_input_port(self._vels).Eval(context)
            X = poses[c["knuckle"]]
            V = vels[c["knuckle"]]
            R = X.rotation().matrix()
            p = X.translation()
            w = V.rotational()
            v = V.translational()
            return R, p, w, v

        @staticmethod
        def _point(R, p, w, v, r_B):
            r = R @ r_B
            # w x r written out: np.cross costs more than the rest of this system.
            wxr = np.array([w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2],
                            w[0] * r[1] - w[1] * r[0]])
            return p + r, v + wxr

        def _toe(self, R, c):
            a = c["S"] @ (R @ c["spin_axis_K"])  # corner frame
            return d_atan2(a[0], a[1])

        def _tie_rod(self, context, i):
            c = self._corners[i]
            R, p, w, v = self._kin(context, i)
            outer, v_outer = self._point(R, p, w, v, c["tie_rod_outer_K"])
            rack = self.get_input_port(self._rack).Eval(context)
            inner = c["tie_rod_inner_W"] + np.array([0.0, 1.0, 0.0]) * rack[0]
            v_inner = np.array([0.0, 1.0, 0.0]) * rack[1]
            d = outer - inner
            length = d_sqrt(d @ d)
            u = d / length
            rate = u @ (v_outer - v_inner)
            tension = self._c["tie_rod_k"] * (length - self._c["tie_rod_L0"]) \
                + self._c["tie_rod_c"] * rate
            return tension, u, outer

        def _strut(self, context, i):
            c = self._corners[i]
            poses = self.get_input_port(self._poses).Eval(context)
            vels = self.get_input_port(self._vels).Eval(context)
            X, V = poses[c["lca"]], vels[c["lca"]]
            R = X.rotation().matrix()
            q, vq = self._point(R, X.translation(), V.rotational(), V.translational(),
                                c["strut_lca_L"])
            d = q - c["strut_chassis_W"]
            length = d_sqrt(d @ d)
            u = d / length
            L0 = context.get_numeric_parameter(self._param).GetAtIndex(i)
            compression = self._c["strut_k"] * (L0 - length) - self._c["strut_c"] * (u @ vq)
            return compression, u, q

        def _lateral(self, context, i, rates=True):
            """(F_y, v_cp, toe, toe rate, contact point in knuckle frame) of corner i;
            without ``rates`` v_cp and the toe rate are None (the force needs neither)."""
            c = self._corners[i]
            k = self._c
            R, p, w, v = self._kin(context, i)
            toe = self._toe(R, c)
            wc = p + R @ c["wheel_centre_K"]
            cp = wc - np.array([0.0, 0.0, k["rolling_radius"]])
            cp_K = R.T @ (cp - p)
            fy = -k["cornering_stiffness"] * toe
            if self._relax:
                lag = context.get_continuous_state_vector().GetAtIndex(i)
                fy = fy + k["cornering_stiffness"] / k["relaxation_length"] * lag
            if not rates:
                return fy, None, toe, None, cp_K
            _, v_cp = self._point(R, p, w, v, cp_K)
            v_cp = (c["S"] @ v_cp)[1]
            a = c["S"] @ (R @ c["spin_axis_K"])
            wa = c["S"] @ w  # the corner frame is a reflection at most: w x a mirrors
            rot = c["sign"] * np.array([wa[1] * a[2] - wa[2] * a[1], wa[2] * a[0] - wa[0] * a[2],
                                        wa[0] * a[1] - wa[1] * a[0]])
            toe_rate = (a[1] * rot[0] - a[0] * rot[1]) / (a[0] * a[0] + a[1] * a[1])
            return fy, v_cp, toe, toe_rate, cp_K

        def DoCalcTimeDerivatives(self, context, derivatives):
            if not self._relax:
                return
            k = self._c
            sigma, speed = k["relaxation_length"], k["speed"]
            x = context.get_continuous_state_vector()
            out = []
            for i in range(len(self._corners)):
                _, v_cp, _, toe_rate, _ = self._lateral(context, i)
                out.append(sigma * toe_rate - v_cp - speed / sigma * x.GetAtIndex(i))
            derivatives.get_mutable_vector().SetFromVector(np.array(out))

        # ---- outputs
        def _calc_lateral(self, i, context, output):
            fy, v_cp, *_ = self._lateral(context, i)
            output.SetFromVector(np.array([fy, v_cp]))

        def _calc_hub_state(self, i, context, output):
            c = self._corners[i]
            R, p, w, v = self._kin(context, i)
            wc, vwc = self._point(R, p, w, v, c["wheel_centre_K"])
            dx = c["S"] @ (wc - c["hub_nominal_W"])
            vc = c["S"] @ vwc
            output.SetFromVector(np.array([dx[0], dx[2], vc[0], vc[2]]))

        def _calc_tie_rod(self, i, context, output):
            tension, _, _ = self._tie_rod(context, i)
            output.SetFromVector(np.array([tension]))

        def _calc_toe(self, i, context, output):
            R, _, _, _ = self._kin(context, i)
            output.SetFromVector(np.array([self._toe(R, self._corners[i])]))

        def _calc_strut(self, i, context, output):
            compression, _, _ = self._strut(context, i)
            output.SetFromVector(np.array([compression]))

        def _calc_gap(self, i, context, output):
            c = self._corners[i]
            poses = self.get_input_port(self._poses).Eval(context)
            Xk, Xu = poses[c["knuckle"]], poses[c["uca"]]
            pk = Xk.translation() + Xk.rotation().matrix() @ c["upper_joint_K"]
            pu = Xu.translation() + Xu.rotation().matrix() @ c["upper_joint_U"]
            output.SetFromVector(pk - pu)

        def _calc_yaw_rate(self, i, context, output):
            _, _, w, _ = self._kin(context, i)
            output.SetFromVector(np.array([w[2]]))

        def _calc_rack_force(self, context, output):
            total = 0.0
            for i in range(len(self._corners)):
                tension, u, _ = self._tie_rod(context, i)
                total = total + tension * u[1]
            output.SetFromVector(np.array([total]))

        def _calc_forces(self, context, output):
            forces = []
            zero = np.zeros(3)
            k = self._c
            for i, c in enumerate(self._corners):
                R, p, w, v = self._kin(context, i)
                # hub force at the wheel centre (static wheel load + input)
                f_in = self.get_input_port(self._hub_in[c["side"]]).Eval(context)
                if k["hub_force_size"] == 2:
                    f_c = np.array([f_in[0], 0.0 * f_in[0], f_in[1]])
                else:
                    f_c = np.array([f_in[0], f_in[1], f_in[2]])
                f_w = c["S"] @ f_c + np.array([0.0, 0.0, k["static_wheel_load"]])
                forces.append(self._force(c["knuckle"], c["wheel_centre_K"], zero, f_w))
                # lateral tire force (eq. 4.25) and aligning moment at the contact point
                fy_c, _, toe, _, cp_K = self._lateral(context, i, rates=False)
                f_lat = c["S"] @ np.array([0.0 * fy_c, fy_c, 0.0 * fy_c])
                slip = (-fy_c / k["cornering_stiffness"] if k["cornering_stiffness"] > 0
                        else toe)  # the (lagged) slip the force answers to
                m_al = np.array([0.0 * toe, 0.0 * toe, c["sign"] * k["aligning_stiffness"] * slip])
                forces.append(self._force(c["knuckle"], cp_K, m_al, f_lat))
                # optional toe lock: a torsional spring-damper about the kingpin to
                # ground (the thesis's "toe fixed" comparison, fig. 6.10)
                if k["toe_lock_stiffness"] > 0:
                    axis = R @ c["kingpin_K"]
                    m_lock = (c["sign"] * k["toe_lock_stiffness"] * (toe - c["toe_curb"])
                              - k["toe_lock_damping"] * (w @ axis)) * axis
                    forces.append(self._force(c["knuckle"], zero, m_lock, zero))
                # tie rod on the knuckle (unless a force element of the plant)
                if not k.get("tie_rod_elements", False):
                    tension, u, _ = self._tie_rod(context, i)
                    forces.append(self._force(c["knuckle"], c["tie_rod_outer_K"], zero,
                                              -tension * u))
                # strut on the lower arm (unless it is a force element of the plant)
                if not k.get("strut_element", False):
                    compression, us, _ = self._strut(context, i)
                    forces.append(self._force(c["lca"], c["strut_lca_L"], zero,
                                              compression * us))
            output.set_value(forces)

        @staticmethod
        def _force(body_index, p_B, torque_W, force_W):
            f = ExtForce()
            f.body_index = BodyIndex(body_index)
            f.p_BoBq_B = _as_T(p_B)
            f.F_Bq_W = SpatialForceT(_as_T(torque_W), _as_T(force_W))
            return f

    return Impl


SuspensionLoads = SuspensionLoads_[None]


# ------------------------------------------------------------- assembly
@dc.dataclass
class SuspensionModel:
    """Handles of the corner(s) added by :func:`add_suspension`.

    Attributes:
        plant: the MultibodyPlant ("plant").
        loads: the :class:`SuspensionLoads` system in the builder.
        corners: dict side -> :class:`CornerHandles`.
        curb: :class:`CurbSolution` used for the defaults.
    """

    plant: object
    loads: object
    corners: dict
    curb: object
    rack_joint: object = None  # the rack's PrismaticJoint (tie_rod_elements only)

    def state_indices(self, side):
        """Indices into the plant state [q; v] of one corner's coordinates.

        Keys: lca_slide, lca_pivot, uca_slide, uca_pivot, knuckle_roll,
        knuckle_pitch, knuckle_yaw, and with radial bushing compliance
        lca_radial_y, lca_radial_z, uca_radial_y, uca_radial_z (y outboard,
        z up, m) (positions) and the same with ``_v``
        (velocities; for the ball joint these are the angular-velocity
        components wx, wy, wz in the lower-arm ball-joint frame).
        """
        c = self.corners[side]
        nq = self.plant.num_positions()
        out = {}
        joints = {n: getattr(c, n) for n in ("lca_slide", "lca_pivot", "uca_slide",
                                              "uca_pivot")}
        joints.update(c.radial_joints)
        for name, j in joints.items():
            out[name] = j.position_start()
            out[name + "_v"] = nq + j.velocity_start()
        b = c.knuckle_ball
        for k, n in enumerate(("roll", "pitch", "yaw")):
            out[f"knuckle_{n}"] = b.position_start() + k
            out[f"knuckle_{n}_v"] = nq + b.velocity_start() + k
        return out

    def set_curb_state(self, plant_context):
        """Write the solved curb (static equilibrium) state into a plant context."""
        x = self.plant.GetPositionsAndVelocities(plant_context).copy()
        x[:] = 0.0
        for side in self.corners:
            idx = self.state_indices(side)
            for name, value in side_coordinates(self.curb.q, side).items():
                x[idx[name]] = value
        self.plant.SetPositionsAndVelocities(plant_context, x)


def _loads_constants(vehicle, *, static_wheel_load, hub_force_size, lateral_force,
                     toe_lock_stiffness=0.0, toe_lock_damping=0.0, speed=None):
    s, t = vehicle.suspension, vehicle.tire
    speed = vehicle.operating.speed if speed is None else float(speed)
    if not (math.isfinite(speed) and speed >= 0):
        raise InputError(f"speed: expected a finite speed >= 0 m/s, got {speed!r}")
    return {
        "hub_force_size": int(hub_force_size),
        "static_wheel_load": float(static_wheel_load),
        "tie_rod_k": s.tie_rod_stiffness, "tie_rod_c": s.tie_rod_damping,
        "tie_rod_L0": s.tie_rod_free_length,
        "strut_k": s.spring_stiffness, "strut_c": s.damper_coefficient,
        "rolling_radius": t.rolling_radius,
        "cornering_stiffness": t.cornering_stiffness if lateral_force else 0.0,
        "aligning_stiffness": t.aligning_stiffness if lateral_force else 0.0,
        "relaxation_length": t.relaxation_length if lateral_force else 0.0,
        "speed": speed,
        "toe_lock_stiffness": float(toe_lock_stiffness),
        "toe_lock_damping": float(toe_lock_damping),
    }


def add_suspension(builder, vehicle, *, sides=("left",), include_tread_ring_mass=True,
                   static_wheel_load=None, hub_force_size=2, lateral_force=True,
                   curb=None, toe_lock_stiffness=0.0, toe_lock_damping=0.0, speed=None,
                   strut_element=False, rack_mass=None):
    """Add a plant named "plant" with the corner(s) and the loads system.

    The plant's applied-spatial-force input and the loads system's kinematic
    inputs are connected; everything else (hub forces, rack state) is left to
    the caller. Defaults (arm angles, strut free length) are the solved curb.

    Args:
        builder: a DiagramBuilder.
        vehicle: the vehicle parameters.
        sides: ("left",), ("right",) or ("left", "right") (mirrored).
        include_tread_ring_mass: see :func:`add_corner`.
        static_wheel_load: N, vertical force at each wheel centre added to the
            ``{side}_hub_force`` input; default the corner load
            ``suspension.corner_load`` (minus the tread-ring weight when the
            ring is not on the knuckle). Pass 0 when the tire's ``hub_force``
            already carries the static load; the curb configuration (strut
            free length, default state) is solved under the documented
            corner load either way.
        hub_force_size: 2 ([Fx, Fz]) or 3 ([Fx, Fy, Fz]).
        lateral_force: apply F_y = -C_alpha toe_in and the aligning moment
            at the contact point (road); False for a corner on stands.
        curb: a :class:`CurbSolution` to use; default solved (and cached).
        toe_lock_stiffness, toe_lock_damping: N m/rad, N m s/rad; > 0 blocks
            the knuckle's rotation about the kingpin by a torsional spring to
            ground (toe "locked"), centred on the curb toe. 0: toe free.
        speed: m/s, the rolling speed the lateral tire force's relaxation uses
            (``tire.relaxation_length`` > 0 only); default the operating speed.
        strut_element: False (default): the loads system applies the strut's force;
            True: the strut is a ``LinearSpringDamper`` of the plant (the same law:
            k (L - L0) + c dL/dt along the mounts' line, L0 the solved curb free length,
            fixed), and the loads system only reports it (``{side}_strut_force``). The
            compiled form uses it (the plant's C++ element is cheaper than the strut's
            kinematics as expressions); the two give the same dynamics (tests).
        rack_mass: None (default): the rack is the steering system's, its state the
            ``rack_state`` input; a mass (kg, the steering's M_r + I_p / r_p^2): the rack
            is a body of the plant on a prismatic joint along the vehicle's y axis
            (``rack_slide``, ``SuspensionModel.rack_joint``), the tie rods are
            ``LinearSpringDamper`` elements between it and the knuckles (the same law:
            k (L - L0) + c dL/dt), and the loads system only reports their forces (its
            ``rack_state`` input must then carry the rack joint's state). The steering's
            ``external_rack`` arrangement goes with it.

    Returns:
        :class:`SuspensionModel`.
    """
    from pydrake.multibody.plant import MultibodyPlant

    sides = tuple(sides)
    if not sides or len(set(sides)) != len(sides):
        raise InputError(f"sides: expected distinct sides from {SIDES}, got {sides!r}")
    for side in sides:
        _side_sign(side)
    if hub_force_size not in (2, 3):
        raise InputError(f"hub_force_size: expected 2 or 3, got {hub_force_size!r}")
    if static_wheel_load is None:
        static_wheel_load = default_static_wheel_load(
            vehicle, include_tread_ring_mass=include_tread_ring_mass)
    if curb is None:  # the curb always carries the documented corner load
        curb = solve_curb(vehicle, include_tread_ring_mass=include_tread_ring_mass,
                          lateral_force=lateral_force)
    plant = builder.AddNamedSystem("plant", MultibodyPlant(0.0))  # continuous (loop closure)
    corners = {side: add_corner(plant, vehicle, side=side,
                                include_tread_ring_mass=include_tread_ring_mass)
               for side in sides}
    s_ = vehicle.suspension
    if strut_element:
        for c in corners.values():
            plant.AddForceElement(LinearSpringDamper(
                plant.world_body(), c.to_world(c.kin.strut_chassis), c.lca_body,
                c.strut_lca_L, curb.strut_free_length, s_.spring_stiffness,
                s_.damper_coefficient))
    rack_joint = None
    if rack_mass is not None:
        rack = plant.AddRigidBody("rack", SpatialInertia(
            float(rack_mass), np.zeros(3), UnitInertia(1e-4, 1e-4, 1e-4)))
        rack_joint = plant.AddJoint(PrismaticJoint(
            "rack_slide", plant.world_frame(), rack.body_frame(), [0.0, 1.0, 0.0]))
        for c in corners.values():  # the rack frame is the world frame at x_rack = 0
            plant.AddForceElement(LinearSpringDamper(
                c.knuckle_body, c.tie_rod_outer_K, rack, c.to_world(c.kin.tie_rod_inner),
                s_.tie_rod_free_length, s_.tie_rod_stiffness, s_.tie_rod_damping))
    plant.Finalize()
    consts = _loads_constants(vehicle, static_wheel_load=static_wheel_load,
                              hub_force_size=hub_force_size, lateral_force=lateral_force,
                              toe_lock_stiffness=toe_lock_stiffness,
                              toe_lock_damping=toe_lock_damping, speed=speed)
    consts["strut_element"] = bool(strut_element)
    consts["tie_rod_elements"] = rack_mass is not None
    descr = []
    for side, c in corners.items():
        descr.append({
            "side": side, "sign": _side_sign(side), "S": c.S,
            "knuckle": int(c.knuckle_body.index()), "lca": int(c.lca_body.index()),
            "uca": int(c.uca_body.index()),
            "wheel_centre_K": c.wheel_centre_K, "tie_rod_outer_K": c.tie_rod_outer_K,
            "spin_axis_K": c.spin_axis_K, "strut_lca_L": c.strut_lca_L,
            "upper_joint_K": c.upper_joint_K, "upper_joint_U": c.upper_joint_U,
            "tie_rod_inner_W": c.to_world(c.kin.tie_rod_inner),
            "strut_chassis_W": c.to_world(c.kin.strut_chassis),
            "hub_nominal_W": c.to_world(curb.wheel_centre),
            "kingpin_K": c.upper_joint_K / np.linalg.norm(c.upper_joint_K),
            "toe_curb": float(curb.alignment.get("toe", 0.0)),
        })
    loads = builder.AddNamedSystem(
        "suspension_loads",
        SuspensionLoads(descr, consts, [curb.strut_free_length] * len(sides)))
    builder.Connect(plant.get_body_poses_output_port(), loads.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    loads.GetInputPort("body_spatial_velocities"))
    builder.Connect(loads.GetOutputPort("spatial_forces"),
                    plant.get_applied_spatial_force_input_port())
    model = SuspensionModel(plant=plant, loads=loads, corners=corners, curb=curb,
                            rack_joint=rack_joint)
    for side, c in corners.items():
        q = side_coordinates(curb.q, side)
        for name in ("lca_slide", "uca_slide"):
            getattr(c, name).set_default_translation(q[name])
        for name, joint in c.radial_joints.items():
            joint.set_default_translation(q.get(name, 0.0))
        c.lca_pivot.set_default_angle(q["lca_pivot"])
        c.uca_pivot.set_default_angle(q["uca_pivot"])
        c.knuckle_ball.set_default_angles([q["knuckle_roll"], q["knuckle_pitch"],
                                           q["knuckle_yaw"]])
    return model


# Sign of each joint coordinate of the right corner relative to the left one
# (mirror y -> -y): the arm angles keep their meaning (outboard end up), the
# knuckle's roll and yaw about its mirrored ball-joint frame change sign.
MIRROR_SIGNS = {"lca_slide": 1.0, "lca_pivot": 1.0, "uca_slide": 1.0, "uca_pivot": 1.0,
                "knuckle_roll": -1.0, "knuckle_pitch": 1.0, "knuckle_yaw": -1.0,
                "lca_radial_y": 1.0, "lca_radial_z": 1.0, "uca_radial_y": 1.0,
                "uca_radial_z": 1.0}


def side_coordinates(q_left, side):
    """Joint coordinates of ``side`` that mirror the left corner's ``q_left``."""
    if side == "left":
        return dict(q_left)
    return {name: MIRROR_SIGNS[name] * value for name, value in q_left.items()}


def default_static_wheel_load(vehicle, *, include_tread_ring_mass=True):
    """N, static vertical force of the tire on the hub at curb.

    The corner load (road on tire) minus the tread-ring weight when the ring
    is a body of the tire model rather than part of the knuckle's mass.
    """
    load = vehicle.suspension.corner_load
    if not include_tread_ring_mass:
        load -= vehicle.tire.ring_mass * GRAVITY
    return load


# ------------------------------------------------------------- curb solve
@dc.dataclass
class CurbSolution:
    """Static equilibrium of a corner at curb (left-corner frame, SI).

    Attributes:
        q: joint coordinates by name (see :meth:`SuspensionModel.state_indices`).
        strut_free_length: m, from equilibrium at the curb lower-arm angle.
        wheel_centre: m, static wheel-centre position (corner frame).
        tie_rod_force: N, tension positive.
        strut_force: N, compression positive.
        upper_joint_gap: m, norm of the loop-closure error.
        alignment: dict of camber, caster, kpi, toe (rad), scrub, trail (m).
        kinematics: the rigid :class:`CornerKinematics` the solve started from.
    """

    q: dict
    strut_free_length: float
    wheel_centre: np.ndarray
    tie_rod_force: float
    strut_force: float
    upper_joint_gap: float
    alignment: dict
    kinematics: CornerKinematics
    sp_rotation: tuple = ()


_RADIAL_NAMES = ("lca_radial_y", "lca_radial_z", "uca_radial_y", "uca_radial_z")
_Q_NAMES = ("lca_slide", "lca_pivot", "uca_slide", "uca_pivot",
            "knuckle_roll", "knuckle_pitch", "knuckle_yaw")


def _curb_key(vehicle, **kw):
    return repr((dc.astuple(vehicle.suspension), dc.astuple(vehicle.tire), sorted(kw.items())))


_CURB_CACHE = {}


def solve_curb(vehicle, *, include_tread_ring_mass=True, static_wheel_load=None,
               lateral_force=True):
    """Solve the curb static equilibrium of the (left) corner; cached.

    The lower arm is held at ``suspension.curb_lca_angle`` while the strut
    free length and the six other coordinates are solved so that every
    generalised force vanishes under gravity and the static wheel load
    (inner tie rod at rack 0, tie-rod free length as in the vehicle file).
    """
    from scipy.optimize import root

    if static_wheel_load is None:
        static_wheel_load = default_static_wheel_load(
            vehicle, include_tread_ring_mass=include_tread_ring_mass)
    key = _curb_key(vehicle, ring=include_tread_ring_mass, load=static_wheel_load,
                    lateral=lateral_force)
    if key in _CURB_CACHE:
        return _CURB_CACHE[key]
    from pydrake.systems.framework import DiagramBuilder

    kin = kinematic_configuration(vehicle.suspension, lca_angle=vehicle.suspension.curb_lca_angle,
                                  rolling_radius=vehicle.tire.rolling_radius)
    L_strut = float(np.linalg.norm(kin.strut_lca - kin.strut_chassis))
    names = _Q_NAMES + (_RADIAL_NAMES if vehicle.suspension.radial_bushing_compliance else ())
    q_kin = dict.fromkeys(names, 0.0)
    q_kin["lca_pivot"] = kin.lca_angle
    q_kin["uca_pivot"] = kin.uca_angle
    guess = CurbSolution(q=q_kin, strut_free_length=L_strut + 2.0 * static_wheel_load /
                         vehicle.suspension.spring_stiffness, wheel_centre=kin.wheel_centre,
                         tie_rod_force=0.0, strut_force=0.0, upper_joint_gap=0.0,
                         alignment={}, kinematics=kin)
    builder = DiagramBuilder()
    model = add_suspension(builder, vehicle, sides=("left",),
                           include_tread_ring_mass=include_tread_ring_mass,
                           static_wheel_load=static_wheel_load, lateral_force=lateral_force,
                           curb=guess)
    builder.ExportInput(model.loads.GetInputPort("left_hub_force"), "hub_force")
    builder.ExportInput(model.loads.GetInputPort("rack_state"), "rack_state")
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    diagram.GetInputPort("hub_force").FixValue(ctx, np.zeros(2))
    diagram.GetInputPort("rack_state").FixValue(ctx, np.zeros(2))
    plant, loads = model.plant, model.loads
    pctx = plant.GetMyMutableContextFromRoot(ctx)
    lctx = loads.GetMyMutableContextFromRoot(ctx)
    idx = model.state_indices("left")
    free = [n for n in names if n != "lca_pivot"]
    nq = plant.num_positions()

    def unpack(z):
        x = np.zeros(2 * nq)
        x[idx["lca_pivot"]] = kin.lca_angle
        for n, val in zip(free, z[:-1], strict=True):
            x[idx[n]] = val
        return x, z[-1]

    def residual(z):
        x, L0 = unpack(z)
        plant.SetPositionsAndVelocities(pctx, x)
        lctx.get_mutable_numeric_parameter(0).SetAtIndex(0, L0)
        vdot = plant.EvalTimeDerivatives(pctx).get_vector().CopyToVector()[nq:]
        M = plant.CalcMassMatrix(pctx)
        return M @ vdot  # generalised force imbalance (N or N m)

    z0 = np.array([guess.q[n] for n in free] + [guess.strut_free_length])
    sol = root(residual, z0, method="hybr", options={"xtol": 1e-13})
    if not sol.success or np.max(np.abs(residual(sol.x))) > 1e-4:
        from nibble_drake.errors import SimulationError
        raise SimulationError(f"curb equilibrium did not converge: {sol.message}")
    x, L0 = unpack(sol.x)
    plant.SetPositionsAndVelocities(pctx, x)
    lctx.get_mutable_numeric_parameter(0).SetAtIndex(0, L0)
    q = {n: float(x[idx[n]]) for n in names}
    c = model.corners["left"]
    out = corner_report(ctx, model, "left")
    result = CurbSolution(q=q, strut_free_length=float(L0), wheel_centre=out["wheel_centre"],
                          tie_rod_force=out["tie_rod_force"], strut_force=out["strut_force"],
                          upper_joint_gap=out["upper_joint_gap"], alignment=out["alignment"],
                          kinematics=c.kin,
                          sp_rotation=(kin.camber_rotation, kin.caster_rotation))
    _CURB_CACHE[key] = result
    return result


def corner_report(ctx, model, side):
    """One corner's state of alignment at a diagram context (corner frame, SI).

    Returns a dict: ``wheel_centre`` (m), ``alignment`` (see :func:`alignment`),
    ``tie_rod_force`` (N, tension +), ``strut_force`` (N, compression +) and
    ``upper_joint_gap`` (m, norm of the loop-closure error).
    """
    plant, loads = model.plant, model.loads
    c = model.corners[side]
    pctx = plant.GetMyContextFromRoot(ctx)
    lctx = loads.GetMyContextFromRoot(ctx)
    Xk = plant.EvalBodyPoseInWorld(pctx, c.knuckle_body)
    Xu = plant.EvalBodyPoseInWorld(pctx, c.uca_body)
    R = Xk.rotation().matrix()
    p = Xk.translation()
    lbj = c.to_corner(p)
    ubj = c.to_corner(p + R @ c.upper_joint_K)
    wc = c.to_corner(p + R @ c.wheel_centre_K)
    spin = c.S @ (R @ c.spin_axis_K)
    gap = (p + R @ c.upper_joint_K) - (Xu.translation() + Xu.rotation().matrix() @ c.upper_joint_U)
    # kingpin axis: through the two ball-joint centres on the knuckle
    al = alignment(lower_joint=lbj, upper_joint=ubj, wheel_centre=wc, spin_axis=spin,
                   rolling_radius=loads._c["rolling_radius"])
    return {
        "wheel_centre": wc,
        "alignment": al,
        "tie_rod_force": float(loads.GetOutputPort(f"{side}_tie_rod_force").Eval(lctx)[0]),
        "strut_force": float(loads.GetOutputPort(f"{side}_strut_force").Eval(lctx)[0]),
        "upper_joint_gap": float(np.linalg.norm(gap)),
    }

