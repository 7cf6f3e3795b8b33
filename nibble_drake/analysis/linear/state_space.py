"""Linear analysis of any Drake Diagram: linearise, modes, MAC tracking, FRF, Campbell.

Everything here works on a System (usually a Diagram), a Context holding the operating
point, and port names (see :mod:`nibble_drake.analysis.ports` for the name syntax:
``"hub_force[0]"`` selects a component, ``"steering/sw_accel"`` an internal output).

- :func:`linearize` gives a :class:`LinearModel` ``x' = A dx + B du``, ``dy = C dx + D du``
  about the context's time, state and fixed inputs, by AutoDiffXd through every
  subsystem (``method="autodiff"``) or by central differences on
  ``EvalTimeDerivatives`` and output ``Eval`` (``method="differences"``). The context
  need not be an equilibrium (a first-order Taylor approximation, like Drake's
  ``FirstOrderTaylorApproximation``), so moving states are fine.
- :func:`modes` does the eigen-analysis of ``A``: damped and undamped frequencies,
  damping ratios, shapes, per-group energy fractions, labels, penalty-mode flags.
- :func:`mac` and :func:`track_modes` follow a mode across a parameter.
- :func:`frf` evaluates ``H(jw) = C (jwI - A)^-1 B + D`` with batched solves.
- :func:`campbell` finds where mode frequencies cross the wheel-order lines;
  :func:`plot_campbell` draws the diagram.

Units: SI throughout; frequencies in Hz at the interfaces, rad/s inside.
"""

import dataclasses as dc
import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, InitializeAutoDiff

from nibble_drake.analysis.ports import (
    PortSelection,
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


# --------------------------------------------------------------------------- modes
@dc.dataclass
class Mode:
    """One oscillatory mode (a complex-conjugate eigenvalue pair of A, Im > 0 kept).

    Attributes:
        index: position in the list (sorted by undamped frequency).
        eigenvalue: lambda, rad/s (complex).
        frequency_hz: damped frequency Im(lambda)/2pi.
        undamped_frequency_hz: |lambda|/2pi.
        damping_ratio: -Re(lambda)/|lambda|.
        shape: complex right eigenvector over the full state, largest entry 1.
        energy_fractions: group -> share of the mode's (kinetic + strain) energy, or of
            the scaled state norm when no mass matrix was given (sums to 1).
        kinetic_fractions, strain_fractions: group -> share (None without a mass matrix).
        coordinate_fractions: coordinate name -> share (same measure as energy_fractions).
        dominant_group, dominant_coordinate, label: the automatic label.
        is_penalty: flagged as a loop-closure penalty mode; ``penalty_reason`` says why.
    """

    index: int
    eigenvalue: complex
    frequency_hz: float
    undamped_frequency_hz: float
    damping_ratio: float
    shape: np.ndarray
    energy_fractions: dict
    kinetic_fractions: dict | None
    strain_fractions: dict | None
    coordinate_fractions: dict
    dominant_group: str
    dominant_coordinate: str
    label: str
    is_penalty: bool = False
    penalty_reason: str = ""

    def to_dict(self):
        """JSON-friendly summary (no shape)."""
        return {
            "index": self.index,
            "frequency_hz": self.frequency_hz,
            "undamped_frequency_hz": self.undamped_frequency_hz,
            "damping_ratio": self.damping_ratio,
            "label": self.label,
            "dominant_group": self.dominant_group,
            "dominant_coordinate": self.dominant_coordinate,
            "energy_fractions": dict(self.energy_fractions),
            "kinetic_fractions": (None if self.kinetic_fractions is None
                                  else dict(self.kinetic_fractions)),
            "strain_fractions": (None if self.strain_fractions is None
                                 else dict(self.strain_fractions)),
            "is_penalty": self.is_penalty,
            "penalty_reason": self.penalty_reason,
        }


@dc.dataclass
class RealPole:
    """A real (overdamped or first-order) eigenvalue of A.

    Attributes:
        eigenvalue: lambda, 1/s.
        time_constant_s: -1/lambda (inf for lambda = 0, negative when unstable).
        shape: real right eigenvector, largest entry 1.
        dominant_coordinate: state with the largest scaled entry.
    """

    eigenvalue: float
    time_constant_s: float
    shape: np.ndarray
    dominant_coordinate: str

    def to_dict(self):
        return {"eigenvalue": self.eigenvalue, "time_constant_s": self.time_constant_s,
                "dominant_coordinate": self.dominant_coordinate}


@dc.dataclass
class ModalResult:
    """Result of :func:`modes`: oscillatory modes and real poles."""

    modes: list
    real_poles: list

    def physical(self):
        """The modes not flagged as loop-closure penalty modes."""
        return [m for m in self.modes if not m.is_penalty]

    def find(self, label):
        """The first mode whose label or dominant group/coordinate equals ``label``."""
        for m in self.modes:
            if label in (m.label, m.dominant_group, m.dominant_coordinate):
                return m
        raise ValueError(f"no mode labelled '{label}'")

    def to_dict(self):
        return {"modes": [m.to_dict() for m in self.modes],
                "real_poles": [p.to_dict() for p in self.real_poles]}


def default_state_groups(state_names):
    """Group states by leaf-system path: the part of each name before its last '.'."""
    groups = {}
    for i, name in enumerate(state_names):
        key = name.rsplit(".", 1)[0] if "." in name else name
        groups.setdefault(key, []).append(i)
    return groups


def state_groups_matching(state_names, patterns):
    """Group states by substrings of their names.

    Args:
        state_names: e.g. ``lin.state_names``.
        patterns: group name -> list of substrings; a state joins the first group one
            of whose substrings occurs in its name.

    Returns:
        group -> state indices (groups with no state are kept, empty).
    """
    groups = {g: [] for g in patterns}
    for i, name in enumerate(state_names):
        for g, subs in patterns.items():
            if any(sub in name for sub in subs):
                groups[g].append(i)
                break
    return groups


def multibody_coordinates(lin, plant, *, path="plant"):
    """Indices of a continuous MultibodyPlant's q and v in a :class:`LinearModel`'s state.

    Args:
        lin: the linear model of a Diagram holding the plant.
        plant: the MultibodyPlant (gives nq and nv; q' = v needs nq == nv).
        path: the plant's subsystem path in ``lin.state_layout``.

    Returns:
        (position_indices, velocity_indices), for :func:`modes`.
    """
    if path not in lin.state_layout:
        raise ValueError(f"no subsystem '{path}' with state; have "
                         f"{', '.join(lin.state_layout)}")
    idx = lin.state_layout[path]
    nq, nv = plant.num_positions(), plant.num_velocities()
    if nq != nv:
        raise ValueError("the plant has nq != nv (quaternion or ball joints): q' = v does "
                         "not hold; analyse A without a mass matrix")
    return list(idx[:nq]), list(idx[nq:nq + nv])


def _normalise(vec):
    k = int(np.argmax(np.abs(vec)))
    return vec / vec[k] if abs(vec[k]) > 0 else vec


def _group_of(groups, n):
    owner = [None] * n
    for g, idx in groups.items():
        for i in idx:
            if not 0 <= i < n:
                raise ValueError(f"state group '{g}' has index {i} outside 0..{n - 1}")
            owner[i] = g
    return owner


def modes(lin, *, state_groups=None, mass_matrix=None, position_indices=None,
          velocity_indices=None, stiffness_matrix=None, state_scales=None,
          penalty_hz=150.0, penalty_coordinates=(), penalty_energy_fraction=0.5,
          coordinate_labels=None, oscillatory_tolerance=1e-9):
    """Eigen-analysis of ``lin.A`` with labels and energy fractions.

    Energy fractions (see docs/analysis.md):

    - With ``mass_matrix`` M over generalized coordinates whose positions and
      velocities sit at ``position_indices``/``velocity_indices`` of the state
      (default: the first and second halves when the state is exactly [q; v]), the
      stiffness is ``K = -M A[v, q]`` (valid where q' = v) unless ``stiffness_matrix``
      is given; its symmetric part is used. For a mode with position shape q and
      velocity shape v, coordinate i carries kinetic energy ``Re(conj(v_i) (M v)_i)/4``
      and strain energy ``Re(conj(q_i) (K q)_i)/4``; fractions are these sums per group
      over the totals. States outside q/v carry no energy in this measure.
    - Otherwise the share of state i is ``|phi_i / s_i|^2`` normalised to 1, with
      ``state_scales`` s (default 1): a state-norm fraction that is only as meaningful
      as the scales.

    Args:
        lin: a :class:`LinearModel` (or anything with ``A`` and ``state_names``).
        state_groups: group name -> state indices (default: by leaf system).
        coordinate_labels: optional coordinate name -> human label used in ``label``.
        penalty_hz: modes with undamped frequency above this are flagged as penalty.
        penalty_coordinates: coordinate or group names; a mode whose energy share in
            them exceeds ``penalty_energy_fraction`` is flagged too.

    Returns:
        :class:`ModalResult` with modes sorted by undamped frequency.
    """
    A = np.asarray(lin.A, dtype=float)
    n = A.shape[0]
    names = list(lin.state_names)
    groups = dict(state_groups) if state_groups is not None else default_state_groups(names)
    owner = _group_of(groups, n)
    labels = dict(coordinate_labels or {})
    scales = np.ones(n) if state_scales is None else np.asarray(state_scales, dtype=float)
    P = V = M = K = None
    if mass_matrix is not None:
        M = np.atleast_2d(np.asarray(mass_matrix, dtype=float))
        nq = M.shape[0]
        if position_indices is None and velocity_indices is None:
            if n != 2 * nq:
                raise ValueError("position_indices and velocity_indices are needed when the "
                                 "state is not exactly [q; v]")
            P, V = np.arange(nq), np.arange(nq, 2 * nq)
        else:
            P, V = np.asarray(position_indices, int), np.asarray(velocity_indices, int)
        if P.size != nq or V.size != nq:
            raise ValueError("mass_matrix size must match position/velocity indices")
        K = (-M @ A[np.ix_(V, P)] if stiffness_matrix is None
             else np.asarray(stiffness_matrix, dtype=float))
        K = 0.5 * (K + K.T)
    lam, vecs = np.linalg.eig(A)
    out, real = [], []
    for k in range(n):
        lk, phi = lam[k], vecs[:, k]
        if abs(lk.imag) <= oscillatory_tolerance * max(1.0, abs(lk)):
            phi_r = _normalise(np.real(phi))
            j = int(np.argmax(np.abs(phi_r / scales)))
            tc = math.inf if lk.real == 0 else -1.0 / lk.real
            real.append(RealPole(float(lk.real), tc, phi_r, names[j]))
            continue
        if lk.imag < 0:
            continue
        phi = _normalise(phi)
        if M is not None:
            coord_e, kin, strain = _energies(phi, P, V, M, K)
            coord_names = [names[i] for i in P]
            coord_groups = [owner[i] if owner[i] is not None else owner[v]
                            for i, v in zip(P, V, strict=True)]
            total = kin.sum() + strain.sum()
            coord_frac = coord_e / total if total > 0 else coord_e * 0
            kin_f = _group_sum(kin / kin.sum() if kin.sum() > 0 else kin, coord_groups, groups)
            str_f = _group_sum(strain / strain.sum() if strain.sum() != 0 else strain,
                               coord_groups, groups)
        else:
            w = np.abs(phi / scales) ** 2
            coord_frac = w / w.sum()
            coord_names, coord_groups = names, owner
            kin_f = str_f = None
        energy = _group_sum(coord_frac, coord_groups, groups)
        dom_group = max(energy, key=lambda g: energy[g])
        in_group = [i for i, g in enumerate(coord_groups) if g == dom_group]
        j = max(in_group, key=lambda i: coord_frac[i]) if in_group else int(
            np.argmax(coord_frac))
        dom_coord = coord_names[j]
        wn = abs(lk)
        mode = Mode(
            index=0, eigenvalue=complex(lk), frequency_hz=float(lk.imag / TWO_PI),
            undamped_frequency_hz=float(wn / TWO_PI), damping_ratio=float(-lk.real / wn),
            shape=phi, energy_fractions=energy, kinetic_fractions=kin_f,
            strain_fractions=str_f,
            coordinate_fractions={c: float(f) for c, f in zip(coord_names, coord_frac,
                                                                   strict=True)},
            dominant_group=dom_group, dominant_coordinate=dom_coord,
            label=labels.get(dom_coord, f"{dom_group}:{dom_coord.rsplit('.', 1)[-1]}"))
        _flag_penalty(mode, penalty_hz, penalty_coordinates, penalty_energy_fraction)
        out.append(mode)
    out.sort(key=lambda m: m.undamped_frequency_hz)
    for i, m in enumerate(out):
        m.index = i
    real.sort(key=lambda p: -p.eigenvalue)
    return ModalResult(modes=out, real_poles=real)


def _energies(phi, P, V, M, K):
    q, v = phi[P], phi[V]
    kin = 0.25 * np.real(np.conj(v) * (M @ v))
    strain = 0.25 * np.real(np.conj(q) * (K @ q))
    return kin + strain, kin, strain


def _group_sum(values, coord_groups, groups):
    out = {g: 0.0 for g in groups}
    for val, g in zip(values, coord_groups, strict=True):
        if g is not None:
            out[g] += float(val)
    return out


def _flag_penalty(mode, penalty_hz, penalty_coordinates, threshold):
    if penalty_hz is not None and mode.undamped_frequency_hz > penalty_hz:
        mode.is_penalty = True
        mode.penalty_reason = (f"loop-closure penalty: undamped frequency "
                               f"{mode.undamped_frequency_hz:.1f} Hz > {penalty_hz:g} Hz")
        return
    share = 0.0
    for name in penalty_coordinates:
        share += mode.energy_fractions.get(name, 0.0)
        if name not in mode.energy_fractions:
            share += mode.coordinate_fractions.get(name, 0.0)
    if penalty_coordinates and share > threshold:
        mode.is_penalty = True
        mode.penalty_reason = (f"loop-closure penalty: {share:.0%} of the energy in "
                               f"{', '.join(penalty_coordinates)}")


# --------------------------------------------------------------------------- MAC, tracking
def mac(phi1, phi2):
    """Modal assurance criterion ``|phi1^H phi2|^2 / ((phi1^H phi1)(phi2^H phi2))``.

    Vectors give a float in [0, 1]; matrices (shapes as columns) give the MAC matrix
    ``[i, j] = MAC(phi1[:, i], phi2[:, j])``. Invariant to complex scaling of either.
    """
    a, b = np.asarray(phi1), np.asarray(phi2)
    vec = a.ndim == 1 and b.ndim == 1
    a2, b2 = (a[:, None] if a.ndim == 1 else a), (b[:, None] if b.ndim == 1 else b)
    if a2.shape[0] != b2.shape[0]:
        raise ValueError("mode shapes must have the same length")
    num = np.abs(a2.conj().T @ b2) ** 2
    den = np.real(np.sum(a2.conj() * a2, axis=0))[:, None] * np.real(
        np.sum(b2.conj() * b2, axis=0))[None, :]
    out = np.divide(num, den, out=np.zeros_like(num), where=den > 0)
    return float(out[0, 0]) if vec else out


@dc.dataclass
class ModeTrack:
    """A mode followed across a parameter.

    Attributes:
        indices: the chosen mode index in each mode set.
        modes: the chosen :class:`Mode` objects.
        frequencies_hz, damping_ratios, labels: per parameter value.
        mac_to_previous: MAC between neighbours (length len(sets) - 1).
    """

    indices: list
    modes: list
    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    labels: list
    mac_to_previous: np.ndarray

    @property
    def min_mac(self):
        return float(self.mac_to_previous.min()) if self.mac_to_previous.size else 1.0


def _mode_list(s):
    return list(s.modes) if isinstance(s, ModalResult) else list(s)


def track_modes(mode_sets, reference, *, coordinates=None, frequency_weight=1.0):
    """Follow one mode through a sequence of mode sets by MAC and frequency proximity.

    Args:
        mode_sets: sequence of :class:`ModalResult` or lists of :class:`Mode`.
        reference: index into the first set, or a label (or dominant group/coordinate).
        coordinates: optional state indices the MAC is computed on (default: all).
        frequency_weight: candidates score ``MAC / (1 + w |f - f_prev| / f_prev)``.

    Returns:
        :class:`ModeTrack`.
    """
    sets = [_mode_list(s) for s in mode_sets]
    if not sets or not sets[0]:
        raise ValueError("track_modes needs at least one non-empty mode set")
    if isinstance(reference, int | np.integer):
        current = sets[0][int(reference)]
    else:
        matches = [m for m in sets[0]
                   if reference in (m.label, m.dominant_group, m.dominant_coordinate)]
        if not matches:
            raise ValueError(f"no mode labelled '{reference}' in the first set")
        current = matches[0]
    sel = slice(None) if coordinates is None else np.asarray(coordinates, int)
    chosen, macs = [current], []
    for modes_k in sets[1:]:
        best, best_score, best_mac = None, -1.0, 0.0
        for cand in modes_k:
            m = mac(current.shape[sel], cand.shape[sel])
            df = abs(cand.frequency_hz - current.frequency_hz) / max(current.frequency_hz,
                                                                      1e-12)
            score = m / (1.0 + frequency_weight * df)
            if score > best_score:
                best, best_score, best_mac = cand, score, m
        if best is None:
            raise ValueError("a mode set in the sequence is empty")
        chosen.append(best)
        macs.append(best_mac)
        current = best
    return ModeTrack(indices=[m.index for m in chosen], modes=chosen,
                     frequencies_hz=np.array([m.frequency_hz for m in chosen]),
                     damping_ratios=np.array([m.damping_ratio for m in chosen]),
                     labels=[m.label for m in chosen], mac_to_previous=np.array(macs))


# --------------------------------------------------------------------------- FRF
@dc.dataclass
class FrequencyResponse:
    """A frequency response H(j 2 pi f) of one output to one input.

    Attributes:
        frequencies_hz: the frequencies, Hz.
        response: complex H.
        units: e.g. "m/s^2 / N" (empty when the model carries no units).
        input_name, output_name: the channel.
    """

    frequencies_hz: np.ndarray
    response: np.ndarray
    units: str = ""
    input_name: str = ""
    output_name: str = ""

    @property
    def magnitude(self):
        return np.abs(self.response)

    @property
    def phase_deg(self):
        """Phase in degrees, unwrapped along frequency."""
        return np.degrees(np.unwrap(np.angle(self.response)))

    def to_dict(self):
        return {"frequencies_hz": self.frequencies_hz.tolist(),
                "magnitude": self.magnitude.tolist(), "phase_deg": self.phase_deg.tolist(),
                "units": self.units, "input": self.input_name, "output": self.output_name}


def frf_matrix(A, B, C, D, freqs_hz, *, chunk=256):
    """``H[k] = C (j w_k I - A)^-1 B + D`` for all k: shape (len(freqs), ny, nu).

    Uses batched linear solves (no inverses), ``chunk`` frequencies at a time.
    """
    A, B, C, D = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (A, B, C, D))
    w = TWO_PI * np.atleast_1d(np.asarray(freqs_hz, dtype=float))
    n = A.shape[0]
    out = np.empty((w.size, C.shape[0], B.shape[1]), dtype=complex)
    eye = np.eye(n)
    for s in range(0, w.size, chunk):
        ws = w[s:s + chunk]
        mats = 1j * ws[:, None, None] * eye[None] - A[None]
        X = np.linalg.solve(mats, np.broadcast_to(B, (ws.size,) + B.shape).astype(complex))
        out[s:s + chunk] = C[None] @ X + D[None]
    return out


def frf(lin, input, output, freqs_hz):
    """Frequency response of ``output`` to ``input`` of a :class:`LinearModel`.

    Args:
        lin: the linear model.
        input, output: names (or indices) of an input column and an output row.
        freqs_hz: frequencies, Hz.

    Returns:
        :class:`FrequencyResponse`.
    """
    j, i = lin.input_index(input), lin.output_index(output)
    H = frf_matrix(lin.A, lin.B[:, [j]], lin.C[[i], :], lin.D[np.ix_([i], [j])], freqs_hz)
    in_name, out_name = lin.input_names[j], lin.output_names[i]
    return FrequencyResponse(
        frequencies_hz=np.atleast_1d(np.asarray(freqs_hz, dtype=float)), response=H[:, 0, 0],
        units=frf_units(lin.units.get(in_name, ""), lin.units.get(out_name, "")),
        input_name=in_name, output_name=out_name)


def frf_units(input_unit, output_unit):
    """Unit string of a transfer function, e.g. ``frf_units("N", "m/s^2") == "m/s^2 / N"``."""
    if not input_unit and not output_unit:
        return ""
    return f"{output_unit or '1'} / {input_unit or '1'}"


# --------------------------------------------------------------------------- Campbell
@dc.dataclass
class Crossing:
    """A mode frequency crossing an excitation order line.

    Attributes:
        mode: the mode's name (key of the input mapping).
        order: the excitation order (multiples of the wheel frequency).
        speed: the crossing speed, in the units of the speeds given.
        frequency_hz: the mode frequency there, Hz.
    """

    mode: str
    order: float
    speed: float
    frequency_hz: float

    def to_dict(self):
        return dc.asdict(self)


def _wheel_hz(wheel_hz_of_speed, speeds):
    if callable(wheel_hz_of_speed):
        return np.array([float(wheel_hz_of_speed(v)) for v in speeds])
    w = np.asarray(wheel_hz_of_speed, dtype=float)
    if w.shape != speeds.shape:
        raise ValueError("wheel_hz_of_speed must be callable or have one value per speed")
    return w


def campbell(mode_frequencies_vs_speed: Mapping[str, Sequence[float]], speeds,
             wheel_hz_of_speed: Callable | Sequence[float], orders=(1, 2)):
    """Crossings of mode frequencies with the order lines ``order * f_wheel(speed)``.

    Each sign change of ``g(v) = f_mode(v) - order f_wheel(v)`` between neighbouring
    speeds (NaN values skipped; an exact zero counts once) gives one crossing at the
    linear interpolation of g; its frequency is the mode frequency interpolated there.

    Args:
        mode_frequencies_vs_speed: mode name -> frequency (Hz) at each speed.
        speeds: increasing speeds (any unit; crossings come back in the same unit).
        wheel_hz_of_speed: callable speed -> wheel rotation frequency (Hz), or an array.
        orders: excitation orders.

    Returns:
        list of :class:`Crossing`, sorted by order then speed.
    """
    v = np.asarray(speeds, dtype=float)
    if v.ndim != 1 or v.size < 2 or np.any(np.diff(v) <= 0):
        raise ValueError("speeds must be at least two strictly increasing values")
    fw = _wheel_hz(wheel_hz_of_speed, v)
    out = []
    for name, freqs in mode_frequencies_vs_speed.items():
        f = np.asarray(freqs, dtype=float)
        if f.shape != v.shape:
            raise ValueError(f"mode '{name}': need one frequency per speed")
        for order in orders:
            g = f - order * fw
            for k in range(v.size - 1):
                g0, g1 = g[k], g[k + 1]
                if not (np.isfinite(g0) and np.isfinite(g1)):
                    continue
                if g0 == 0.0:
                    s = 0.0
                elif g0 * g1 < 0 or (g1 == 0.0 and k + 1 == v.size - 1):
                    s = g0 / (g0 - g1)
                else:
                    continue
                out.append(Crossing(mode=str(name), order=order,
                                    speed=float(v[k] + s * (v[k + 1] - v[k])),
                                    frequency_hz=float(f[k] + s * (f[k + 1] - f[k]))))
    out.sort(key=lambda c: (c.order, c.speed, c.mode))
    return out


def plot_campbell(path, *, speeds, mode_frequencies_vs_speed, wheel_hz_of_speed,
                  orders=(1, 2), crossings=(), speed_label="speed", title="Campbell diagram",
                  max_frequency_hz=None):
    """Save a Campbell diagram (mode frequencies and order lines against speed) to ``path``.

    ``max_frequency_hz`` (default: 1.5 x the highest order line, at least 30 Hz) caps the
    frequency axis so the band the orders sweep stays readable; modes wholly above it are
    named in the legend with their frequency range instead of squashing the plot.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    v = np.asarray(speeds, dtype=float)
    fw = _wheel_hz(wheel_hz_of_speed, v)
    top = (max(30.0, 1.5 * max(orders) * float(np.nanmax(fw))) if max_frequency_hz is None
           else float(max_frequency_hz))
    fig, ax = plt.subplots(figsize=(7, 4.5))
    above = []
    for name, f in mode_frequencies_vs_speed.items():
        f = np.asarray(f, dtype=float)
        if np.nanmin(f) > top:
            above.append(f"{name}: {np.nanmin(f):.0f}-{np.nanmax(f):.0f} Hz")
            continue
        ax.plot(v, f, "-", lw=1.6, label=str(name))
    if above:
        ax.plot([], [], " ", label="above the axis: " + "; ".join(above))
    ax.set_ylim(0.0, top)
    for order in orders:
        ax.plot(v, order * fw, "k--", lw=0.9)
        ax.annotate(f"order {order:g}", (v[-1], order * fw[-1]), fontsize=8,
                    ha="right", va="bottom")
    for c in crossings:
        ax.plot(c.speed, c.frequency_hz, "ro", ms=5)
    ax.set_xlabel(speed_label)
    ax.set_ylabel("frequency (Hz)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


__all__ = [
    "Crossing", "FrequencyResponse", "LinearModel", "Mode", "ModalResult", "ModeTrack",
    "PortSelection", "RealPole", "campbell", "default_state_groups", "frf", "frf_matrix",
    "frf_units", "linearize", "mac", "modes", "multibody_coordinates", "plot_campbell",
    "state_groups_matching", "track_modes",
]
