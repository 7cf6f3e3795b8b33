"""The loads system: strut, tie rods, hub forces, lateral tire force and toe lock.

:class:`SuspensionLoads` (the TemplateSystem :class:`SuspensionLoads_`: float, AutoDiffXd,
Expression) reads the corner plant's body poses and velocities and the rack state and
applies, through the plant's applied-spatial-force input, what the plant's joints do not
carry: the strut spring-damper, the tie rods, the hub force at the wheel centre (tire
input plus static wheel load), the lateral tire force and its aligning moment at the
contact point, and an optional toe lock about the kingpin. The lateral force's law and
its relaxation state are the helpers of :mod:`~nibble_drake.systems.suspension.lateral`.
:func:`_loads_constants` gathers the constants the system reads from the vehicle.

Units: SI (N, N m, m, m/s, rad, rad/s); corner-frame vectors (x forward, y outboard,
z up), world frame = vehicle frame (y to the vehicle's left).
"""

import functools
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform_
from pydrake.math import atan2 as d_atan2
from pydrake.math import sqrt as d_sqrt
from pydrake.multibody.math import SpatialForce_, SpatialVelocity_
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from nibble_drake.errors import InputError
from nibble_drake.systems.suspension.lateral import (
    contact_loads,
    contact_point_K,
    lag_rate,
    lateral_force,
    relaxes,
    toe_rate,
)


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
        ``K_M`` acts on the same lagged slip ``-F_y / C_alpha``. The equations are the
        helpers of :mod:`~nibble_drake.systems.suspension.lateral`.
        """

        def _construct(self, corners, consts, strut_free_lengths, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._args = (corners, consts, strut_free_lengths)
            self._corners = corners
            self._c = consts
            # Each corner's lateral tire constants: the vehicle's, or its own tire's
            # (``lateral`` of the corner description: a tire at its own pressure).
            self._ci = [{**consts, **c.get("lateral", {})} for c in corners]
            if len({relaxes(ci) for ci in self._ci}) > 1:
                raise InputError("tire.relaxation_length: both corners' tires relax or "
                                 "neither (one lag state per corner)")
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
            self._relax = relaxes(self._ci[0]) if self._ci else relaxes(consts)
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
            R, p, w, v = self._kin(context, i)
            toe = self._toe(R, c)
            cp_K = contact_point_K(self._ci[i], c, R, p)
            lag = context.get_continuous_state_vector().GetAtIndex(i) if self._relax else None
            fy = lateral_force(self._ci[i], toe, lag)
            if not rates:
                return fy, None, toe, None, cp_K
            _, v_cp = self._point(R, p, w, v, cp_K)
            return fy, (c["S"] @ v_cp)[1], toe, toe_rate(c, R, w), cp_K

        def DoCalcTimeDerivatives(self, context, derivatives):
            if not self._relax:
                return
            x = context.get_continuous_state_vector()
            out = []
            for i in range(len(self._corners)):
                _, v_cp, _, dtoe, _ = self._lateral(context, i)
                out.append(lag_rate(self._ci[i], dtoe, v_cp, x.GetAtIndex(i)))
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
                m_al, f_lat = contact_loads(self._ci[i], c, fy_c, toe)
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
