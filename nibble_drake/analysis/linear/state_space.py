"""Linearise any Drake System about its context: the :class:`LinearModel` and :func:`linearize`.

:func:`linearize` gives ``x' = A dx + B du``, ``dy = C dx + D du`` about the context's time,
state and fixed inputs, by AutoDiffXd through every subsystem (``method="autodiff"``) or by
central differences on ``EvalTimeDerivatives`` and output ``Eval``
(``method="differences"``). The context need not be an equilibrium (a first-order Taylor
approximation, like Drake's ``FirstOrderTaylorApproximation``), so moving states are fine.
Ports are named as in :mod:`nibble_drake.analysis.linear.ports`.

Units: SI throughout; frequencies in Hz at the interfaces, rad/s inside.
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, InitializeAutoDiff

from nibble_drake.analysis.linear.ports import (
    continuous_state_layout,
    eval_selected_output,
    select_port,
)

TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------- linearise
@dc.dataclass
class LinearModel:
    """A continuous-time linear model about an operating point.

    ``d/dt dx = A dx + B du``, ``dy = C dx + D du`` with ``dx = x - x0``, ``du = u - u0``,
    ``dy = y - y0``. ``xdot0`` is the state derivative at the operating point (zero at an
    equilibrium, not zero for a snapshot of a moving/periodic state).

    Attributes:
        A, B, C, D: the matrices (SI units of the named signals).
        input_names, output_names, state_names: one name per column/row.
        x0, u0, y0, xdot0: the operating point.
        state_layout: leaf-system path -> indices of its states in x.
        units: signal name -> unit string (optional, for FRF labels).
        time: the context time of the operating point, s.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    input_names: tuple
    output_names: tuple
    state_names: tuple
    x0: np.ndarray
    u0: np.ndarray
    y0: np.ndarray
    xdot0: np.ndarray
    state_layout: dict = dc.field(default_factory=dict)
    units: dict = dc.field(default_factory=dict)
    time: float = 0.0

    def input_index(self, name):
        """Column of B/D for an input name (or an int index passed through)."""
        return _index(name, self.input_names, "input")

    def output_index(self, name):
        """Row of C/D for an output name (or an int index passed through)."""
        return _index(name, self.output_names, "output")

    def state_index(self, name):
        """Index of a state by name."""
        return _index(name, self.state_names, "state")


def _index(name, names, kind):
    if isinstance(name, int | np.integer):
        if not 0 <= int(name) < len(names):
            raise ValueError(f"{kind} index {name} out of range 0..{len(names) - 1}")
        return int(name)
    if name in names:
        return names.index(name)
    raise ValueError(f"unknown {kind} '{name}'; known: {', '.join(names)}")


def _gradient(values, nz):
    """Jacobian (len(values) x nz) of an array of AutoDiffXd (entries may lack derivatives)."""
    values = np.atleast_1d(np.asarray(values, dtype=object))
    J = np.zeros((values.size, nz))
    for i, v in enumerate(values.ravel()):
        d = np.asarray(v.derivatives(), dtype=float)
        if d.size:
            J[i, : d.size] = d
    return J


def _value(values):
    values = np.atleast_1d(np.asarray(values, dtype=object))
    return np.array([v.value() for v in values.ravel()], dtype=float)


def _input_groups(system, inputs, context):
    """Group the selected input components by port: port index -> (port, [(col, comp)])."""
    groups = {}
    col = 0
    for sel in inputs:
        port = system.GetInputPort(sel.port_name)
        if not port.HasValue(context):
            raise ValueError(f"input port '{sel.port_name}' must be fixed in the context "
                             "(FixValue) to linearise about it")
        entry = groups.setdefault(port.get_index(), (port, []))
        for comp in sel.components:
            entry[1].append((col, comp))
            col += 1
    return groups


def linearize(system, context, *, input_ports=(), output_ports=(), method="autodiff",
              autodiff_system=None, relative_step=1e-6, step=None, units=None,
              equilibrium_check_tolerance=np.inf):
    """Linearise ``system`` about ``context`` between named ports.

    Args:
        system: a System<double> (normally a Diagram) with continuous state.
        context: its context: time, state, parameters, and every input port the
            dynamics need fixed (``FixValue``). Discrete and abstract state are held.
        input_ports: input port names (optionally ``"name[i]"``); their values in the
            context are the operating point u0.
        output_ports: output port names (``"name[i]"``, ``"subsystem/port"``).
        method: ``"autodiff"`` (AutoDiffXd through every subsystem) or ``"differences"``
            (central differences of the double system).
        autodiff_system: optional ``system.ToAutoDiffXd()`` to reuse across calls.
        relative_step: central-difference step relative to ``max(|z|, 1)``.
        step: optional explicit steps, one per state then per input component.
        units: optional signal name -> unit string, kept for FRF labels.
        equilibrium_check_tolerance: raise if ``max |xdot0|`` exceeds it (default inf:
            no check, as for moving states such as a spinning wheel).

    Returns:
        A :class:`LinearModel`.
    """
    if method not in ("autodiff", "differences"):
        raise ValueError(f"method must be 'autodiff' or 'differences', not '{method}'")
    inputs = [select_port(system, s, kind="input") for s in input_ports]
    outputs = [select_port(system, s, kind="output") for s in output_ports]
    for sel in inputs:
        if sel.subsystem_path:
            raise ValueError(f"input '{sel.spec}': only the system's own input ports can be "
                             "linearised about")
    state_names, layout = continuous_state_layout(system, context)
    x0 = context.get_continuous_state_vector().CopyToVector()
    groups = _input_groups(system, inputs, context)
    u0 = np.zeros(sum(len(s.components) for s in inputs))
    for port, cols in groups.values():
        value = np.asarray(port.Eval(context), dtype=float)
        for col, comp in cols:
            u0[col] = value[comp]
    y0 = np.concatenate([np.asarray(eval_selected_output(system, context, s), dtype=float)
                         for s in outputs]) if outputs else np.zeros(0)
    xdot0 = system.EvalTimeDerivatives(context).CopyToVector()
    if xdot0.size and np.max(np.abs(xdot0)) > equilibrium_check_tolerance:
        worst = int(np.argmax(np.abs(xdot0)))
        raise ValueError(f"not an equilibrium: d/dt {state_names[worst]} = {xdot0[worst]:.3g} "
                         f"exceeds equilibrium_check_tolerance={equilibrium_check_tolerance:g}")
    n = x0.size
    if method == "autodiff":
        J_f, J_g = _jacobians_autodiff(system, context, groups, outputs, x0, u0,
                                       autodiff_system)
    else:
        z0 = np.concatenate([x0, u0])
        h = (np.asarray(step, dtype=float) if step is not None
             else relative_step * np.maximum(np.abs(z0), 1.0))
        if h.shape != z0.shape:
            raise ValueError(f"step must have {z0.size} entries (states then inputs)")
        J_f, J_g = _jacobians_differences(system, context, groups, outputs, z0, h)
    return LinearModel(
        A=J_f[:, :n], B=J_f[:, n:], C=J_g[:, :n], D=J_g[:, n:],
        input_names=tuple(nm for s in inputs for nm in s.names),
        output_names=tuple(nm for s in outputs for nm in s.names),
        state_names=tuple(state_names), x0=x0, u0=u0, y0=y0, xdot0=xdot0,
        state_layout=layout, units=dict(units or {}), time=context.get_time())


def _jacobians_autodiff(system, context, groups, outputs, x0, u0, autodiff_system):
    nz = x0.size + u0.size
    n = x0.size
    sys_ad = autodiff_system if autodiff_system is not None else system.ToAutoDiffXd()
    ctx_ad = sys_ad.CreateDefaultContext()
    ctx_ad.SetTimeStateAndParametersFrom(context)
    sys_ad.FixInputPortsFrom(system, context, ctx_ad)
    z = InitializeAutoDiff(np.concatenate([x0, u0])).ravel()
    ctx_ad.SetContinuousState(z[:n])
    for port, cols in groups.values():
        value = np.asarray(port.Eval(context), dtype=float)
        vec = np.array([AutoDiffXd(v) for v in value], dtype=object)
        for col, comp in cols:
            vec[comp] = z[n + col]
        sys_ad.get_input_port(port.get_index()).FixValue(ctx_ad, vec)
    xdot = sys_ad.EvalTimeDerivatives(ctx_ad).CopyToVector()
    J_f = _gradient(xdot, nz) if n else np.zeros((0, nz))
    rows = [_gradient(eval_selected_output(sys_ad, ctx_ad, s), nz) for s in outputs]
    J_g = np.vstack(rows) if rows else np.zeros((0, nz))
    return J_f, J_g


def _jacobians_differences(system, context, groups, outputs, z0, h):
    n = context.num_continuous_states()
    ctx = context.Clone()
    base_inputs = {i: np.asarray(port.Eval(context), dtype=float).copy()
                   for i, (port, _) in groups.items()}

    def evaluate(z):
        ctx.SetContinuousState(z[:n])
        for i, (port, cols) in groups.items():
            vec = base_inputs[i].copy()
            for col, comp in cols:
                vec[comp] = z[n + col]
            port.FixValue(ctx, vec)
        f = system.EvalTimeDerivatives(ctx).CopyToVector()
        g = [np.asarray(eval_selected_output(system, ctx, s), dtype=float) for s in outputs]
        return f, (np.concatenate(g) if g else np.zeros(0))

    cols_f, cols_g = [], []
    for j in range(z0.size):
        zp, zm = z0.copy(), z0.copy()
        zp[j] += h[j]
        zm[j] -= h[j]
        fp, gp = evaluate(zp)
        fm, gm = evaluate(zm)
        cols_f.append((fp - fm) / (2 * h[j]))
        cols_g.append((gp - gm) / (2 * h[j]))
    J_f = np.column_stack(cols_f) if cols_f else np.zeros((n, 0))
    J_g = np.column_stack(cols_g) if cols_g else np.zeros((0, 0))
    return J_f.reshape(n, z0.size), J_g.reshape(-1, z0.size)
