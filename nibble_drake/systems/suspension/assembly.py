"""The assembled suspension: the corner(s) with their loads system, and the curb solve.

:func:`add_suspension` adds the plant ("plant") with one or two corners and the loads
system ("suspension_loads") to a DiagramBuilder and returns its :class:`SuspensionModel`;
:data:`MIRROR_SIGNS` and :func:`side_coordinates` give the right corner's joint
coordinates from the left one's. The curb solve is here too because it and the assembly
need each other (one module, no import circle): :func:`solve_curb` finds the static
equilibrium on a one-corner assembly (a :class:`CurbSolution`, cached in ``_CURB_CACHE``)
and the assembly's defaults are that solution; :func:`default_static_wheel_load` is the
load it is solved under, :func:`corner_report` a corner's alignment and forces at a
context.

Units: SI (N, m, rad; joint coordinates m and rad); the curb in the left corner frame.
"""

import dataclasses as dc

import numpy as np
from pydrake.multibody.tree import (
    LinearSpringDamper,
    PrismaticJoint,
    SpatialInertia,
    UnitInertia,
)

from nibble_drake.errors import InputError
from nibble_drake.systems.suspension.corner import add_corner
from nibble_drake.systems.suspension.kinematics import (
    GRAVITY,
    SIDES,
    CornerKinematics,
    _side_sign,
    alignment,
    kinematic_configuration,
)
from nibble_drake.systems.suspension.loads import SuspensionLoads, _loads_constants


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



def add_suspension(builder, vehicle, *, sides=("left",), include_tread_ring_mass=True,
                   static_wheel_load=None, hub_force_size=2, lateral_force=True,
                   curb=None, toe_lock_stiffness=0.0, toe_lock_damping=0.0, speed=None,
                   strut_element=False, rack_mass=None, side_tires=None):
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
        side_tires: optional dict side -> :class:`~nibble_drake.params.TireParams`: that
            corner's lateral tire force reads its own tire's cornering and aligning
            stiffness and relaxation length (a tire at its own inflation pressure,
            :func:`~nibble_drake.systems.tire.pressure.side_tire`); the geometry (curb,
            contact point) stays the vehicle's tire's.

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
        tire = (side_tires or {}).get(side)
        if tire is not None and tire is not vehicle.tire:
            descr[-1]["lateral"] = {
                key: (getattr(tire, key) if lateral_force else 0.0)
                for key in ("cornering_stiffness", "aligning_stiffness", "relaxation_length")}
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
