"""Compiled forms of the Python leaf systems: the same equations evaluated in C++ by Drake.

Every Python leaf system of this package is a TemplateSystem that also runs on
``symbolic::Expression``. :func:`compile_leaf` takes a system's equations from it once,
symbolically (its time derivatives and every vector output, as expressions of time, state
and inputs), and rebuilds the system from Drake's C++ primitives: ``SymbolicVectorSystem``
for the equations, ``Multiplexer`` / ``Demultiplexer`` for the ports. The result is a
small Diagram with the Python system's port names and sizes and the same continuous state
(same order), so it drops into any Diagram in the Python system's place. The Python
system stays the readable reference (the oracle of the tests); nothing is written twice.

Layout of a compiled system (``name`` is the Python system's name):

- ``{name}_core``: a ``SymbolicVectorSystem`` with the state and the time derivatives; its
  output is the state followed by the outputs that depend on the state and time only (so
  it has no direct feedthrough);
- ``{name}_feedthrough_{k}``: one stateless ``SymbolicVectorSystem`` per group of outputs
  that read the same set of input ports (inputs: the state and those ports). Grouping by
  input dependency keeps the Python system's per-port feedthrough, so a Diagram without
  an algebraic loop in the Python form has none in the compiled one.

Parameters (numeric) and every constructor argument are frozen into the expressions at
compile time: change the Python system's parameters, then compile. Abstract ports cannot
be compiled here; :mod:`nibble_drake.systems.plant_compiled` compiles a whole Diagram
around a MultibodyPlant (the suspension loads and the instruments read the plant's
abstract kinematics outputs), against a symbolic copy of the plant.

Measured once while building this (the tire's ``CalcTimeDerivatives`` at a random state,
75 mph, 28 g): 51 us in Python, 4 us compiled, derivatives equal to 2e-16;
``tests/test_compiled.py::test_compiled_leaf_tire_is_bit_close`` checks the agreement.
"""

import dataclasses as dc

import numpy as np
from pydrake.symbolic import Expression, MakeVectorVariable, Variable
from pydrake.systems.framework import DiagramBuilder, InputPortIndex, OutputPortIndex
from pydrake.systems.primitives import Demultiplexer, Multiplexer, SymbolicVectorSystem

from nibble_drake.errors import InputError

LEAF_FORMS = ("compiled", "python")
"""The two forms of every leaf system: ``compiled`` (default) and the ``python`` oracle."""


def check_leaf(leaf):
    """Validate a ``--leaf`` choice (``compiled`` or ``python``)."""
    if leaf not in LEAF_FORMS:
        raise InputError(f"--leaf: expected one of {', '.join(LEAF_FORMS)}, got {leaf!r}")
    return leaf


@dc.dataclass
class SymbolicEquations:
    """A system's equations as expressions (what :func:`compile_leaf` builds from).

    Attributes:
        time: the time variable.
        state: state variables (continuous state order).
        inputs: dict input-port name -> variables (ports not in it were fixed at 0).
        dynamics: time derivatives, one expression per state.
        outputs: dict output-port name -> expressions.
    """

    time: Variable
    state: np.ndarray
    inputs: dict
    dynamics: np.ndarray
    outputs: dict


def leaf_equations(system, *, zero_inputs=()):
    """The equations of a Python leaf system, traced once on Expression.

    Args:
        system: a float LeafSystem that supports ``ToSymbolic`` (a TemplateSystem).
        zero_inputs: names of vector input ports to fix at 0 (ports the Python system
            reads as 0 when unconnected and that the Diagram leaves unconnected).

    Returns:
        :class:`SymbolicEquations`.
    """
    sym = system.ToSymbolic()
    ctx = sym.CreateDefaultContext()
    t = Variable("t")
    ctx.SetTime(Expression(t))
    nx = ctx.num_continuous_states()
    if ctx.num_discrete_state_groups() or ctx.num_abstract_states():
        raise InputError(f"{system.get_name()}: only continuous state can be compiled")
    x = MakeVectorVariable(nx, "x") if nx else np.array([], dtype=object)
    if nx:
        ctx.SetContinuousState([Expression(v) for v in x])
    inputs = {}
    for i in range(sym.num_input_ports()):
        port = sym.get_input_port(i)
        name = port.get_name()
        if port.get_data_type().name != "kVectorValued":
            raise InputError(f"{system.get_name()}.{name}: abstract input ports cannot be "
                             "compiled by compile_leaf")
        if name in zero_inputs:
            port.FixValue(ctx, [Expression(0.0)] * port.size())
            continue
        u = MakeVectorVariable(port.size(), f"{name}_") if port.size() else np.array(
            [], dtype=object)
        inputs[name] = u
        port.FixValue(ctx, [Expression(v) for v in u])
    if nx:
        d = sym.AllocateTimeDerivatives()
        sym.CalcTimeDerivatives(ctx, d)
        f = np.array(d.get_vector().CopyToVector(), dtype=object)
    else:
        f = np.array([], dtype=object)
    outs = {}
    for i in range(sym.num_output_ports()):
        port = sym.get_output_port(i)
        name = port.get_name()
        if port.get_data_type().name != "kVectorValued":
            continue
        outs[name] = np.array(port.Eval(ctx), dtype=object).reshape(-1)
    return SymbolicEquations(time=t, state=x, inputs=inputs, dynamics=f, outputs=outs)


def svs(*, time, state=(), input=(), dynamics=(), output=()):
    """A ``SymbolicVectorSystem``; a stateless one carries one constant dummy state.

    Drake 1.51's Diagram calls every subsystem's ``CalcTimeDerivatives`` and a stateless
    ``SymbolicVectorSystem`` fails there (``dynamics_.size() > 0``), so a system of
    outputs only gets one continuous state of derivative 0 (always 0, never read).
    """
    state = np.asarray(state, dtype=object)
    dynamics = np.asarray(dynamics, dtype=object)
    if state.size == 0:
        state = np.array([Variable("unused_state")], dtype=object)
        dynamics = np.array([Expression(0.0)], dtype=object)
    return SymbolicVectorSystem(time=time, state=state, input=np.asarray(input, dtype=object),
                                dynamics=dynamics,
                                output=np.array([_expr(e) for e in output], dtype=object))


def build_compiled(eq, *, name):
    """A Diagram of Drake primitives that evaluates :class:`SymbolicEquations`.

    Its exported inputs are ``eq.inputs`` and its outputs ``eq.outputs``, by name, in
    their order; its continuous state is ``eq.state`` followed by the constant dummy
    states of its stateless parts (:func:`svs`; always 0).
    """
    b = DiagramBuilder()
    exported = set()
    t = eq.time
    x = np.asarray(eq.state, dtype=object)
    nx = x.size
    names_in = [n for n in eq.inputs if len(eq.inputs[n])]
    in_ids = {n: _ids(eq.inputs[n]) for n in names_in}
    groups = {}  # tuple of the input ports an output reads -> its outputs
    for o, y in eq.outputs.items():
        used = _ids(y)
        groups.setdefault(tuple(n for n in names_in if used & in_ids[n]), []).append(o)
    state_only = groups.pop((), [])
    ports = {}

    def feed(port, pieces):
        """Feed ``port`` with the concatenation of ``pieces`` (input names or ports)."""
        if len(pieces) == 1:
            _connect(b, exported, pieces[0], port)
            return
        sizes = [len(eq.inputs[p]) if isinstance(p, str) else p.size() for p in pieces]
        mux = b.AddSystem(Multiplexer(sizes))
        for k, p in enumerate(pieces):
            _connect(b, exported, p, mux.get_input_port(k))
        b.Connect(mux.get_output_port(0), port)

    def split(system, lead, outs):
        sizes = ([lead] if lead else []) + [len(eq.outputs[o]) for o in outs]
        if len(sizes) == 1 and not lead:
            ports[outs[0]] = system.get_output_port(0)
            return None
        dm = b.AddSystem(Demultiplexer(sizes))
        b.Connect(system.get_output_port(0), dm.get_input_port(0))
        for k, o in enumerate(outs):
            ports[o] = dm.get_output_port(k + (1 if lead else 0))
        return dm.get_output_port(0) if lead else None

    # The core: the state, its derivatives, and the outputs of state and time only.
    state_port = None
    if nx or state_only:
        f_ids = _ids(eq.dynamics) if nx else set()
        reads = [n for n in names_in if f_ids & in_ids[n]]
        u = np.concatenate([eq.inputs[n] for n in reads]) if reads else ()
        y = list(x) + [e for o in state_only for e in eq.outputs[o]]
        core = b.AddNamedSystem(f"{name}_core", svs(time=t, state=x, input=u,
                                                    dynamics=eq.dynamics, output=y))
        if reads:
            feed(core.get_input_port(0), reads)
        state_port = split(core, nx, state_only)
    # One system per group of outputs with the same input dependency.
    for k, (reads, outs) in enumerate(groups.items()):
        u = np.concatenate(([x] if nx else []) + [eq.inputs[n] for n in reads])
        y = [e for o in outs for e in eq.outputs[o]]
        sysk = b.AddNamedSystem(f"{name}_feedthrough_{k}", svs(time=t, input=u, output=y))
        feed(sysk.get_input_port(0), ([state_port] if nx else []) + list(reads))
        split(sysk, 0, outs)
    for n in eq.inputs:  # inputs nobody reads are still ports of the compiled system
        if n not in exported:
            _connect(b, exported, n,
                     b.AddSystem(Multiplexer([len(eq.inputs[n])])).get_input_port(0))
    for o in eq.outputs:
        b.ExportOutput(ports[o], o)
    diagram = b.Build()
    diagram.set_name(name)
    return diagram


def _ids(expressions):
    """Ids of the variables in a vector of expressions."""
    out = set()
    for e in np.asarray(expressions, dtype=object).ravel():
        out.update(v.get_id() for v in _expr(e).GetVariables())
    return out


def _expr(e):
    """An Expression from an Expression, a Variable or a float."""
    return e if isinstance(e, Expression) else Expression(e)


def _connect(builder, exported, source, port):
    """Connect an exported input (by name) or an output port to ``port``."""
    if not isinstance(source, str):
        builder.Connect(source, port)
    elif source in exported:
        builder.ConnectInput(source, port)
    else:
        builder.ExportInput(port, source)
        exported.add(source)


def compile_leaf(system, *, zero_inputs=()):
    """The compiled form of a Python leaf system (see the module docstring).

    Args:
        system: the Python (float) system, already constructed with its parameters.
        zero_inputs: vector input ports to fix at 0 instead of exporting them.

    Returns:
        A Diagram with the same port names and sizes (minus ``zero_inputs``) and the same
        continuous state, followed by the dummy states of its stateless parts (0).
    """
    eq = leaf_equations(system, zero_inputs=zero_inputs)
    return build_compiled(eq, name=system.get_name())


def _is_python_leaf(system):
    return type(system).__module__.startswith("nibble_drake")


def _python_copy(system):
    """A new instance of a Python TemplateSystem leaf with ``system``'s arguments."""
    copy = type(system).__new__(type(system))
    copy._construct_copy(system, converter=system.get_system_scalar_converter())
    copy.set_name(system.get_name())
    return copy


def _copy(system):
    return _python_copy(system) if _is_python_leaf(system) else system.Clone()


def compile_leaves(diagram, names):
    """``diagram`` rebuilt with the leaf systems ``names`` compiled (:func:`compile_leaf`),
    every other subsystem a copy, every connection and exported port kept.

    A compiled leaf's continuous state is its Python state followed by the dummy states
    of its stateless parts (0). Inputs of a named leaf that nothing drives are fixed at 0
    (as the Python systems read an unconnected input).

    Returns:
        (the new Diagram, dict subsystem name -> its new system).
    """
    conns = diagram.connection_map()
    driven = {(id(s), int(i)) for (s, i) in conns}
    for i in range(diagram.num_input_ports()):
        for s, j in diagram.GetInputPortLocators(InputPortIndex(i)):
            driven.add((id(s), int(j)))
    b = DiagramBuilder()
    new, by_name = {}, {}
    missing = set(names) - {s.get_name() for s in diagram.GetSystems()}
    if missing:
        raise InputError(f"{diagram.get_name()}: no subsystem named {sorted(missing)}")
    for s in diagram.GetSystems():
        if s.get_name() in names:
            zero = [s.get_input_port(i).get_name() for i in range(s.num_input_ports())
                    if (id(s), i) not in driven]
            sub = compile_leaf(s, zero_inputs=zero)
        else:
            sub = _copy(s)
        new[id(s)] = by_name[s.get_name()] = b.AddNamedSystem(s.get_name(), sub)

    def port_in(s, i):
        return new[id(s)].GetInputPort(s.get_input_port(i).get_name())

    def port_out(s, j):
        return new[id(s)].GetOutputPort(s.get_output_port(j).get_name())

    for (dst, i), (src, j) in conns.items():
        b.Connect(port_out(src, j), port_in(dst, i))
    for i in range(diagram.num_input_ports()):
        name = diagram.get_input_port(i).get_name()
        for k, (s, j) in enumerate(diagram.GetInputPortLocators(InputPortIndex(i))):
            if k == 0:
                b.ExportInput(port_in(s, j), name)
            else:
                b.ConnectInput(name, port_in(s, j))
    for i in range(diagram.num_output_ports()):
        s, j = diagram.get_output_port_locator(OutputPortIndex(i))
        b.ExportOutput(port_out(s, j), diagram.get_output_port(i).get_name())
    out = b.Build()
    out.set_name(diagram.get_name())
    return out, by_name


def set_leaf_state(system, context, x):
    """Set a (Python or compiled) leaf's continuous state from its Python state ``x``
    (a compiled leaf's dummy states after it are set to 0)."""
    sub = system.GetMyMutableContextFromRoot(context)
    x = np.asarray(x, dtype=float)
    sub.SetContinuousState(np.concatenate([x, np.zeros(sub.num_continuous_states() - x.size)]))
