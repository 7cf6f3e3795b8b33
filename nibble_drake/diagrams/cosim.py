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
