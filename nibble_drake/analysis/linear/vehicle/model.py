"""The linearised vehicle: :class:`VehicleLinearModel`, its named inputs and outputs.

The model carries the stuck-friction :class:`~nibble_drake.analysis.linear.LinearModel` of
the vehicle Diagram and its friction contacts
(:mod:`~nibble_drake.analysis.linear.vehicle.friction`); it substitutes each contact's
describing function (``k z -> k_eq z + c_eq z'``) for FRFs and modes, and labels the modes
by the coordinate carrying the largest kinetic energy, with per-subsystem energy fractions
and loop-closure penalty flags. It is built by
:func:`~nibble_drake.analysis.linear.vehicle.linearize.linearize_vehicle`.

Units: SI inside; phasors ``y(t) = Re(Y e^{j Omega t})``, t = 0 the wheel-angle origin.
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake.analysis.linear import (
    LinearModel,
    frf_units,
    modes,
)
from nibble_drake.analysis.linear.vehicle.friction import _contacts, _friction_banks
from nibble_drake.errors import InputError

MODELS = {"corner": ("left",), "axle": ("left", "right")}
GROUPS = ("tire", "suspension", "steering", "friction")

# Named inputs: name -> (exported port with component, unit). "{s}" is the side.
INPUTS = {
    "hub_fore_aft_force": ("hub_force_input_{s}[0]", "N"),
    "hub_vertical_force": ("hub_force_input_{s}[1]", "N"),
    "tie_rod_force": ("rack_force_input", "N"),
    "shaker_force": ("rack_force_input", "N"),
}
"""The FRF inputs. ``tie_rod_force`` and ``shaker_force`` are both the external force on
the rack along +x_rack: the Appendix D shaker pushes on the outer tie-rod end along the
tie rod, and the (axially stiff) tie rod carries it to the rack; its small direct share
into the knuckle is neglected (docs/analysis.md)."""

OUTPUTS = {
    "sw_accel": ("sw_angular_acceleration", "rad/s^2"),
    "sw_rate": ("sw_angular_rate", "rad/s"),
    "pinion_rate": ("pinion_angular_rate", "rad/s"),
    "tie_rod_force": ("tie_rod_force_{s}", "N"),
    "rack_acceleration": ("rack_acceleration", "m/s^2"),
    "rack_housing_acceleration": ("rack_housing_acceleration", "m/s^2"),
    "rack_force": ("rack_force", "N"),
    "knuckle_yaw_rate": ("knuckle_yaw_rate_{s}", "rad/s"),
    "toe_angle": ("toe_angle_{s}", "rad"),
    "hub_force_x": ("hub_force_{s}[0]", "N"),
    "hub_force_z": ("hub_force_{s}[1]", "N"),
    "uca_acceleration_x": ("uca_acceleration_{s}[0]", "m/s^2"),
    "lca_acceleration_x": ("lca_acceleration_{s}[0]", "m/s^2"),
    "uca_acceleration_y": ("uca_acceleration_{s}[1]", "m/s^2"),
    "lca_acceleration_y": ("lca_acceleration_{s}[1]", "m/s^2"),
}
"""The FRF outputs (SI). Per-side ones carry a ``_right`` suffix for the right side."""


def _side_name(name, side):
    return name if side == "left" else f"{name}_{side}"

# ------------------------------------------------------------------------ the model
@dc.dataclass
class VehicleLinearModel:
    """The linearised vehicle with friction contacts that can take describing functions.

    Attributes:
        base: :class:`~nibble_drake.analysis.linear.LinearModel` of the stuck-friction
            model; inputs/outputs carry the names of :data:`INPUTS` / :data:`OUTPUTS`.
        contacts: name -> :class:`FrictionContact`.
        amplitudes: contact name -> displacement amplitude (0: stuck).
        reference_frequency_hz: frequency at which ``c_eq = Im K / omega`` is taken for
            the real state-space model (modes); the wheel frequency by default.
        speed: m/s. wheel_hz: Hz. model: corner|axle. sides: tuple.
        mass_matrix, position_indices, velocity_indices: generalized coordinates with mass
            (plant, tire, steering) for the energy fractions.
        coordinate_names, coordinate_groups, coordinate_labels: per coordinate.
        maxwell: list of (state index, branch stiffness) of the tire's Maxwell forces.
        state_groups: subsystem -> state indices.
        closure_stiffness: the loop-closure bushings' share of the coordinate stiffness
            (the difference of ``-M A[v, q]`` with and without the bushing's force
            stiffness), for flagging penalty modes.
        vehicle_model: the :class:`~nibble_drake.diagrams.corner.VehicleModel` linearised.
        condition: road|shop of the linearised model (which radius turns the wheels).
    """

    base: LinearModel
    contacts: dict
    amplitudes: dict
    reference_frequency_hz: float
    speed: float
    wheel_hz: float
    model: str
    sides: tuple
    friction_model: str
    mass_matrix: np.ndarray
    position_indices: np.ndarray
    velocity_indices: np.ndarray
    coordinate_names: list
    coordinate_groups: list
    coordinate_labels: list
    maxwell: list
    state_groups: dict
    closure_stiffness: np.ndarray = None
    build_time_s: float = 0.0
    vehicle_model: object = dc.field(default=None, repr=False)
    condition: str = "road"  # road|shop, as linearised

    # ------------------------------------------------------------ friction substitution
    def with_amplitudes(self, amplitudes, *, reference_frequency_hz=None):
        """A copy with the contacts at ``amplitudes`` (name -> amplitude, missing = kept)."""
        amps = dict(self.amplitudes)
        for name, a in dict(amplitudes or {}).items():
            if name not in self.contacts:
                raise InputError(f"friction amplitude: unknown contact {name!r}; have "
                                 f"{', '.join(self.contacts)}")
            if not (math.isfinite(float(a)) and float(a) >= 0):
                raise InputError(f"friction amplitude {name}: expected >= 0, got {a}")
            amps[name] = float(a)
        f_ref = (self.reference_frequency_hz if reference_frequency_hz is None
                 else float(reference_frequency_hz))
        return dc.replace(self, amplitudes=amps, reference_frequency_hz=f_ref)

    def with_friction_model(self, friction_model):
        """A copy whose contacts are those of another friction model (stuck), on the same
        linearised build (every model is a substitution on the ``linear`` build)."""
        vehicle = self.vehicle_model.vehicle
        for *_, extra in _friction_banks(vehicle, friction_model).values():
            out = extra.get("amplitude_output")
            if out and out not in self.base.output_names:
                raise InputError(f"friction {friction_model}: the model lacks output {out!r}")
        contacts = _contacts(vehicle, _friction_banks(vehicle, friction_model), self.base)
        return dc.replace(self, contacts=contacts, amplitudes={n: 0.0 for n in contacts},
                          friction_model=friction_model)

    def contact_stiffness(self, frequency_hz=None):
        """name -> complex stiffness of each contact at its amplitude (rate independent;
        a contact's ``viscous_damping`` is added by :meth:`matrices`)."""
        return {n: c.complex_stiffness(self.amplitudes.get(n, 0.0))
                for n, c in self.contacts.items()}

    def matrices(self, frequency_hz=None, *, complex_stiffness=None):
        """(A, B, C, D) with each contact's force ``k_eq z + c_eq z'``.

        ``c_eq = Im K / (2 pi frequency_hz) + viscous_damping`` (default the reference
        frequency).
        """
        lin = self.base
        A, B, C, D = (lin.A.copy(), lin.B.copy(), lin.C.copy(), lin.D.copy())
        f = self.reference_frequency_hz if frequency_hz is None else float(frequency_hz)
        w = 2 * math.pi * max(f, 1e-9)
        ks = complex_stiffness or self.contact_stiffness(f)
        for name, c in self.contacts.items():
            i = c.state_index
            K = ks[name]
            b_f = lin.A[:, i] / c.stuck_stiffness  # d xdot / d F
            d_f = lin.C[:, i] / c.stuck_stiffness  # d y / d F
            c_eq = K.imag / w + c.viscous_damping
            row_x = (K.real - c.stuck_stiffness) * np.eye(A.shape[0])[i] + c_eq * lin.A[i]
            row_u = c_eq * lin.B[i]
            A += np.outer(b_f, row_x)
            B += np.outer(b_f, row_u)
            C += np.outer(d_f, row_x)
            D += np.outer(d_f, row_u)
        return A, B, C, D

    def linear_model(self, frequency_hz=None):
        """The real :class:`LinearModel` with the friction at its amplitudes."""
        A, B, C, D = self.matrices(frequency_hz)
        return dc.replace(self.base, A=A, B=B, C=C, D=D)

    # ------------------------------------------------------------------------ FRF
    def response_matrix(self, frequencies_hz, inputs=None, outputs=None):
        """Complex H[k, out, in] with the exact complex contact stiffness at each frequency.

        Also returns the state responses X[k, state, in]."""
        lin = self.base
        ji = [lin.input_index(n) for n in (inputs or lin.input_names)]
        io = [lin.output_index(n) for n in (outputs or lin.output_names)]
        freqs = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
        H = np.empty((freqs.size, len(io), len(ji)), dtype=complex)
        X = np.empty((freqs.size, lin.A.shape[0], len(ji)), dtype=complex)
        n = lin.A.shape[0]
        for k, f in enumerate(freqs):
            A, B, C, D = self.matrices(f)
            xk = np.linalg.solve(2j * math.pi * f * np.eye(n) - A, B[:, ji])
            X[k] = xk
            H[k] = C[io] @ xk + D[np.ix_(io, ji)]
        return H, X

    def frf(self, input, output, frequencies_hz):
        """:class:`~nibble_drake.analysis.linear.FrequencyResponse` of one channel."""
        from nibble_drake.analysis.linear import FrequencyResponse

        lin = self.base
        if input not in lin.input_names:
            raise InputError(f"--input: expected one of {', '.join(lin.input_names)}, got "
                             f"{input!r}")
        if output not in lin.output_names:
            raise InputError(f"--output: expected one of {', '.join(lin.output_names)}, got "
                             f"{output!r}")
        H, _ = self.response_matrix(frequencies_hz, [input], [output])
        return FrequencyResponse(
            frequencies_hz=np.atleast_1d(np.asarray(frequencies_hz, dtype=float)),
            response=H[:, 0, 0], units=frf_units(lin.units.get(input, ""),
                                                 lin.units.get(output, "")),
            input_name=input, output_name=output)

    # ---------------------------------------------------------------------- modes
    def modes(self, *, penalty_hz=None, penalty_fraction=0.5):
        """Modes with per-subsystem kinetic/strain energy fractions and labels.

        Energies of a mode shape (complex, amplitude-free): kinetic
        ``Re(conj(v_i) (M v)_i)/4`` per generalized coordinate with mass (plant,
        tire, steering), strain ``Re(conj(q_i) (K q)_i)/4`` with ``K = -M A[v, q]``
        (symmetric part), plus the tire's Maxwell branches ``|F|^2 / (4 k)`` and the
        friction contacts ``k_eq |z|^2 / 4``. The label is the coordinate carrying the
        largest kinetic energy (where the inertia moves; a friction contact is a
        spring and never names a mode); ``dominant_group`` is its subsystem.

        Penalty modes: the suspension's kinematic loop is closed by a stiff bushing
        (drake-idioms.md); a mode with more than ``penalty_fraction`` of its strain
        energy in that bushing (``closure_strain_fraction``) is flagged as a
        loop-closure penalty mode; optionally also every mode above ``penalty_hz``.
        """
        lin = self.linear_model()
        res = modes(lin, state_groups=self.state_groups, penalty_hz=None)
        M = self.mass_matrix
        P, V = self.position_indices, self.velocity_indices
        K = -M @ lin.A[np.ix_(V, P)]
        K = 0.5 * (K + K.T)
        ks = self.contact_stiffness(self.reference_frequency_hz)
        for m in res.modes:
            phi = m.shape
            q, v = phi[P], phi[V]
            kin = 0.25 * np.real(np.conj(v) * (M @ v))
            strain = 0.25 * np.real(np.conj(q) * (K @ q))
            kin_g = {g: 0.0 for g in GROUPS}
            str_g = {g: 0.0 for g in GROUPS}
            for j, g in enumerate(self.coordinate_groups):
                kin_g[g] += float(kin[j])
                str_g[g] += float(strain[j])
            for i, kb in self.maxwell:
                str_g["tire"] += 0.25 * abs(phi[i]) ** 2 / kb
            for name, c in self.contacts.items():
                str_g["friction"] += 0.25 * ks[name].real * abs(phi[c.state_index]) ** 2
            tk, ts = sum(kin_g.values()), sum(str_g.values())
            tot = tk + ts
            m.kinetic_fractions = {g: (kin_g[g] / tk if tk > 0 else 0.0) for g in GROUPS}
            m.strain_fractions = {g: (str_g[g] / ts if ts != 0 else 0.0) for g in GROUPS}
            m.energy_fractions = {g: ((kin_g[g] + str_g[g]) / tot if tot != 0 else 0.0)
                                  for g in GROUPS}
            j = int(np.argmax(kin))
            m.coordinate_fractions = {self.coordinate_names[i]: float(kin[i] / tk)
                                      for i in range(kin.size)} if tk > 0 else {}
            m.dominant_group = self.coordinate_groups[j]
            m.dominant_coordinate = self.coordinate_names[j]
            m.label = self._label(j, kin, q)
            closure = (0.25 * float(np.real(np.conj(q) @ (self.closure_stiffness @ q)))
                       if self.closure_stiffness is not None else 0.0)
            m.closure_strain_fraction = closure / ts if ts > 0 else 0.0
            m.is_penalty, m.penalty_reason = False, ""
            if m.closure_strain_fraction > penalty_fraction:
                m.is_penalty = True
                m.penalty_reason = (f"loop-closure penalty: {m.closure_strain_fraction:.0%} of "
                                    "the strain energy in the closing bushing")
            elif penalty_hz is not None and m.undamped_frequency_hz > penalty_hz:
                m.is_penalty = True
                m.penalty_reason = (f"above {penalty_hz:g} Hz: outside the model's range "
                                    f"({m.closure_strain_fraction:.0%} in the closing "
                                    "bushing)")
        return res

    def _label(self, j, kin, q):
        """The coordinate label; an axle mode moving both sides' copies of the coordinate
        about equally is named for both, with the relative sign of the joint coordinates
        (``L+R`` same sign, ``L-R`` opposite)."""
        label = self.coordinate_labels[j]
        name = self.coordinate_names[j]
        other = (name.replace("right", "left") if "right" in name
                 else name.replace("left", "right"))
        if other == name or other not in self.coordinate_names:
            return label
        i = self.coordinate_names.index(other)
        if kin[i] < 0.5 * kin[j]:
            return label
        base = label.removeprefix("right ")
        same = np.real(np.conj(q[j]) * q[i]) > 0
        return f"{base} L{'+' if same else '-'}R"

    def state_coordinates(self):
        """Indices of the mass-carrying generalized positions (for MAC tracking)."""
        return self.position_indices
