"""The nonuniform rigid-ring tire as a Drake LeafSystem, and its setup helpers.

Holds :class:`NonuniformTire_` (a TemplateSystem: float, AutoDiffXd, Expression; its
float instantiation :data:`NonuniformTire`), which evaluates the
:class:`~nibble_drake.systems.tire.ring.RingModel` once per context for the full tire
and each blocked-force copy (:data:`SOURCES`), :func:`set_periodic_initial_state` (start
a tire on its hub-held periodic steady state) and :func:`make_tire` (the tire of one
corner of a vehicle at its operating point).

Units: SI (m, rad, m/s, N, N m, J); hub and ring vectors in the corner frame's wheel
plane (x forward, z up).
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from nibble_drake.params import Nonuniformity, TireParams
from nibble_drake.systems.tire.pressure import side_tire
from nibble_drake.systems.tire.ring import CONDITIONS, RingModel, _check_choice, ring_parameters

SOURCES = ("tread_mass", "runout", "stiffness_variation", "hub_motion")
"""The blocked-force copies carried when ``split_contributions`` is on."""


@TemplateSystem.define("NonuniformTire_")
def NonuniformTire_(T):
    """Scalar-type family of the nonuniform rigid-ring tire LeafSystem."""

    class Impl(LeafSystem_[T]):
        """The nonuniform rigid-ring tire (a TemplateSystem: float, AutoDiffXd, Expression).

        Input port:
            ``hub_state`` [x_H, z_H, xdot_H, zdot_H] (m, m/s): wheel-centre
            displacement from its nominal position and velocity, corner frame.

        Output ports:
            ``hub_force`` [Fx, Fz] (N): force of the tire on the hub, including
            the static load W (Fz) and the wheel weights' centrifugal force.
            ``hub_spin_torque`` [T] (N m): sidewall torque on the hub about the
            spin axis (spin direction positive).
            ``ring_state`` [x_T, z_T, phi_T, phi_H, xdot_T, zdot_T, phidot_T,
            phidot_H] (m, rad, m/s, rad/s): depends on state only.
            ``contact_force`` [Ft, Fn] (N): road on ring (Ft along +x, Fn up).
            ``hub_force_rim_mass`` [Fx, Fz] (N): the wheel weights' share.
            ``energy`` [kinetic, potential] (J): perturbation energies.
            ``sidewall`` [dx, dz, dth, dxdot, dzdot, dthdot, Fx1, Fx2, Fz1,
            Fz2, Mt1, Mt2]: deflections (m, rad), rates and Maxwell forces (N, N m).
            With ``split_contributions``: ``hub_force_tread_mass``,
            ``hub_force_runout``, ``hub_force_stiffness_variation`` (each the
            blocked force with the hub held and only that source acting) and
            ``hub_force_hub_motion`` (a uniform tire driven by the hub motion),
            all [Fx, Fz] N without the static load; to first order in the
            nonuniformities they sum with ``hub_force_rim_mass`` and W to
            ``hub_force``.
        """

        def _construct(self, tire=None, nonuniformity=None, speed=0.0, condition="road",
                       hub_spin=None, static_load=0.0, model="integration",
                       time_variant=True, split_contributions=False, converter=None):
            LeafSystem_[T].__init__(self, converter)
            tire = TireParams() if tire is None else tire
            nonuniformity = Nonuniformity() if nonuniformity is None else nonuniformity
            if hub_spin is None:
                hub_spin = "free" if condition == "road" else "driven"
            self._args = (tire, nonuniformity, speed, condition, hub_spin, static_load,
                          model, time_variant, split_contributions)
            self.model = RingModel(ring=ring_parameters(tire, model), nonuniformity=nonuniformity,
                                   speed=speed, condition=condition, hub_spin=hub_spin,
                                   static_load=static_load, time_variant=time_variant)
            self.split = bool(split_contributions)
            nb = self.model.block_size
            self._nblocks = 1 + (len(SOURCES) if self.split else 0)
            self.DeclareContinuousState(nb * self._nblocks)
            self._hub = self.DeclareVectorInputPort("hub_state", 4)
            deps = {self.xc_ticket(), self.time_ticket(),
                    self.input_port_ticket(self._hub.get_index())}
            # One evaluation of the equations per context, shared by the derivatives
            # and every output (a list: the full tire, then the blocked copies).
            self._evaluation = self.DeclareCacheEntry(
                "tire equations evaluated", ValueProducer(
                    allocate=lambda: AbstractValue.Make([]), calc=self._calc_evaluation),
                prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("hub_force", 2, self._calc_hub_force,
                                         prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("hub_spin_torque", 1, self._calc_torque,
                                         prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("ring_state", 8, self._calc_ring_state,
                                         prerequisites_of_calc={self.xc_ticket()})
            self.DeclareVectorOutputPort("contact_force", 2, self._calc_contact,
                                         prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("hub_force_rim_mass", 2, self._calc_rim,
                                         prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("energy", 2, self._calc_energy,
                                         prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("sidewall", 12, self._calc_sidewall,
                                         prerequisites_of_calc=deps)
            if self.split:
                for i, name in enumerate(SOURCES):
                    self.DeclareVectorOutputPort(
                        f"hub_force_{name}", 2,
                        lambda context, output, i=i: self._calc_copy(context, output, i),
                        prerequisites_of_calc=deps)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._args, converter=converter)

        # ------------------------------------------------------ evaluation
        def _calc_evaluation(self, context, value):
            m = self.model
            nb = m.block_size
            x = context.get_continuous_state_vector().CopyToVector()
            t = context.get_time()
            hub = self._hub.Eval(context)
            results = [m.evaluate(t, x[:nb], hub)]
            if self.split:
                for i, name in enumerate(SOURCES):
                    block = x[nb * (i + 1):nb * (i + 2)]
                    if name == "hub_motion":
                        results.append(m.evaluate(t, block, hub, sources=()))
                    else:
                        results.append(m.evaluate(t, block, None, sources=(name,),
                                                  with_hub=False))
            value.set_value(results)

        def _main(self, context):
            return self._evaluation.Eval(context)[0]

        def _copy(self, context, i):
            return self._evaluation.Eval(context)[i + 1]

        def DoCalcTimeDerivatives(self, context, derivatives):
            xdot = []
            for r in self._evaluation.Eval(context):
                xdot += list(r["xdot"])
            derivatives.get_mutable_vector().SetFromVector(np.array(xdot))

        def _calc_hub_force(self, context, output):
            output.SetFromVector(np.array(self._main(context)["hub_force"]))

        def _calc_torque(self, context, output):
            output.SetFromVector(np.array([self._main(context)["hub_spin_torque"]]))

        def _calc_ring_state(self, context, output):
            m = self.model
            x = context.get_continuous_state_vector().CopyToVector()
            q, qd = x[:m.n], x[m.n:2 * m.n]
            output.SetFromVector(np.array(m._phys(list(q)) + m._phys(list(qd))))

        def _calc_contact(self, context, output):
            output.SetFromVector(np.array(self._main(context)["contact_force"]))

        def _calc_rim(self, context, output):
            output.SetFromVector(np.array(self._main(context)["rim_force"]))

        def _calc_energy(self, context, output):
            r = self._main(context)
            output.SetFromVector(np.array([r["kinetic"], r["potential"]]))

        def _calc_sidewall(self, context, output):
            r = self._main(context)
            output.SetFromVector(np.array(list(r["deflection"]) + list(r["deflection_rate"])
                                          + list(r["maxwell"])))

        def _calc_copy(self, context, output, i):
            r = self._copy(context, i)
            f = r["hub_force"]
            output.SetFromVector(np.array([f[0], f[1] - self.model.static_load]))

    return Impl


NonuniformTire = NonuniformTire_[None]
"""The tire LeafSystem for float (``NonuniformTire_[AutoDiffXd]`` etc. for others)."""


def set_periodic_initial_state(tire_system, context):
    """Set a tire's continuous state (in its own or a Diagram's context) to the
    hub-held periodic steady state of its time-invariant twin, at the context's
    time (see :meth:`RingModel.periodic_block`)."""
    m = tire_system.model
    t0 = context.get_time()
    blocks = [m.periodic_block(t0=t0)]
    if tire_system.split:
        for name in SOURCES:
            blocks.append(np.zeros(m.block_size) if name == "hub_motion"
                          else m.periodic_block(t0=t0, sources=(name,)))
    tire_system.GetMyMutableContextFromRoot(context).SetContinuousState(np.concatenate(blocks))


def make_tire(vehicle, side="left", *, condition=None, speed=None, **options):
    """The tire of one corner of a vehicle at its operating point.

    Args:
        vehicle: :class:`~nibble_drake.params.Vehicle`.
        side: "left" or "right" (which ``operating`` nonuniformity).
        condition: "road" or "shop" (default ``vehicle.operating.condition``).
        speed: m/s (default ``vehicle.operating.speed``).
        options: passed to :class:`NonuniformTire_` (hub_spin, model, ...).

    The static load is ``suspension.corner_load`` on the road, 0 in the shop. The tire is
    that side's at its inflation pressure (:func:`~nibble_drake.systems.tire.pressure.
    side_tire`; the vehicle's tire itself at the reference pressure), so the wheel turns at
    ``speed / R_e`` of its own rolling radius.
    """
    _check_choice("side", side, ("left", "right"))
    op = vehicle.operating
    condition = op.condition if condition is None else condition
    _check_choice("condition", condition, CONDITIONS)
    load = vehicle.suspension.corner_load if condition == "road" else 0.0
    options.setdefault("static_load", load)
    return NonuniformTire(tire=side_tire(vehicle, side), nonuniformity=getattr(op, side),
                          speed=op.speed if speed is None else speed, condition=condition,
                          **options)
