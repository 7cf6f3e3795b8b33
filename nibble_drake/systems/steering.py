"""Hydraulic rack-and-pinion steering (thesis ch. 5, eq. 5.8-5.12, after Cherian).

Bodies and coordinates (SI):

- rack (with the tie rods), mass ``M_r``: axial displacement ``x`` (m), positive toward
  the vehicle's left;
- rack housing on its chassis bushing ``K_h``, ``C_h``: axial displacement ``y`` (m);
- pinion, inertia ``I_p``: angle ``theta_p`` (rad). The ideal mesh ``r_p theta_p = x``
  (eq. 5.12) is a holonomic constraint, eliminated: the pinion inertia adds
  ``I_p / r_p^2`` to the rack and the mesh force ``F_p`` is reported, not integrated;
- steering wheel with the lumped column, inertia ``I_sw``: angle ``theta_sw`` (rad),
  on the column-mount bushing ``K_b2`` and bearings ``C_b2`` to ground, tied to the
  pinion by the torsion bar ``K_tbar``, ``C_tbar`` (+ the column structural damping
  ``C_sc``, lumped with it).

Forces, with the torsion-bar windup ``w = theta_sw - theta_p``:

    (M_r + I_p/r_p^2) x'' = F_tr - f_rh - C_d (x' - y') - B w + (K_tbar w + C w')/r_p - K_o x
    M_h y''               = f_rh + C_d (x' - y') + B w - K_h y - C_h y'
    I_sw theta_sw''       = -(K_tbar w + C w') - K_b2 theta_sw - C_b2 theta_sw' - f_rp

``F_tr`` is the net tie-rod force on the rack along +x (input ``tie_rod_force``),
``f_rh`` the rack-housing friction force (on the rack along -x, on the housing along +x)
and ``f_rp`` the rack-pinion compliant-friction torque, which the thesis lets act on the
steering-wheel side (eq. 5.11), reacted by ground; both come from the friction systems
(:mod:`nibble_drake.systems.friction`) and read as 0 when unconnected. ``B`` is the
thesis's linear assist rate (N/rad, rack force per torsion-bar windup), with the thesis's
signs. ``K_o`` is ``other_side_stiffness`` (corner model; 0 in the rig).

With ``external_rack`` the rack is a body of a MultibodyPlant (a prismatic joint, mass
``M_r + I_p / r_p^2``, the tie rods as force elements of that plant): the system's state is
then ``[y, theta_sw, y', theta_sw']``, the rack's ``[x, x']`` and ``x''`` are inputs
(``rack_state``, ``rack_acceleration``), and the output ``rack_generalized_force`` is the
right-hand side of the rack's equation above without ``F_tr`` (N, along +x), for the plant's
rack joint. Same matrices, same equations; every other output is the same. The compiled
vehicle is traced from that arrangement (:mod:`nibble_drake.systems.plant_compiled`).
"""

import numpy as np
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from nibble_drake.params import SteeringParams

STATE_NAMES = ("x_rack", "y_housing", "theta_sw", "xdot_rack", "ydot_housing", "thetadot_sw")


def steering_matrices(p: SteeringParams):
    """Mass, stiffness and damping matrices (M, K, C) of the steering alone, q = [x, y, theta_sw].

    Friction forces excluded; the assist rate ``B`` makes K non-symmetric. Units: kg,
    kg m^2, N/m, N/rad, N m/rad, N s/m, N m s/rad.
    """
    rp = p.pinion_radius
    M = np.diag([p.rack_mass + p.pinion_inertia / rp**2, p.housing_mass, p.sw_inertia])
    K = np.zeros((3, 3))
    C = np.zeros((3, 3))
    # windup w = theta_sw - x / r_p; generalised-force direction a.
    a = np.array([-1.0 / rp, 0.0, 1.0])
    K += p.torsion_bar_stiffness * np.outer(a, a)
    C += (p.torsion_bar_damping + p.column_damping) * np.outer(a, a)
    rel = np.array([1.0, -1.0, 0.0])  # x - y
    C += p.hydraulic_damping * np.outer(rel, rel)
    # Assist: +B w on the rack's "-" side of the EOM -> rack row +B a, housing row -B a.
    K[0, :] += p.assist_rate * a
    K[1, :] -= p.assist_rate * a
    K[1, 1] += p.housing_stiffness
    C[1, 1] += p.housing_damping
    K[2, 2] += p.column_mount_stiffness
    C[2, 2] += p.column_bearing_damping
    K[0, 0] += p.other_side_stiffness
    return M, K, C


@TemplateSystem.define("Steering_")
def Steering_(T):
    """Rack, housing, pinion (constrained) and steering wheel; see the module docstring."""

    class Impl(LeafSystem_[T]):
        def _construct(self, params: SteeringParams = None, external_rack=False,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            p = params if params is not None else SteeringParams()
            self._params = p
            self._external = bool(external_rack)
            self._M, self._K, self._C = steering_matrices(p)
            self._Minv = np.diag(1.0 / np.diag(self._M))
            if self._external:
                self.DeclareContinuousState(2, 2, 0)
                self._rack_in = self.DeclareVectorInputPort("rack_state", 2)
                self._rack_acc_in = self.DeclareVectorInputPort("rack_acceleration", 1)
                self.DeclareVectorOutputPort("rack_generalized_force", 1,
                                             self._calc_rack_force)
            else:
                self.DeclareContinuousState(3, 3, 0)
            self._tie_rod = self.DeclareVectorInputPort("tie_rod_force", 1)
            self._f_rh = self.DeclareVectorInputPort("rack_housing_friction_force", 1)
            self._f_rp = self.DeclareVectorInputPort("rack_pinion_friction_torque", 1)
            xc = ({self.xc_ticket(), self.input_port_ticket(self._rack_in.get_index())}
                  if self._external else {self.xc_ticket()})
            rp = p.pinion_radius

            def state_out(name, size, fn):
                self.DeclareVectorOutputPort(
                    name, size, lambda c, o: o.SetFromVector(fn(self._x(c))),
                    prerequisites_of_calc=xc)

            state_out("state", 6, lambda s: s)
            state_out("rack_state", 2, lambda s: np.array([s[0], s[3]]))
            state_out("housing_state", 2, lambda s: np.array([s[1], s[4]]))
            state_out("pinion_state", 2, lambda s: np.array([s[0] / rp, s[3] / rp]))
            state_out("steering_wheel_state", 2, lambda s: np.array([s[2], s[5]]))
            state_out("sw_angular_rate", 1, lambda s: np.array([s[5]]))
            state_out("pinion_angular_rate", 1, lambda s: np.array([s[3] / rp]))
            state_out("rack_housing_relative_state", 2,
                      lambda s: np.array([s[0] - s[1], s[3] - s[4]]))
            state_out("torsion_bar_windup", 1, lambda s: np.array([s[2] - s[0] / rp]))
            state_out("energy", 1, lambda s: np.array([self._energy(s)]))
            self.DeclareVectorOutputPort("accelerations", 3, self._calc_acc)
            for name, i in (("rack_acceleration", 0), ("rack_housing_acceleration", 1),
                            ("sw_angular_acceleration", 2)):
                self.DeclareVectorOutputPort(
                    name, 1, lambda c, o, i=i: o.SetAtIndex(0, self._acc(c)[i]))
            self.DeclareVectorOutputPort(
                "pinion_angular_acceleration", 1,
                lambda c, o: o.SetAtIndex(0, self._acc(c)[0] / rp))
            self.DeclareVectorOutputPort("mesh_force", 1, self._calc_mesh_force)
            self.DeclareVectorOutputPort("power", 2, self._calc_power)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._params, other._external, converter=converter)

        # ------------------------------------------------------------ helpers
        def _x(self, context):
            """[x, y, theta_sw, x', y', theta_sw'] (the rack from the input if external)."""
            s = context.get_continuous_state_vector().CopyToVector()
            if not self._external:
                return s
            r = self._rack_in.Eval(context)
            return np.array([r[0], s[0], s[1], r[1], s[2], s[3]])

        def _input(self, port, context):
            if port.HasValue(context):
                return port.Eval(context)[0]
            return 0.0

        def _forces(self, context):
            """Generalised external forces [rack N, housing N, wheel N m]."""
            f_tr = self._input(self._tie_rod, context)
            f_rh = self._input(self._f_rh, context)
            f_rp = self._input(self._f_rp, context)
            return np.array([f_tr - f_rh, f_rh, -f_rp])

        def _rhs(self, context):
            s = self._x(context)
            q, v = s[:3], s[3:]
            return self._forces(context) - self._K @ q - self._C @ v

        def _acc(self, context):
            acc = self._Minv @ self._rhs(context)
            if self._external:  # the rack's acceleration is the plant's
                acc = np.array([self._rack_acc_in.Eval(context)[0], acc[1], acc[2]])
            return acc

        def _calc_rack_force(self, context, output):
            """N: the rack equation's right-hand side without the tie rods' force."""
            rhs = self._rhs(context)
            output.SetAtIndex(0, rhs[0] - self._input(self._tie_rod, context))

        def _energy(self, s):
            """Kinetic + elastic energy (J) of the steering's own springs (not friction)."""
            p = self._params
            q, v = s[:3], s[3:]
            w = q[2] - q[0] / p.pinion_radius
            kinetic = 0.5 * (self._M[0, 0] * v[0] ** 2 + self._M[1, 1] * v[1] ** 2
                             + self._M[2, 2] * v[2] ** 2)
            elastic = 0.5 * (p.torsion_bar_stiffness * w**2 + p.housing_stiffness * q[1] ** 2
                             + p.column_mount_stiffness * q[2] ** 2
                             + p.other_side_stiffness * q[0] ** 2)
            return kinetic + elastic

        # ------------------------------------------------------------ calcs
        def DoCalcTimeDerivatives(self, context, derivatives):
            s = self._x(context)
            if self._external:
                acc = self._Minv @ self._rhs(context)
                derivatives.get_mutable_vector().SetFromVector(
                    np.array([s[4], s[5], acc[1], acc[2]]))
                return
            derivatives.get_mutable_vector().SetFromVector(
                np.concatenate([s[3:], self._acc(context)]))

        def _calc_acc(self, context, output):
            output.SetFromVector(self._acc(context))

        def _calc_mesh_force(self, context, output):
            """F_p (N): the ideal-mesh constraint force of eq. 5.10 on the pinion."""
            p = self._params
            s = self._x(context)
            rp = p.pinion_radius
            w = s[2] - s[0] / rp
            wdot = s[5] - s[3] / rp
            torque = (p.torsion_bar_stiffness * w
                      + (p.torsion_bar_damping + p.column_damping) * wdot)
            output.SetAtIndex(0, (p.pinion_inertia * self._acc(context)[0] / rp - torque) / rp)

        def _calc_power(self, context, output):
            """[viscous dissipation W (>= 0), assist power input W] of the steering."""
            p = self._params
            s = self._x(context)
            v = s[3:]
            dissipation = v @ (self._C @ v)
            w = s[2] - s[0] / p.pinion_radius
            assist = -p.assist_rate * w * (v[0] - v[1])
            output.SetFromVector(np.array([dissipation, assist]))

    return Impl


Steering = Steering_[None]
"""The steering system for T = float."""

__all__ = ["Steering", "Steering_", "steering_matrices", "STATE_NAMES"]
