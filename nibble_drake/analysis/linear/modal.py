"""Modes of a :class:`~nibble_drake.analysis.linear.state_space.LinearModel`.

:func:`modes` does the eigen-analysis of ``A``: damped and undamped frequencies, damping
ratios, shapes, per-group energy fractions, labels, penalty-mode flags.
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake.analysis.linear.state_space import TWO_PI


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
