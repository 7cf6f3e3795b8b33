"""The thesis's sequential small-step co-simulation, kept as a baseline.

The thesis (ch. 6, fig. 6.1-6.2) coupled its tire, suspension and steering
modules by dividing time into small exchange intervals h (200-300 Hz). In each
interval the modules move one after another, each with the others frozen at
their latest values:

1. the tire moves, with the suspension (hub) and rack held;
2. the suspension moves, with the tire forces of step 1 and the rack held;
3. the steering moves, with the tie-rod force of step 2.

That is a Gauss-Seidel zero-order-hold scheme: each module sees its inputs
constant over the interval, some of them one interval old. The exchange delay
and the jumps at every exchange are part of its error, which the monolithic
Diagram (one error-controlled integrator) does not have.

:class:`SequentialCoSimulation` runs any such chain of Drake systems: each
module is a System with named input and output ports, simulated by its own
``Simulator`` with its own error-controlled integrator; ``links`` say which
output feeds which input. It is used by :mod:`nibble_drake.diagrams.corner`
to rebuild the thesis's scheme from the same subsystems as the monolithic
corner.
"""

import dataclasses as dc

import numpy as np
from pydrake.systems.analysis import (
    ApplySimulatorConfig,
    Simulator,
    SimulatorConfig,
)


@dc.dataclass
class Link:
    """One exchanged signal: ``source.output`` feeds ``target.input``."""

    source: str
    output: str
    target: str
    input: str


@dc.dataclass
class Module:
    """A co-simulation module: a Drake system and the order it moves in."""

    name: str
    system: object
    constant_inputs: dict = dc.field(default_factory=dict)  # input name -> value


class SequentialCoSimulation:
    """Gauss-Seidel zero-order-hold co-simulation of Drake systems.

    Args:
        modules: the modules, in the order they move in each interval.
        links: the exchanged signals.
        exchange_rate_hz: how often the modules exchange values (1/h).
        simulator_config: the integrator each module uses within an interval.
    """

    def __init__(self, *, modules, links, exchange_rate_hz, simulator_config=None):
        if exchange_rate_hz <= 0:
            raise ValueError("exchange_rate_hz must be > 0")
        self.modules = list(modules)
        self.links = list(links)
        self.h = 1.0 / float(exchange_rate_hz)
        config = simulator_config or SimulatorConfig(
            integration_scheme="radau3", accuracy=1e-6, use_error_control=True,
            max_step_size=self.h)
        self._sims = {}
        self._ctx = {}
        for m in self.modules:
            sim = Simulator(m.system)
            ApplySimulatorConfig(config, sim)
            ctx = sim.get_mutable_context()
            self._sims[m.name] = sim
            self._ctx[m.name] = ctx
        self._by_name = {m.name: m for m in self.modules}
        self._held = {}  # (target, input) -> value
        for link in self.links:
            self._port(link.source, link.output, output=True)
            self._port(link.target, link.input, output=False)
        self.exchanges = 0

    def _port(self, module, name, *, output):
        system = self._by_name[module].system
        has = system.HasOutputPort if output else system.HasInputPort
        if not has(name):
            kind = "output" if output else "input"
            raise ValueError(f"co-simulation module '{module}' has no {kind} port '{name}'")
        return system.GetOutputPort(name) if output else system.GetInputPort(name)

    def context(self, module):
        """The mutable context of a module (to set its initial state)."""
        return self._ctx[module]

    def _output(self, module, name):
        return np.array(self._port(module, name, output=True).Eval(self._ctx[module]),
                        dtype=float).copy()

    def initialize(self):
        """Fix every linked input to the sources' initial outputs; initialise."""
        for m in self.modules:
            for name, value in m.constant_inputs.items():
                self._port(m.name, name, output=False).FixValue(self._ctx[m.name], value)
        # Inputs need values before outputs with feedthrough can be evaluated;
        # start from zeros, then from the initial outputs in module order.
        for link in self.links:
            port = self._port(link.target, link.input, output=False)
            port.FixValue(self._ctx[link.target], np.zeros(port.size()))
        for m in self.modules:
            self._refresh_inputs(m.name)
        for m in self.modules:
            self._sims[m.name].Initialize()

    def _refresh_inputs(self, target):
        for link in self.links:
            if link.target == target:
                value = self._output(link.source, link.output)
                self._port(target, link.input, output=False).FixValue(
                    self._ctx[target], value)

    def advance_to(self, t_final, *, on_exchange=None):
        """Run intervals of length h until ``t_final``.

        Args:
            t_final: end time, s.
            on_exchange: optional callback(t) after each interval (for logging).
        """
        t = self._ctx[self.modules[0].name].get_time()
        while t < t_final - 1e-12:
            t_next = min(t + self.h, t_final)
            for m in self.modules:
                self._refresh_inputs(m.name)  # latest values: Gauss-Seidel
                self._sims[m.name].AdvanceTo(t_next)
            t = t_next
            self.exchanges += 1
            if on_exchange is not None:
                on_exchange(t)

    def output(self, module, name):
        """The current value of a module's output port."""
        return self._output(module, name)


# ------------------------------------------------ the thesis's corner scheme
def _export_all(builder, system, *, inputs=(), outputs=()):
    for name in inputs:
        builder.ExportInput(system.GetInputPort(name), name)
    for name in outputs:
        builder.ExportOutput(system.GetOutputPort(name), name)


def build_corner_cosim(vehicle, *, exchange_rate_hz=250.0, speed=None, condition=None,
                       friction=None, nonuniformity=None, simulator_config=None):
    """The thesis's three-step co-simulation of one corner, from the same subsystems.

    Modules, in the order they move each interval (thesis fig. 6.2): the tire
    (hub held at the suspension's last state), the suspension plant with its
    loads system (tire force of this interval, rack held), the steering with
    its friction (tie-rod force of this interval). Same parameters, initial
    state and far-side rack equivalent as
    :func:`nibble_drake.diagrams.corner.build_corner`.

    Returns:
        (SequentialCoSimulation, handles dict) with the tire, suspension model
        and steering system, for setting initial states and reading outputs.
    """
    import dataclasses as dc

    from pydrake.systems.framework import DiagramBuilder

    from nibble_drake.diagrams.corner import far_side_equivalent
    from nibble_drake.systems.friction import add_steering_friction
    from nibble_drake.systems.steering import Steering
    from nibble_drake.systems.suspension import add_suspension, default_static_wheel_load
    from nibble_drake.systems.tire import NonuniformTire

    op = vehicle.operating
    speed = op.speed if speed is None else float(speed)
    condition = op.condition if condition is None else condition
    road = condition == "road"
    nu = (nonuniformity or {}).get("left", op.left)
    k_far, far_preload = far_side_equivalent(vehicle, condition=condition)
    if vehicle.steering.other_side_stiffness == 0.0:
        vehicle = dc.replace(vehicle, steering=dc.replace(
            vehicle.steering, other_side_stiffness=k_far))
    hub_load = default_static_wheel_load(vehicle, include_tread_ring_mass=False)

    b = DiagramBuilder()
    tire = b.AddNamedSystem("tire_left", NonuniformTire(
        tire=vehicle.tire, nonuniformity=nu, speed=speed, condition=condition,
        static_load=hub_load if road else 0.0))
    _export_all(b, tire, inputs=("hub_state",), outputs=("hub_force",))
    tire_module = b.Build()

    b = DiagramBuilder()
    susp = add_suspension(b, vehicle, sides=("left",), include_tread_ring_mass=False,
                          static_wheel_load=0.0 if road else hub_load, lateral_force=road,
                          speed=speed)
    loads = susp.loads
    b.ExportInput(loads.GetInputPort("left_hub_force"), "hub_force")
    b.ExportInput(loads.GetInputPort("rack_state"), "rack_state")
    b.ExportOutput(loads.GetOutputPort("left_hub_state"), "hub_state")
    from pydrake.systems.primitives import Adder, ConstantVectorSource

    far = b.AddSystem(ConstantVectorSource([far_preload]))
    total = b.AddSystem(Adder(2, 1))
    b.Connect(loads.GetOutputPort("rack_force"), total.get_input_port(0))
    b.Connect(far.get_output_port(), total.get_input_port(1))
    b.ExportOutput(total.get_output_port(), "rack_force")
    b.ExportOutput(loads.GetOutputPort("left_tie_rod_force"), "tie_rod_force_left")
    suspension_module = b.Build()

    b = DiagramBuilder()
    steering = b.AddNamedSystem("steering", Steering(params=vehicle.steering))
    fr_model = vehicle.friction.model if friction is None else friction
    b.ExportInput(steering.GetInputPort("tie_rod_force"), "tie_rod_force")
    if fr_model == "thesis" and vehicle.friction.thesis.amplitude_source == "estimator":
        raise ValueError("co-simulation: the thesis friction's amplitude estimator needs "
                         "the tie-rod force inside the steering module; use "
                         "amplitude_source: parameter")
    add_steering_friction(b, steering, vehicle, model=fr_model)
    for name in ("rack_state", "sw_angular_acceleration", "sw_angular_rate"):
        b.ExportOutput(steering.GetOutputPort(name), name)
    steering_module = b.Build()

    cs = SequentialCoSimulation(
        modules=[Module("tire", tire_module), Module("suspension", suspension_module),
                 Module("steering", steering_module)],
        links=[Link("suspension", "hub_state", "tire", "hub_state"),
               Link("tire", "hub_force", "suspension", "hub_force"),
               Link("steering", "rack_state", "suspension", "rack_state"),
               Link("suspension", "rack_force", "steering", "tie_rod_force")],
        exchange_rate_hz=exchange_rate_hz, simulator_config=simulator_config)
    return cs, {"tire": tire, "suspension": susp, "steering": steering,
                "tire_module": tire_module, "suspension_module": suspension_module}


def initialize_corner_cosim(cs, handles):
    """Consistent initial state (curb, periodic tire), then fix the exchanged inputs."""
    from nibble_drake.systems.tire import set_periodic_initial_state

    susp = handles["suspension"]
    susp.set_curb_state(susp.plant.GetMyMutableContextFromRoot(cs.context("suspension")))
    set_periodic_initial_state(handles["tire"], cs.context("tire"))
    cs.initialize()
