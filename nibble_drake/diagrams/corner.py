"""The integrated vehicle model: tire + suspension plant + steering + friction.

One continuous Diagram, solved by one error-controlled integrator (no
exchange delay, unlike the thesis's co-simulation in
:mod:`nibble_drake.diagrams.cosim`). The subsystems stay modular and talk only
through named ports::

    tire.hub_force ──> suspension_loads.{side}_hub_force
    suspension_loads.{side}_hub_state ──> tire.hub_state
    suspension_loads.rack_force ──> steering.tie_rod_force
    steering.rack_state ──> suspension_loads.rack_state
    steering <──> friction (rack-housing, rack-pinion)

:func:`build_vehicle_model` builds one corner (``sides=("left",)``, the
thesis's quarter-car case) or the front axle (``("left", "right")``, both tie
rods on one rack; see :mod:`nibble_drake.diagrams.front_axle`). In the
one-corner model the rack's other end is held by the documented equivalent of
the far side (:func:`far_side_equivalent`): a spring
``steering.other_side_stiffness`` equal to the static rack stiffness of the
mirrored corner (tie rod in series with the knuckle's toe restraint, computed
when the vehicle file leaves it at 0) and the far tie rod's static load.

Exported inputs (external forces, zero in a normal run; for FRFs):
``hub_force_input_{side}`` ([Fx, Fz] N on the hub, added to the tire's) and
``rack_force_input`` (N on the rack along +x_rack).

Exported outputs are named after the Appendix D channels (SI units):
``sw_angular_acceleration`` (rad/s^2), ``sw_angular_rate``,
``pinion_angular_rate`` (rad/s), ``tie_rod_force_{side}`` (N, tension +),
``rack_acceleration``, ``rack_housing_acceleration``,
``uca_acceleration_x/y_{side}``, ``lca_acceleration_x/y_{side}`` (m/s^2, at
the arm's centre of mass, corner frame), ``knuckle_yaw_rate_{side}`` (rad/s,
about the kingpin axis), ``hub_force_{side}`` ([Fx, Fz] N), ``wheel_angle_{side}``
(rad), ``toe_angle_{side}`` (rad). For one corner the un-suffixed
``uca_acceleration_x`` etc. are exported too.
"""

import dataclasses as dc
import functools

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform_
from pydrake.multibody.math import SpatialAcceleration_, SpatialVelocity_
from pydrake.systems.framework import DiagramBuilder, LeafSystem_
from pydrake.systems.primitives import Adder, ConstantVectorSource, Linearize, MatrixGain
from pydrake.systems.scalar_conversion import TemplateSystem

from nibble_drake.errors import InputError
from nibble_drake.systems.compiled import check_leaf
from nibble_drake.systems.force_variation import ForceVariationSource
from nibble_drake.systems.friction import add_steering_friction
from nibble_drake.systems.plant_compiled import compile_plant_diagram
from nibble_drake.systems.steering import Steering, steering_matrices
from nibble_drake.systems.suspension import add_suspension, default_static_wheel_load
from nibble_drake.systems.tire import NonuniformTire, set_periodic_initial_state
from nibble_drake.systems.tire.pressure import side_tire

CONDITIONS = ("road", "shop")
SIDES = ("left", "right")


# ------------------------------------------------------------ instruments
@TemplateSystem.define("ArmInstruments_")
def ArmInstruments_(T):
    """Accelerometers on the control arms and the kingpin rate gyro of each corner."""

    class Impl(LeafSystem_[T]):
        """Kinematic instruments read off the plant (a TemplateSystem).

        Inputs: ``body_poses``, ``body_spatial_velocities``,
        ``body_spatial_accelerations`` (the plant's abstract outputs).
        Outputs per side: ``uca_acceleration_{side}`` and
        ``lca_acceleration_{side}`` ([x, y] m/s^2 at the arm's centre of mass,
        corner frame: x forward, y outboard), ``knuckle_yaw_rate_{side}``
        (rad/s, knuckle angular velocity about its kingpin axis).
        """

        def _construct(self, corners=(), converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._corners = list(corners)
            self._poses = self.DeclareAbstractInputPort(
                "body_poses", AbstractValue.Make([RigidTransform_[T]()]))
            self._vels = self.DeclareAbstractInputPort(
                "body_spatial_velocities", AbstractValue.Make([SpatialVelocity_[T]()]))
            self._accs = self.DeclareAbstractInputPort(
                "body_spatial_accelerations",
                AbstractValue.Make([SpatialAcceleration_[T]()]))
            for i, c in enumerate(self._corners):
                side = c["side"]
                for arm in ("uca", "lca"):
                    self.DeclareVectorOutputPort(
                        f"{arm}_acceleration_{side}", 2,
                        functools.partial(self._calc_arm, i, arm))
                self.DeclareVectorOutputPort(
                    f"knuckle_yaw_rate_{side}", 1, functools.partial(self._calc_yaw, i),
                    prerequisites_of_calc={
                        self.input_port_ticket(self._poses.get_index()),
                        self.input_port_ticket(self._vels.get_index())})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._corners, converter=converter)

        def _calc_arm(self, i, arm, context, output):
            c = self._corners[i]
            b = c[f"{arm}_body"]
            X = self._poses.Eval(context)[b]
            V = self._vels.Eval(context)[b]
            A = self._accs.Eval(context)[b]
            p_cm_W = X.rotation().multiply(np.asarray(c[f"{arm}_com"]))
            a = A.Shift(p_cm_W, V.rotational()).translational()
            S = c["S"]  # corner frame -> world (mirror for the right side)
            a_c = S.T @ np.array([a[0], a[1], a[2]])
            output.SetFromVector(np.array([a_c[0], a_c[1]]))

        def _calc_yaw(self, i, context, output):
            c = self._corners[i]
            X = self._poses.Eval(context)[c["knuckle_body"]]
            V = self._vels.Eval(context)[c["knuckle_body"]]
            axis = X.rotation().multiply(np.asarray(c["kingpin_K"]))
            w = V.rotational()
            # Rate about the kingpin, sign as toe-in positive for the left side.
            rate = (w[0] * axis[0] + w[1] * axis[1] + w[2] * axis[2]) * c["sign"]
            output.SetFromVector(np.array([rate]))

    return Impl


ArmInstruments = ArmInstruments_[None]


@TemplateSystem.define("WheelAngle_")
def WheelAngle_(T):
    """The prescribed wheel rotation angle Omega t + angle0 (rad)."""

    class Impl(LeafSystem_[T]):
        """Output ``wheel_angle`` (rad) = ``omega`` t + ``angle0`` (a TemplateSystem)."""

        def _construct(self, omega=0.0, angle0=0.0, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._args = (float(omega), float(angle0))
            self.DeclareVectorOutputPort(
                "wheel_angle", 1,
                lambda c, o: o.SetFromVector(np.array([omega * c.get_time() + angle0])),
                prerequisites_of_calc={self.time_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._args, converter=converter)

    return Impl


WheelAngle = WheelAngle_[None]


# ------------------------------------------------------------------ model
@dc.dataclass
class VehicleModel:
    """A built corner or front-axle Diagram and its handles.

    Attributes:
        diagram: the Diagram (outputs named after the Appendix D channels).
        sides: the corners present.
        plant, suspension: the MultibodyPlant and the suspension model handles.
        tires: dict side -> tire system.
        steering: the steering system; friction: dict of friction systems.
        speed: m/s; wheel_hz: first wheel order of the first side (left), Hz;
        condition: road|shop.
        wheel_hz_by_side: dict side -> that wheel's first order, Hz (v / R_e of its tire
            at its own inflation pressure: the two differ when the pressures do, and the
            relative phase of the two first orders then drifts at their difference).
        friction_model: iwan|thesis|linear.
        leaf: "python" (the Python leaf systems; ``tires``, ``steering``,
            ``friction`` and ``suspension.loads`` are subsystems of ``diagram``) or
            "compiled" (``diagram`` is the compiled form of :attr:`python`, the Python
            model it was traced from: same ports, same state with dummy states appended,
            :func:`~nibble_drake.systems.plant_compiled.compile_plant_diagram`; the
            handles above are the Python model's).
        python: for a compiled model, the Python :class:`VehicleModel` (default form)
            whose state layout it shares through :attr:`layout`.
        layout: for a compiled model, an index array: compiled state ``k`` (before the
            dummy states) is the Python model's state ``layout[k]`` (the rack's coordinate
            is a plant state in the compiled form, a steering state in the Python one).
    """

    diagram: object
    sides: tuple
    plant: object
    suspension: object
    tires: dict
    steering: object
    friction: dict
    speed: float
    wheel_hz: float
    condition: str
    friction_model: str
    vehicle: object
    leaf: str = "python"
    python: object = None
    layout: object = None  # compiled: index into the Python state of each compiled state
    wheel_hz_by_side: dict = None  # side -> Hz

    def default_context(self):
        """A context at the consistent initial state: curb, tire periodic, rack centred,
        the external force inputs fixed at zero."""
        ctx = self.diagram.CreateDefaultContext()
        self.fix_inputs(ctx)
        self.set_initial_state(ctx)
        return ctx

    def fix_inputs(self, ctx):
        """Fix the exported external-force inputs (``hub_force_input_{side}``,
        ``rack_force_input``) of a root context at zero."""
        for i in range(self.diagram.num_input_ports()):
            port = self.diagram.get_input_port(i)
            port.FixValue(ctx, np.zeros(port.size()))
        return ctx

    def set_initial_state(self, ctx):
        """Curb configuration of the plant, periodic hub-held tire state, friction unloaded."""
        if self.leaf == "compiled":
            pctx = self.python.diagram.CreateDefaultContext()
            pctx.SetTime(ctx.get_time())  # the tire's periodic state is taken at this time
            self.python.set_initial_state(pctx)
            self.set_python_state(ctx, pctx.get_continuous_state_vector().CopyToVector())
            return ctx
        plant_ctx = self.plant.GetMyMutableContextFromRoot(ctx)
        self.suspension.set_curb_state(plant_ctx)
        for tire in self.tires.values():
            if isinstance(tire, NonuniformTire):  # not an HSU force-variation source
                set_periodic_initial_state(tire, ctx)
        return ctx

    def set_python_state(self, ctx, x):
        """Write a state of the Python model's layout into the model's part of ``ctx`` (its
        own context or a root context that contains it; a compiled model's dummy states
        after it are 0)."""
        x = np.asarray(x, dtype=float)
        if self.layout is not None:
            x = x[self.layout]
        sub = self.diagram.GetMyMutableContextFromRoot(ctx)
        n = sub.num_continuous_states()
        sub.SetContinuousState(np.concatenate([x, np.zeros(n - x.size)]))

    def python_state(self, ctx):
        """The model's state in ``ctx`` (own or root context) in the Python model's layout."""
        x = self.diagram.GetMyContextFromRoot(ctx).get_continuous_state_vector().CopyToVector()
        return self.to_python_layout(x)

    def to_python_layout(self, vector):
        """A vector over this model's states (a state or its time derivative) in the Python
        model's layout (a compiled model's dummy states dropped)."""
        vector = np.asarray(vector)
        if self.layout is None:
            return vector[:self.diagram.num_continuous_states()]
        out = np.zeros(self.layout.size, dtype=vector.dtype)
        out[self.layout] = vector[:self.layout.size]
        return out

    def output_names(self):
        """Names of the exported output ports."""
        return [self.diagram.get_output_port(i).get_name()
                for i in range(self.diagram.num_output_ports())]


def _layout(py, source):
    """Index of each state of ``source`` (rack in the plant) in ``py``'s state vector."""
    def offsets(vm):
        out, k = {}, 0
        for system in vm.diagram.GetSystems():
            out[system.get_name()] = k
            k += system.num_continuous_states()
        return out, k

    op, n = offsets(py)
    os_, m = offsets(source)
    if n != m:
        raise AssertionError(f"state layouts differ in size: {n} vs {m}")
    perm = np.full(n, -1)
    names_py = py.plant.GetStateNames()
    index_py = {name: i for i, name in enumerate(names_py)}
    steer = op["steering"]
    rack = {"q": steer + 0, "v": steer + 3}  # x_rack, xdot_rack in the Python steering
    for k, name in enumerate(source.plant.GetStateNames()):
        if name in index_py:
            perm[os_["plant"] + k] = op["plant"] + index_py[name]
        else:  # the rack joint: its position, then its velocity
            perm[os_["plant"] + k] = rack["q" if name.endswith("_x") else "v"]
    for k, i in enumerate((1, 2, 4, 5)):  # y, theta_sw and their rates
        perm[os_["steering"] + k] = steer + i
    for system in source.diagram.GetSystems():
        name = system.get_name()
        if name in ("plant", "steering"):
            continue
        for k in range(system.num_continuous_states()):
            perm[os_[name] + k] = op[name] + k
    if np.any(perm < 0) or np.unique(perm).size != n:
        raise AssertionError("the compiled state layout is not a permutation")
    return perm


def far_side_equivalent(vehicle, *, condition="road"):
    """The far side of the rack, as seen from it: (stiffness N/m, preload N).

    The one-corner model holds the rack's far end by the mirrored corner's
    static behaviour: its rack stiffness (rack force per unit rack
    displacement with the knuckle free to find its new static equilibrium:
    the tie rod in series with the toe restraint of the lateral tire force and
    the suspension), from the DC gain of the linearised corner with the tie
    rod's inner end driven; and its static tie-rod load on the rack at curb,
    which by symmetry cancels the near side's, so that the curb is a static
    equilibrium with the rack centred, as on the truck. Static, so without the
    lateral force's relaxation (which settles on the steady force when rolling and
    has no static state when standing).
    """
    vehicle = dc.replace(vehicle, tire=dc.replace(vehicle.tire, relaxation_length=0.0))
    builder = DiagramBuilder()
    model = add_suspension(builder, vehicle, sides=("left",), include_tread_ring_mass=True,
                           lateral_force=(condition == "road"))
    builder.ExportInput(model.loads.GetInputPort("left_hub_force"), "hub_force")
    builder.ExportInput(model.loads.GetInputPort("rack_state"), "rack_state")
    builder.ExportOutput(model.loads.GetOutputPort("rack_force"), "rack_force")
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    model.set_curb_state(model.plant.GetMyMutableContextFromRoot(ctx))
    diagram.GetInputPort("hub_force").FixValue(ctx, np.zeros(2))
    diagram.GetInputPort("rack_state").FixValue(ctx, np.zeros(2))
    preload = float(diagram.GetOutputPort("rack_force").Eval(ctx)[0])
    lin = Linearize(diagram, ctx, input_port_index=diagram.GetInputPort("rack_state").get_index(),
                    output_port_index=diagram.GetOutputPort("rack_force").get_index(),
                    equilibrium_check_tolerance=np.inf)
    A, B, C, D = lin.A(), lin.B(), lin.C(), lin.D()
    dc_gain = D - C @ np.linalg.solve(A, B)
    return float(-dc_gain[0, 0]), -preload  # the far side pulls the other way


def far_side_rack_stiffness(vehicle, *, condition="road"):
    """N/m: the far side's static rack stiffness (see :func:`far_side_equivalent`)."""
    return far_side_equivalent(vehicle, condition=condition)[0]


def build_vehicle_model(vehicle, *, sides=("left",), speed=None, condition=None,
                        friction=None, nonuniformity=None, split_contributions=False,
                        force_variation=None, leaf="python", strut_element=False,
                        rack_in_plant=False):
    """Build the integrated corner / front-axle Diagram.

    Args:
        vehicle: :class:`~nibble_drake.params.Vehicle`.
        sides: ("left",) for the one-corner model, ("left", "right") for the axle.
        speed: m/s; default ``vehicle.operating.speed``.
        condition: "road" (contact patch, lateral tire force) or "shop" (on jack
            stands: no contact, no lateral force, suspension held at curb
            height by the cables, modelled as the static wheel load at the hub);
            default ``vehicle.operating.condition``.
        friction: "iwan" | "thesis" | "linear"; default ``vehicle.friction.model``.
        nonuniformity: dict side -> :class:`~nibble_drake.params.Nonuniformity`;
            default ``vehicle.operating.left/right``.
        split_contributions: tire outputs split by nonuniformity source.
        force_variation: dict side -> :class:`~nibble_drake.params.HsuResults`:
            drive that side with measured HSU force variation (a
            :class:`~nibble_drake.systems.force_variation.ForceVariationSource`
            with the tire's ports) instead of the rigid-ring tire.
        leaf: "python" (the readable reference, default here: linearisation and the
            analyses read its subsystems) or "compiled" (the same equations in C++, for
            the time domain; see :class:`VehicleModel`).
        strut_element, rack_in_plant: the strut, and the rack with the tie rods, as a
            force element and a body of the plant (the same physics; see
            :func:`~nibble_drake.systems.suspension.add_suspension` and the steering's
            ``external_rack``); the compiled form is traced from such a model, whose
            state layout differs from the default one by where the rack's coordinate
            lives (:meth:`VehicleModel.set_python_state` maps).

    Returns:
        :class:`VehicleModel`.
    """
    check_leaf(leaf)
    if leaf == "compiled":
        kw = {"sides": sides, "speed": speed, "condition": condition, "friction": friction,
              "nonuniformity": nonuniformity, "split_contributions": split_contributions,
              "force_variation": force_variation}
        py = build_vehicle_model(vehicle, **kw)
        # Traced from the same model with the strut, the rack and the tie rods in the plant.
        source = build_vehicle_model(vehicle, strut_element=True, rack_in_plant=True, **kw)
        diagram = compile_plant_diagram(source.diagram)
        plant = diagram.GetSubsystemByName("plant")
        return dc.replace(py, diagram=diagram, plant=plant, leaf="compiled", python=py,
                          suspension=dc.replace(source.suspension, plant=plant),
                          layout=_layout(py, source))
    op = vehicle.operating
    speed = op.speed if speed is None else float(speed)
    condition = op.condition if condition is None else condition
    if condition not in CONDITIONS:
        raise InputError(f"--condition: expected road or shop, got {condition!r}")
    sides = tuple(sides)
    for s in sides:
        if s not in SIDES:
            raise InputError(f"sides: expected left/right, got {s!r}")
    if nonuniformity is None:
        nonuniformity = {s: getattr(op, s) for s in sides}
    road = condition == "road"
    far_preload = 0.0
    if len(sides) == 1:
        k_far, far_preload = far_side_equivalent(vehicle, condition=condition)
        if vehicle.steering.other_side_stiffness == 0.0:
            vehicle = dc.replace(vehicle, steering=dc.replace(
                vehicle.steering, other_side_stiffness=k_far))

    builder = DiagramBuilder()
    # The tread ring is a body of the tire system; the knuckle carries the rest.
    hub_load = default_static_wheel_load(vehicle, include_tread_ring_mass=False)
    rack_mass = steering_matrices(vehicle.steering)[0][0, 0] if rack_in_plant else None
    # Each side's tire at its own inflation pressure (the vehicle's tire at the reference).
    side_tires = {side: side_tire(vehicle, side) for side in sides}
    if not road:  # on stands the driveline turns both wheels at the target speed's rate
        side_tires = {s: t if t.rolling_radius == vehicle.tire.rolling_radius else dc.replace(
            t, rolling_radius=vehicle.tire.rolling_radius) for s, t in side_tires.items()}
    susp = add_suspension(builder, vehicle, sides=sides, include_tread_ring_mass=False,
                          static_wheel_load=0.0 if road else hub_load, lateral_force=road,
                          speed=speed, strut_element=strut_element, rack_mass=rack_mass,
                          side_tires=side_tires)
    plant, loads = susp.plant, susp.loads
    # Each wheel turns at its own rate: v / R_e of its tire.
    omegas = {side: speed / side_tires[side].rolling_radius for side in sides}
    tires = {}
    for side in sides:
        if force_variation is not None and side in force_variation:
            tire = builder.AddNamedSystem(f"tire_{side}", ForceVariationSource(
                hsu=force_variation[side], speed=speed,
                rolling_radius=side_tires[side].rolling_radius,
                static_load=hub_load if road else 0.0))
        else:
            tire = builder.AddNamedSystem(f"tire_{side}", NonuniformTire(
                tire=side_tires[side], nonuniformity=nonuniformity[side], speed=speed,
                condition=condition, static_load=hub_load if road else 0.0,
                split_contributions=split_contributions))
        builder.Connect(loads.GetOutputPort(f"{side}_hub_state"), tire.GetInputPort("hub_state"))
        hub_sum = builder.AddNamedSystem(f"hub_force_sum_{side}", Adder(2, 2))
        builder.Connect(tire.GetOutputPort("hub_force"), hub_sum.get_input_port(0))
        builder.ExportInput(hub_sum.get_input_port(1), f"hub_force_input_{side}")
        builder.Connect(hub_sum.get_output_port(), loads.GetInputPort(f"{side}_hub_force"))
        tires[side] = tire
        wheel = builder.AddNamedSystem(f"wheel_angle_{side}", WheelAngle(omega=omegas[side]))
        builder.ExportOutput(wheel.get_output_port(), f"wheel_angle_{side}")
        builder.ExportOutput(tire.GetOutputPort("hub_force"), f"hub_force_{side}")
        builder.ExportOutput(loads.GetOutputPort(f"{side}_tie_rod_force"),
                             f"tie_rod_force_{side}")
        builder.ExportOutput(loads.GetOutputPort(f"{side}_toe_angle"), f"toe_angle_{side}")
        if split_contributions:
            for name in ("rim_mass", "tread_mass", "runout", "stiffness_variation",
                         "hub_motion"):
                port = f"hub_force_{name}"
                if tire.HasOutputPort(port):
                    builder.ExportOutput(tire.GetOutputPort(port), f"{port}_{side}")

    steering = builder.AddNamedSystem("steering", Steering(params=vehicle.steering,
                                                           external_rack=rack_in_plant))
    # Net rack force: the tie rods, the far side's static load (one corner) and
    # the exported ``rack_force_input`` (an external force on the rack, N).
    rack_in = builder.AddNamedSystem("rack_forces", Adder(3, 1))
    far = builder.AddNamedSystem("far_side_preload", ConstantVectorSource([far_preload]))
    builder.Connect(far.get_output_port(), rack_in.get_input_port(1))
    builder.ExportInput(rack_in.get_input_port(2), "rack_force_input")
    if rack_in_plant:
        # The rack joint carries the steering's forces, the far side's and the external
        # one; the tie rods pull on it as force elements of the plant.
        j = susp.rack_joint
        nq, nv = plant.num_positions(), plant.num_velocities()
        pick = np.zeros((2, nq + nv))
        pick[0, j.position_start()] = pick[1, nq + j.velocity_start()] = 1.0
        rack_state = builder.AddNamedSystem("rack_state_of_plant", MatrixGain(pick))
        builder.Connect(plant.get_state_output_port(), rack_state.get_input_port())
        pick_a = np.zeros((1, nv))
        pick_a[0, j.velocity_start()] = 1.0
        rack_acc = builder.AddNamedSystem("rack_acceleration_of_plant", MatrixGain(pick_a))
        builder.Connect(plant.get_generalized_acceleration_output_port(),
                        rack_acc.get_input_port())
        builder.Connect(rack_state.get_output_port(), steering.GetInputPort("rack_state"))
        builder.Connect(rack_acc.get_output_port(), steering.GetInputPort("rack_acceleration"))
        builder.Connect(steering.GetOutputPort("rack_generalized_force"),
                        rack_in.get_input_port(0))
        spread = np.zeros((nv, 1))
        spread[j.velocity_start(), 0] = 1.0
        to_joint = builder.AddNamedSystem("rack_joint_force", MatrixGain(spread))
        builder.Connect(rack_in.get_output_port(), to_joint.get_input_port())
        builder.Connect(to_joint.get_output_port(),
                        plant.get_applied_generalized_force_input_port())
        builder.Connect(rack_state.get_output_port(), loads.GetInputPort("rack_state"))
    else:
        builder.Connect(loads.GetOutputPort("rack_force"), rack_in.get_input_port(0))
        builder.Connect(rack_in.get_output_port(), steering.GetInputPort("tie_rod_force"))
        builder.Connect(steering.GetOutputPort("rack_state"), loads.GetInputPort("rack_state"))
    friction_model = vehicle.friction.model if friction is None else friction
    fric = add_steering_friction(builder, steering, vehicle, model=friction_model,
                                 tie_rod_force_port=loads.GetOutputPort("rack_force"))
    for name in ("sw_angular_acceleration", "sw_angular_rate", "pinion_angular_rate",
                 "rack_acceleration", "rack_housing_acceleration", "rack_state",
                 "steering_wheel_state"):
        builder.ExportOutput(steering.GetOutputPort(name), name)
    builder.ExportOutput(loads.GetOutputPort("rack_force"), "rack_force")

    corners = []
    for side in sides:
        c = susp.corners[side]
        corners.append({
            "side": side, "sign": 1.0 if side == "left" else -1.0, "S": np.asarray(c.S),
            "uca_body": int(c.uca_body.index()), "lca_body": int(c.lca_body.index()),
            "knuckle_body": int(c.knuckle_body.index()),
            "uca_com": np.asarray(c.uca_body.default_com()),
            "lca_com": np.asarray(c.lca_body.default_com()),
            "kingpin_K": np.asarray(c.upper_joint_K) / np.linalg.norm(c.upper_joint_K),
        })
    inst = builder.AddNamedSystem("instruments", ArmInstruments(corners))
    builder.Connect(plant.get_body_poses_output_port(), inst.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    inst.GetInputPort("body_spatial_velocities"))
    builder.Connect(plant.get_body_spatial_accelerations_output_port(),
                    inst.GetInputPort("body_spatial_accelerations"))
    for side in sides:
        for arm in ("uca", "lca"):
            builder.ExportOutput(inst.GetOutputPort(f"{arm}_acceleration_{side}"),
                                 f"{arm}_acceleration_{side}")
        builder.ExportOutput(inst.GetOutputPort(f"knuckle_yaw_rate_{side}"),
                             f"knuckle_yaw_rate_{side}")
    diagram = builder.Build()
    diagram.set_name("front_axle" if len(sides) == 2 else "corner")
    return VehicleModel(diagram=diagram, sides=sides, plant=plant, suspension=susp,
                        tires=tires, steering=steering, friction=fric, speed=speed,
                        wheel_hz=omegas[sides[0]] / (2 * np.pi), condition=condition,
                        friction_model=friction_model, vehicle=vehicle,
                        wheel_hz_by_side={s: omegas[s] / (2 * np.pi) for s in sides})


def build_corner(vehicle, **kwargs):
    """The one-corner (quarter-car) model of the thesis; see :func:`build_vehicle_model`."""
    return build_vehicle_model(vehicle, sides=("left",), **kwargs)
