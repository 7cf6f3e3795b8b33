"""Named port selection and state naming for any Drake System (float or AutoDiffXd).

Analysis code talks to a Diagram through names only:

- ``"tie_rod_force"``: the whole (vector-valued) port of that name;
- ``"hub_force[2]"``: one component of it;
- ``"steering/sw_accel"`` (outputs only): output port ``sw_accel`` of the subsystem
  named ``steering`` inside the Diagram (``/`` separates nested subsystem names).
  Exported ports are looked up first, so exported names may contain ``/`` or ``.``.

State names come from the leaf systems: ``MultibodyPlant`` supplies its own
(``GetStateNames``), other leaves get ``<system name>.x<i>``; nested Diagrams are
prefixed by their names. Indices are found by probing a context, so they follow the
real layout of the Diagram's continuous state whatever Drake's ordering is.
"""

import dataclasses as dc
import re

import numpy as np

_COMPONENT = re.compile(r"^(?P<name>.+)\[(?P<index>\d+)\]$")


@dc.dataclass(frozen=True)
class PortSelection:
    """A selected port of a system and which of its components are used.

    Attributes:
        spec: the name as the user gave it.
        subsystem_path: names of nested subsystems leading to the port ('' = the system).
        port_name: the port's own name.
        components: indices into the port's vector.
        names: one display name per selected component.
    """

    spec: str
    subsystem_path: tuple
    port_name: str
    components: tuple
    names: tuple


def _split_component(spec):
    m = _COMPONENT.match(spec)
    if m:
        return m.group("name"), int(m.group("index"))
    return spec, None


def _component_names(base, size, index):
    if index is not None:
        return (f"{base}[{index}]",), (index,)
    if size == 1:
        return (base,), (0,)
    return tuple(f"{base}[{i}]" for i in range(size)), tuple(range(size))


def select_port(system, spec, *, kind):
    """Resolve ``spec`` to a :class:`PortSelection` (``kind`` is 'input' or 'output').

    Raises:
        ValueError: unknown port, abstract port, or component out of range.
    """
    base, index = _split_component(spec)
    has = system.HasInputPort if kind == "input" else system.HasOutputPort
    get = system.GetInputPort if kind == "input" else system.GetOutputPort
    path = ()
    owner = system
    if not has(base):
        if kind == "input" or "/" not in base:
            raise ValueError(f"{kind} port '{base}' not found; available: "
                             f"{', '.join(port_names(system, kind=kind)) or '(none)'}")
        *path, port_name = base.split("/")
        owner = _subsystem(system, path)
        if not owner.HasOutputPort(port_name):
            raise ValueError(f"subsystem '{'/'.join(path)}' has no output port '{port_name}'")
        port = owner.GetOutputPort(port_name)
        base_name = port_name
    else:
        port = get(base)
        base_name = base
    if port.get_data_type().name != "kVectorValued":
        raise ValueError(f"{kind} port '{base}' is abstract; only vector ports can be selected")
    size = port.size()
    if index is not None and not 0 <= index < size:
        raise ValueError(f"{kind} port '{base}' has {size} components; index {index} invalid")
    names, comps = _component_names(base, size, index)
    return PortSelection(spec=spec, subsystem_path=tuple(path), port_name=base_name,
                         components=comps, names=names)


def port_names(system, *, kind):
    """The names of a system's input or output ports."""
    n = system.num_input_ports() if kind == "input" else system.num_output_ports()
    get = system.get_input_port if kind == "input" else system.get_output_port
    return [get(i).get_name() for i in range(n)]


def _subsystem(diagram, path):
    owner = diagram
    for name in path:
        if not hasattr(owner, "GetSubsystemByName") or not owner.HasSubsystemNamed(name):
            raise ValueError(f"subsystem '{name}' not found")
        owner = owner.GetSubsystemByName(name)
    return owner


def _subcontext(system, context, path, *, mutable=False):
    owner, ctx = system, context
    for name in path:
        sub = owner.GetSubsystemByName(name)
        get = owner.GetMutableSubsystemContext if mutable else owner.GetSubsystemContext
        ctx = get(sub, ctx)
        owner = sub
    return owner, ctx


def eval_selected_output(system, context, selection):
    """Evaluate a selected output port; returns the selected components (T-typed array)."""
    owner, ctx = _subcontext(system, context, selection.subsystem_path)
    value = owner.GetOutputPort(selection.port_name).Eval(ctx)
    value = np.atleast_1d(np.asarray(value))
    return value[list(selection.components)]


def _leaves(system):
    """(path of names, leaf system) for every leaf below a Diagram, depth first."""
    for sub in system.GetSystems():
        yield from _leaves_with_path(sub, ())


def _leaves_with_path(system, path):
    path = path + (system.get_name(),)
    if hasattr(system, "GetSystems"):
        for sub in system.GetSystems():
            yield from _leaves_with_path(sub, path)
    else:
        yield path, system


def _leaf_state_names(leaf, n):
    names = None
    if hasattr(leaf, "GetStateNames") and hasattr(leaf, "time_step"):
        try:
            if leaf.time_step() == 0.0:  # continuous MultibodyPlant: names are [q; v]
                names = list(leaf.GetStateNames(add_model_instance_prefix=False))
        except Exception:  # noqa: BLE001 - any failure: fall back to generic names
            names = None
    if names is None or len(names) != n:
        names = [f"x{i}" for i in range(n)]
    return names


def continuous_state_layout(system, context):
    """Where each leaf's continuous states sit in ``system``'s continuous state vector.

    Returns:
        (state_names, leaf_indices): ``state_names[i]`` is ``"<leaf path>.<name>"`` for
        state i; ``leaf_indices`` maps the leaf path (``"a/b"``) to its state indices, in
        the leaf's own order.
    """
    n = context.num_continuous_states()
    if not hasattr(system, "GetSystems"):
        names = _leaf_state_names(system, n)
        label = system.get_name()
        return [f"{label}.{s}" for s in names], {label: list(range(n))}
    probe = context.Clone()
    names = [f"x{i}" for i in range(n)]
    layout = {}
    for path, leaf in _leaves(system):
        _, leaf_ctx = _subcontext(system, probe, path, mutable=True)
        m = leaf_ctx.num_continuous_states()
        if m == 0:
            continue
        probe.SetContinuousState(np.zeros(n))
        leaf_ctx.SetContinuousState(np.arange(1.0, m + 1.0))
        full = probe.get_continuous_state_vector().CopyToVector()
        idx = [int(np.flatnonzero(full == k + 1.0)[0]) for k in range(m)]
        label = "/".join(path)
        layout[label] = idx
        for k, s in zip(idx, _leaf_state_names(leaf, m), strict=True):
            names[k] = f"{label}.{s}"
    return names, layout
