"""Linear and periodic analysis of the integrated vehicle (corner / front axle).

The vehicle Diagram (:func:`~nibble_drake.diagrams.corner.build_vehicle_model`) is
linearised by AutoDiffXd through every subsystem (tire, suspension plant, steering,
friction) at straight running: uniform tires (no nonuniformity, so the Diagram is
time-invariant), curb configuration, rack centred, friction elements unloaded.

**Friction.** The linearisation is done on the ``linear`` friction build (each contact a
stuck spring whose state z is its elastic deflection, force ``k z``, ``z' = v``: the
small-amplitude state of the Iwan bank and of the rack-housing Jenkins element, whose
stuck stiffnesses are the same). At a finite amplitude each contact is replaced by its
describing function: the complex stiffness ``K(a) = k_eq + j d/a`` of the vehicle's
nonlinear element (the Iwan bank / Jenkins element with its Bouc-Wen smoothing,
:func:`~nibble_drake.systems.friction.bank_complex_stiffness`) at the contact's
displacement amplitude a. In state space this is the exact substitution
``k z -> k_eq z + c_eq z'`` with ``c_eq = Im K / omega`` (the force enters the model
only through ``k z``, so ``d xdot / dF = A[:, z] / k``). FRFs use ``K`` at each
frequency; modes use ``c_eq`` at a reference frequency (the wheel frequency).

The thesis friction (``friction_model="thesis"``) is the same substitution with the
rack-pinion contact the eq. 5.7 spring ``k_mesh2(F_TR)`` (:class:`ThesisMeshStiffness`)
plus the option's extra viscous column damping; its describing function takes F_TR, the
first-harmonic amplitude of the net tie-rod force on the rack (output ``rack_force``, the
signal of the time-domain element's estimator), not its own deflection. The estimator's
filter states are not in the model: at the unloaded operating point they do not feed back
(docs/analysis.md).

**Order-1 response** (:func:`order1_response`). A nonuniformity acts on the linear
model as its blocked hub force (the hub held; for a wheel weight m at R_H exactly the
rotating force ``m R_H Omega^2``) injected at ``hub_force_input_{side}``, the input
that adds to the tire's hub force, so the tire's own dynamic stiffness against hub
motion stays in the model. ``method="linear"`` uses the friction stuck or at given
amplitudes; ``method="periodic"`` is first-harmonic balance: the friction amplitudes
are iterated until each contact's describing function is evaluated at the amplitude
the response produces.

Units: SI inside; phasors ``y(t) = Re(Y e^{j Omega t})``, t = 0 the wheel-angle origin.
"""

import dataclasses as dc
import math
import time
import warnings

import numpy as np

from nibble_drake import units
from nibble_drake.analysis.linear import (
    LinearModel,
    ModalResult,
    campbell,
    frf_units,
    linearize,
    mac,
    modes,
    track_modes,
)
from nibble_drake.errors import InputError, SimulationError
from nibble_drake.params import Nonuniformity, ThesisFrictionParams
from nibble_drake.systems.friction import (
    bank_complex_stiffness,
    empirical_resonance_hz,
    iwan_bank,
    thesis_mesh_stiffness,
)
from nibble_drake.systems.steering import steering_matrices
from nibble_drake.systems.tire import RingModel

MODELS = {"corner": ("left",), "axle": ("left", "right")}
FRICTION_MODELS = ("iwan", "thesis", "linear")
GROUPS = ("tire", "suspension", "steering", "friction")
CONTACTS = ("rack_pinion", "rack_housing")
CONTACT_UNITS = {"rack_pinion": "rad", "rack_housing": "m"}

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

STEERING_LABELS = {"x_rack": "rack axial", "y_housing": "rack-housing axial",
                   "theta_sw": "steering-wheel torsion"}
TIRE_LABELS = {"x_T": "tread-ring fore-aft", "z_T": "tread-ring vertical",
               "phi_T": "tread-ring rotation", "phi_H": "hub (rim) rotation"}
PLANT_LABELS = (("lca_pivot", "lower-arm rotation (wheel hop)"),
                ("uca_pivot", "upper-arm rotation"),
                ("lca_slide", "lower-arm bushing axial"),
                ("uca_slide", "upper-arm bushing axial"),
                ("lca_radial", "lower-arm bushing radial"),
                ("uca_radial", "upper-arm bushing radial"),
                ("lower_ball_joint_qx", "knuckle roll"),
                ("lower_ball_joint_qy", "knuckle pitch (fore-aft)"),
                ("lower_ball_joint_qz", "knuckle steer (kingpin yaw)"))


def _side_name(name, side):
    return name if side == "left" else f"{name}_{side}"


# --------------------------------------------------------------------- friction contacts
@dc.dataclass(frozen=True)
class ThesisMeshStiffness:
    """The thesis's rack-pinion element (eq. 5.6/5.7) as a function of the tie-rod force.

    ``k_mesh2(F) = (2 pi f_n(F))^2 I_sw`` (N m/rad), ``f_n = f0 exp(-decay F / lbf)``, F
    the first-harmonic amplitude of the net tie-rod force on the rack (N): the signal the
    time-domain element's estimator listens to (``rack_force`` of the suspension loads,
    :func:`~nibble_drake.diagrams.corner.build_vehicle_model`). Without its breakaway the
    element is a spring within a cycle (F varies only with the slow estimator), so its
    describing function is real; the option's extra viscous column damping is carried by
    the contact as ``viscous_damping``.
    """

    params: ThesisFrictionParams
    sw_inertia: float

    def __call__(self, force_amplitude):
        """N m/rad at a tie-rod force amplitude (N)."""
        return float(thesis_mesh_stiffness(float(force_amplitude), self.params,
                                           self.sw_inertia))

    def resonance_hz(self, force_amplitude):
        """Eq. 5.6: the rig's steering-wheel resonance f_n (Hz) at that amplitude."""
        return float(empirical_resonance_hz(float(force_amplitude), self.params))


@dc.dataclass
class FrictionContact:
    """One friction contact of the steering in the linear model.

    Attributes:
        name: "rack_pinion" (on the steering-wheel angle, rad) or "rack_housing" (on the
            rack-housing relative displacement, m).
        state_index: index of its deflection state z in the linear model.
        stuck_stiffness: k of the stuck spring in the linearised build (N m/rad or N/m).
        stiffness, slip_force: the vehicle's nonlinear element (Jenkins elements; an
            infinite slip force is a linear spring).
        smoothing_exponent: Bouc-Wen exponent of the elements (None: exact Jenkins).
        unit: "rad" or "m" (its deflection).
        law: a stiffness law ``k(amplitude)`` replacing the Jenkins bank (the thesis's
            :class:`ThesisMeshStiffness`), or None.
        amplitude_output: the output whose first-harmonic magnitude is the amplitude the
            describing function takes (``rack_force`` for the thesis element), or None:
            the contact's own deflection.
        viscous_damping: a viscous force ``c z'`` in parallel (N m s/rad or N s/m), on top
            of the describing function (the thesis option's extra column damping).
    """

    name: str
    state_index: int
    stuck_stiffness: float
    stiffness: np.ndarray
    slip_force: np.ndarray
    smoothing_exponent: float | None
    unit: str
    law: object = None
    amplitude_output: str | None = None
    viscous_damping: float = 0.0

    @property
    def amplitude_unit(self):
        """Unit of the amplitude the describing function takes (N for the thesis)."""
        return "N" if self.amplitude_output is not None else self.unit

    def complex_stiffness(self, amplitude):
        """Describing function K(a) (complex, N/m or N m/rad); the stuck value at a = 0."""
        a = float(amplitude)
        if self.law is not None:
            return complex(self.law(max(a, 0.0)))
        if not a > 0:
            return complex(np.sum(self.stiffness))
        return complex(bank_complex_stiffness(a, self.stiffness, self.slip_force,
                                              self.smoothing_exponent))


def _friction_banks(vehicle, model):
    """The nonlinear elements of each contact: name -> (k, f, n, extra), extra a dict of
    :class:`FrictionContact` fields (law, amplitude output, viscous damping) or {}.

    The linear build's springs (``friction="linear"``) have the stuck stiffnesses of the
    Iwan elements: ``sum(k)`` of the Iwan bank and ``rack_housing_stiffness``.
    """
    iw = vehicle.friction.iwan
    k, f = iwan_bank(iw)
    if model == "linear":
        return {"rack_pinion": (np.array([float(np.sum(k))]), np.array([math.inf]), None, {}),
                "rack_housing": (np.array([iw.rack_housing_stiffness]), np.array([math.inf]),
                                 None, {})}
    if model == "thesis":
        th = vehicle.friction.thesis
        if th.apply_rack_pinion_breakaway:
            raise InputError("friction.thesis.apply_rack_pinion_breakaway: the linear/"
                             "periodic analysis supports the thesis element as a spring "
                             "(false, the default), got true")
        st = vehicle.steering
        law = ThesisMeshStiffness(params=th, sw_inertia=st.sw_inertia)
        extra = {"law": law, "amplitude_output": "rack_force",
                 "viscous_damping": max(0.0, th.total_column_damping
                                        - st.column_bearing_damping)}
        k0 = law(0.0)
        rh = (np.array([th.rack_housing_stiffness]), np.array([th.rack_housing_breakaway]),
              th.smoothing_exponent, {})
        return {"rack_pinion": (np.array([k0]), np.array([math.inf]), None, extra),
                "rack_housing": rh}
    if model != "iwan":
        raise InputError(f"--friction: the linear/periodic analysis supports "
                         f"{', '.join(FRICTION_MODELS)}, got {model!r}")
    if iw.location != "mesh":
        raise InputError("friction.iwan.location: the linear/periodic analysis supports the "
                         f"mesh placement (eq. 5.11), got {iw.location!r}")
    n = iw.smoothing_exponent
    rh = (np.array([iw.rack_housing_stiffness]), np.array([iw.rack_housing_breakaway]), n, {})
    return {"rack_pinion": (k, f, n, {}), "rack_housing": rh}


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


def _side_of(name):
    return "right" if "right" in name else "left"


def _coordinates(vm, lin):
    """Mass matrix and coordinate bookkeeping over plant, tire and steering."""
    layout = lin.state_layout
    names = lin.state_names
    P, V, blocks, cnames, cgroups, clabels = [], [], [], [], [], []
    # plant (q' = v holds: nq == nv for the revolute, prismatic and RPY ball joints)
    plant = vm.plant
    idx = layout["plant"]
    nq = plant.num_positions()
    from nibble_drake.analysis.linear import multibody_coordinates

    pq, pv = multibody_coordinates(lin, plant)
    plant_ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(plant_ctx, lin.x0[idx])
    blocks.append(np.asarray(plant.CalcMassMatrix(plant_ctx)))
    P += pq
    V += pv
    for i in pq:
        nm = names[i].split(".", 1)[-1]
        cnames.append(names[i])
        cgroups.append("suspension")
        side = "right " if "right" in nm else ""
        label = next((lab for key, lab in PLANT_LABELS if key in nm), nm)
        clabels.append(side + label)
    maxwell = []
    for side, tire in vm.tires.items():
        key = f"tire_{side}"
        idx = layout[key]
        rm = tire.model
        n = rm.n
        S = np.asarray(rm.S)  # 4 x n
        ring = rm.ring
        Mp = np.diag([ring.ring_mass, ring.ring_mass, ring.ring_inertia,
                      ring.hub_inertia + rm.nu.rim_mass * ring.rim_radius ** 2])
        blocks.append(S.T @ Mp @ S)
        P += list(idx[:n])
        V += list(idx[n:2 * n])
        for cn in rm.coordinate_names:
            cnames.append(f"{key}.{cn}")
            cgroups.append("tire")
            clabels.append(("right " if side == "right" else "") + TIRE_LABELS[cn])
        branches = [ring.kx1, ring.kx2, ring.kz1, ring.kz2, ring.kt1, ring.kt2]
        for j, kb in enumerate(branches):
            if kb > 0:
                maxwell.append((idx[2 * n + j], kb))
    idx = layout["steering"]
    Ms, _, _ = steering_matrices(vm.steering._params)
    blocks.append(Ms)
    P += list(idx[:3])
    V += list(idx[3:6])
    for cn in ("x_rack", "y_housing", "theta_sw"):
        cnames.append(f"steering.{cn}")
        cgroups.append("steering")
        clabels.append(STEERING_LABELS[cn])
    nt = sum(b.shape[0] for b in blocks)
    M = np.zeros((nt, nt))
    o = 0
    for b in blocks:
        M[o:o + b.shape[0], o:o + b.shape[0]] = b
        o += b.shape[0]
    del nq
    return M, np.array(P), np.array(V), cnames, cgroups, clabels, maxwell


def _select(lin, inputs, outputs):
    """Keep only the named inputs (columns) and outputs (rows)."""
    for names, have, kind in ((inputs, lin.input_names, "input"),
                              (outputs, lin.output_names, "output")):
        for n in names or ():
            if n not in have:
                raise InputError(f"{kind} {n!r}: expected one of {', '.join(have)}")
    ji = [lin.input_index(n) for n in inputs] if inputs else list(range(len(lin.input_names)))
    io = ([lin.output_index(n) for n in outputs] if outputs
          else list(range(len(lin.output_names))))
    return dc.replace(lin, B=lin.B[:, ji], C=lin.C[io], D=lin.D[np.ix_(io, ji)],
                      u0=lin.u0[ji], y0=lin.y0[io],
                      input_names=tuple(lin.input_names[j] for j in ji),
                      output_names=tuple(lin.output_names[i] for i in io))


def _closure_stiffness(vm, ctx, lin, M, P, V, method):
    """Stiffness matrix of the suspension's loop-closure bushings over the coordinates."""
    ctx2 = ctx.Clone()
    plant_ctx = vm.plant.GetMyMutableContextFromRoot(ctx2)
    for corner in vm.suspension.corners.values():
        corner.upper_joint_bushing.SetForceStiffnessConstants(plant_ctx, [0.0, 0.0, 0.0])
    lin2 = linearize(vm.diagram, ctx2, method=method)
    Kc = -M @ (lin.A - lin2.A)[np.ix_(V, P)]
    return 0.5 * (Kc + Kc.T)


def _state_groups(lin):
    groups = {g: [] for g in GROUPS}
    for key, idx in lin.state_layout.items():
        if key.startswith("tire") or key == "suspension_loads":  # the lateral lag
            g = "tire"
        elif key == "plant":
            g = "suspension"
        elif key == "steering":
            g = "steering"
        else:
            g = "friction"
        groups[g] += list(idx)
    return groups


def _contacts(vehicle, banks, lin):
    """The :class:`FrictionContact` of each bank on the ``linear`` build ``lin``."""
    # The build's stuck springs (the ``linear`` friction): the substitution's reference.
    build = _friction_banks(vehicle, "linear")
    contacts = {}
    for name, (k, f, n, extra) in banks.items():
        i = lin.state_layout[f"{name}_friction"][0]
        contacts[name] = FrictionContact(name=name, state_index=int(i),
                                         stuck_stiffness=float(np.sum(build[name][0])),
                                         stiffness=k, slip_force=f, smoothing_exponent=n,
                                         unit=CONTACT_UNITS[name], **extra)
    return contacts


def _uniform(sides):
    return {s: Nonuniformity() for s in sides}


def linearize_vehicle(vehicle, *, model="corner", speed=None, condition=None, friction="stuck",
                      friction_model=None, method="autodiff", reference_frequency_hz=None,
                      inputs=None, outputs=None):
    """Linearise the corner or front axle at straight running.

    Args:
        vehicle: :class:`~nibble_drake.params.Vehicle`.
        model: "corner" or "axle".
        speed: m/s (default the operating speed).
        condition: "road" or "shop" (default the operating condition).
        friction: "stuck" (small-amplitude state) or a mapping contact name ->
            displacement amplitude (``rack_pinion`` rad, ``rack_housing`` m) at which
            each contact takes its describing function.
        friction_model: the nonlinear friction whose describing functions are used:
            "iwan", "thesis" or "linear" (default the vehicle file's). The Diagram
            linearised is always the ``linear`` build (stuck springs); each model enters
            by exact substitution of its contacts. For "thesis" the rack-pinion contact
            is the eq. 5.7 spring k_mesh2(F_TR) plus the extra column damping, its
            amplitude the tie-rod force F_TR (N, output ``rack_force``), so the
            ``friction`` mapping gives ``rack_pinion`` in N; the estimator's two filter
            states are not part of the model (see docs/analysis.md).
        method: "autodiff" (AutoDiffXd through every system) or "differences".
        reference_frequency_hz: where c_eq is taken for the modes (default wheel Hz).
        inputs, outputs: optional subsets of the named inputs / outputs to keep (default
            all of :data:`INPUTS` / :data:`OUTPUTS` for the sides present).

    Returns:
        :class:`VehicleLinearModel`.
    """
    from nibble_drake.diagrams.corner import build_vehicle_model

    if model not in MODELS:
        raise InputError(f"--model: expected corner or axle, got {model!r}")
    sides = MODELS[model]
    fm = vehicle.friction.model if friction_model is None else friction_model
    banks = _friction_banks(vehicle, fm)
    start = time.perf_counter()
    vm = build_vehicle_model(vehicle, sides=sides, speed=speed, condition=condition,
                             friction="linear", nonuniformity=_uniform(sides))
    ctx = vm.default_context()
    in_ports, in_names, units_ = [], [], {}
    for name, (port, unit) in INPUTS.items():
        for s in sides:
            if "{s}" not in port and s != sides[0]:
                continue
            in_ports.append(port.format(s=s))
            in_names.append(_side_name(name, s) if "{s}" in port else name)
            units_[in_names[-1]] = unit
    # one column per distinct port component (two names may share one port)
    unique = list(dict.fromkeys(in_ports))
    out_ports, out_names = [], []
    for name, (port, unit) in OUTPUTS.items():
        for s in sides:
            if "{s}" not in port and s != sides[0]:
                continue
            out_ports.append(port.format(s=s))
            out_names.append(_side_name(name, s) if "{s}" in port else name)
            units_[out_names[-1]] = unit
    try:
        with warnings.catch_warnings():
            # ToAutoDiffXd evaluates outputs on NaN-filled scratch contexts; the result
            # is checked for finiteness below instead.
            warnings.simplefilter("ignore", RuntimeWarning)
            lin = linearize(vm.diagram, ctx, input_ports=unique, output_ports=out_ports,
                            method=method)
    except ValueError as e:
        raise SimulationError(f"linearisation failed: {e}") from None
    for m in (lin.A, lin.B, lin.C, lin.D):
        if not np.all(np.isfinite(m)):
            raise SimulationError("linearisation gave non-finite matrices at "
                                  f"{units.mps_to_mph(vm.speed):.1f} mph")
    cols = [unique.index(p) for p in in_ports]
    lin = dc.replace(lin, B=lin.B[:, cols], D=lin.D[:, cols], u0=lin.u0[cols],
                     input_names=tuple(in_names), output_names=tuple(out_names),
                     units=units_)
    if outputs:  # keep the signals the describing functions listen to
        needed = [e["amplitude_output"] for *_, e in banks.values()
                  if e.get("amplitude_output")]
        outputs = list(outputs) + [o for o in needed if o not in outputs]
    lin = _select(lin, inputs, outputs)
    contacts = _contacts(vehicle, banks, lin)
    M, P, V, cn, cg, cl, maxwell = _coordinates(vm, lin)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        K_closure = _closure_stiffness(vm, ctx, lin, M, P, V, method)
    vlm = VehicleLinearModel(
        base=lin, contacts=contacts, amplitudes={n: 0.0 for n in contacts},
        reference_frequency_hz=(vm.wheel_hz if reference_frequency_hz is None
                                else float(reference_frequency_hz)),
        speed=vm.speed, wheel_hz=vm.wheel_hz, model=model, sides=sides, friction_model=fm,
        mass_matrix=M, position_indices=P, velocity_indices=V, coordinate_names=cn,
        coordinate_groups=cg, coordinate_labels=cl, maxwell=maxwell,
        state_groups=_state_groups(lin), closure_stiffness=K_closure,
        build_time_s=time.perf_counter() - start, vehicle_model=vm)
    if friction == "stuck" or friction is None:
        return vlm
    if isinstance(friction, dict):
        return vlm.with_amplitudes(friction)
    raise InputError(f"friction: expected 'stuck' or a mapping contact -> amplitude, got "
                     f"{friction!r}")


# ------------------------------------------------------------------ excitation
def blocked_hub_force(vm, side, nonuniformity, *, samples=64):
    """First-harmonic blocked hub force [Fx, Fz] phasors (N) of one side's nonuniformity.

    The tire of the vehicle model with ``nonuniformity`` and its hub held (the HSU
    machine's force), to first order in the nonuniformity: the full (time-variant) tire
    equations evaluated on the static state give the forcing ``b(t)`` and the direct
    force ``g(t)``; the tire's Jacobians ``A = df/dx``, ``C = dF/dx`` (central
    differences, the nonuniformity's mass on the ring, parametric terms averaged) carry
    the ring's response, ``F_1 = C (j Omega I - A)^-1 b_1 + g_1``.
    ``F(t) = Re(F_1 e^{j Omega t})``. For a wheel weight alone this is exactly
    ``m R_H Omega^2 [j, -1] e^{j angle}``; tread mass and run-out match the time-domain
    HSU rig (tests).
    """
    base = vm.tires[side].model
    kw = dict(ring=base.ring, speed=base.speed, condition=base.condition,
              hub_spin=base.hub_spin, static_load=base.static_load, time_variant=True)
    rm = RingModel(nonuniformity=nonuniformity, **kw)
    twin = RingModel(nonuniformity=nonuniformity, **dict(kw, time_variant=False))
    if rm.omega <= 0:
        return np.zeros(2, dtype=complex)
    nb = rm.block_size
    W = rm.static_load
    period = 2 * math.pi / rm.omega

    def frozen(t, x):
        r = twin.evaluate(t, [float(v) for v in x], None, with_hub=False)
        return (np.array(r["xdot"], dtype=float),
                np.array([r["hub_force"][0], r["hub_force"][1] - W], dtype=float))

    # Jacobians of the tire with the nonuniformity's mass on the ring, the parametric
    # (stiffness-variation) part averaged out over four quarter periods.
    h = 1e-6
    A = np.zeros((nb, nb))
    C = np.zeros((2, nb))
    for t in period * np.arange(4) / 4:
        for j, e in enumerate(np.eye(nb)):
            (fp, gp), (fm, gm) = frozen(t, h * e), frozen(t, -h * e)
            A[:, j] += (fp - fm) / (8 * h)
            C[:, j] += (gp - gm) / (8 * h)
    ts = period * np.arange(samples) / samples
    b, g = [], []
    for t in ts:
        r = rm.evaluate(float(t), [0.0] * nb, None, with_hub=False)
        b.append(np.array(r["xdot"], dtype=float))
        g.append([float(r["hub_force"][0]), float(r["hub_force"][1]) - W])
    ph = np.exp(-1j * rm.omega * ts)
    b1 = 2.0 / samples * np.sum(np.array(b) * ph[:, None], axis=0)
    g1 = 2.0 / samples * np.sum(np.array(g) * ph[:, None], axis=0)
    x1 = np.linalg.solve(1j * rm.omega * np.eye(nb) - A, b1)
    return C @ x1 + g1


def excitation_vector(vlm, nonuniformity):
    """Input phasor vector u (over ``vlm.base.input_names``) of the blocked hub forces."""
    vm = vlm.vehicle_model
    u = np.zeros(len(vlm.base.input_names), dtype=complex)
    for side in vlm.sides:
        nu = nonuniformity.get(side) if nonuniformity else None
        if nu is None:
            continue
        f = blocked_hub_force(vm, side, nu)
        u[vlm.base.input_index(_side_name("hub_fore_aft_force", side))] += f[0]
        u[vlm.base.input_index(_side_name("hub_vertical_force", side))] += f[1]
    return u


# ------------------------------------------------------------- harmonic balance
def _respond(vlm, u, frequency_hz):
    A, B, C, D = vlm.matrices(frequency_hz)
    n = A.shape[0]
    if not frequency_hz > 0:  # standing still: no wheel order (A has zero eigenvalues)
        return np.zeros(n, dtype=complex), np.zeros(C.shape[0], dtype=complex)
    x = np.linalg.solve(2j * math.pi * frequency_hz * np.eye(n) - A, B @ u)
    return x, C @ x + D @ u


def _amplitudes_of(vlm, x, y, names):
    """The amplitude each named contact's describing function takes, from the response."""
    out = []
    for n in names:
        c = vlm.contacts[n]
        if c.amplitude_output is not None:
            out.append(abs(y[vlm.base.output_index(c.amplitude_output)]))
        else:
            out.append(abs(x[c.state_index]))
    return np.array(out)


def solve_friction_amplitudes(vlm, u, frequency_hz, *, tol=1e-8, max_iter=200):
    """Self-consistent first-harmonic friction amplitudes (harmonic balance).

    Solves ``a_c = |X_z,c(a)|`` for every contact c, X the state phasor of the linear
    model whose contacts carry their describing functions at ``a``, by Newton on
    ``log a`` (finite-difference Jacobian) from the stuck response, falling back to a
    damped fixed-point iteration.

    A contact whose describing function takes the amplitude of an output (the thesis's
    rack-pinion spring ``k_mesh2(F_TR)``, ``amplitude_output="rack_force"``) is solved by
    :func:`_solve_force_driven`: ``F = |Y_rack_force(F)|``, the other contacts made
    self-consistent at each F.

    Returns:
        (model at the solution, info dict with ``amplitudes``, ``iterations``,
        ``residual``, ``converged``; for a force-driven contact also ``roots``).
    """
    forced = [n for n, c in vlm.contacts.items() if c.amplitude_output is not None]
    if forced:
        return _solve_force_driven(vlm, u, frequency_hz, forced, tol=tol, max_iter=max_iter)
    return _solve_deflections(vlm, u, frequency_hz, list(vlm.contacts), tol=tol,
                              max_iter=max_iter)


def _solve_deflections(vlm, u, frequency_hz, names, *, tol=1e-8, max_iter=200):
    """Newton on ``log a`` for the contacts ``names`` (deflection amplitudes); the other
    contacts stay at ``vlm``'s amplitudes."""
    if not names:
        model = vlm.with_amplitudes({}, reference_frequency_hz=frequency_hz)
        return model, {"amplitudes": {}, "iterations": 0, "residual": 0.0, "converged": True}

    def amps_of(model):
        x, y = _respond(model, u, frequency_hz)
        return _amplitudes_of(model, x, y, names)

    def g(la):
        model = vlm.with_amplitudes(dict(zip(names, np.exp(la), strict=True)),
                                    reference_frequency_hz=frequency_hz)
        return np.log(np.maximum(amps_of(model), 1e-300)) - la

    a0 = amps_of(vlm.with_amplitudes({n: 0.0 for n in names},
                                     reference_frequency_hz=frequency_hz))
    if not np.all(a0 > 0):
        return vlm.with_amplitudes({n: 0.0 for n in names},
                                   reference_frequency_hz=frequency_hz), {
            "amplitudes": dict.fromkeys(names, 0.0), "iterations": 0, "residual": 0.0,
            "converged": True}
    la = np.log(a0)
    r = g(la)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - reported
        if np.max(np.abs(r)) < tol:
            break
        J = np.empty((la.size, la.size))
        h = 1e-6
        for j in range(la.size):
            e = np.zeros(la.size)
            e[j] = h
            J[:, j] = (g(la + e) - r) / h
        try:
            step = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            step = 0.5 * r
        step = np.clip(step, -1.0, 1.0)
        lam = 1.0
        while lam > 1e-3:
            r_new = g(la + lam * step)
            if np.max(np.abs(r_new)) < np.max(np.abs(r)):
                break
            lam *= 0.5
        else:  # no Newton descent: damped fixed point
            r_new = g(la + 0.5 * r)
            step, lam = 0.5 * r, 1.0
        la = la + lam * step
        r = r_new
    amps = dict(zip(names, np.exp(la).tolist(), strict=True))
    model = vlm.with_amplitudes(amps, reference_frequency_hz=frequency_hz)
    res = float(np.max(np.abs(r)))
    return model, {"amplitudes": amps, "iterations": it, "residual": res,
                   "converged": bool(res < max(tol, 1e-6))}


_FORCE_GRID = np.geomspace(1e-2, 1e2, 81)
"""Bracketing grid of the force-driven harmonic balance, in units of the stuck response."""


def _solve_force_driven(vlm, u, frequency_hz, forced, *, tol=1e-8, max_iter=200, grid=None):
    """Harmonic balance of a contact whose stiffness is a law of an output amplitude.

    With F the amplitude the law takes (the thesis: the tie-rod force amplitude, N) and
    ``Y(F)`` the response of the model with that contact at F and every other contact
    self-consistent (:func:`_solve_deflections`), the solutions are the roots of
    ``g(F) = |Y(F)| - F``. ``g(0) > 0`` (a response); the roots are bracketed on the
    grid ``F0 * grid`` (F0 = |Y(0)|) and refined by Brent's method. The one taken is the
    smallest: the time-domain element's estimator starts at F = 0 and rises while
    ``|Y(F)| > F``, so it settles on the first root (where g falls through zero, stable
    for the slow estimator loop); all roots are reported (``roots``; more than one means
    a jump region).
    """
    from scipy.optimize import brentq

    if len(forced) != 1:
        raise InputError(f"friction contacts {forced}: at most one contact can take an "
                         "output amplitude")
    name = forced[0]
    c = vlm.contacts[name]
    others = [n for n in vlm.contacts if n != name]
    out_i = vlm.base.output_index(c.amplitude_output)
    calls = [0]

    def solve_at(F):
        calls[0] += 1
        m = vlm.with_amplitudes({name: F}, reference_frequency_hz=frequency_hz)
        m, inner = _solve_deflections(m, u, frequency_hz, others, tol=tol, max_iter=max_iter)
        _, y = _respond(m, u, frequency_hz)
        return abs(y[out_i]), m, inner

    F0, m0, inner0 = solve_at(0.0)
    if not F0 > 0:
        return m0, {"amplitudes": {name: 0.0, **inner0["amplitudes"]}, "iterations": 1,
                    "residual": 0.0, "converged": bool(inner0["converged"]), "roots": [0.0]}

    def g(F):
        return solve_at(F)[0] - F

    Fs = F0 * np.asarray(_FORCE_GRID if grid is None else grid, dtype=float)
    gs = np.array([g(F) for F in Fs])
    if gs[0] <= 0:
        raise SimulationError(f"harmonic balance ({name}): no root above "
                              f"{Fs[0]:.3g} {c.amplitude_unit}")
    roots = []
    for k in np.flatnonzero(np.sign(gs[:-1]) != np.sign(gs[1:])):
        roots.append(float(brentq(g, Fs[k], Fs[k + 1], xtol=1e-12 * Fs[k + 1],
                                  rtol=1e-12, maxiter=100)))
    if not roots:
        raise SimulationError(f"harmonic balance ({name}): |Y(F)| > F up to "
                              f"{Fs[-1]:.3g} {c.amplitude_unit}; no self-consistent "
                              "amplitude")
    F = roots[0]
    Y, model, inner = solve_at(F)
    res = abs(Y - F) / F
    amps = {name: F, **inner["amplitudes"]}
    return model, {"amplitudes": amps, "iterations": calls[0], "residual": float(res),
                   "converged": bool(res < max(tol, 1e-6) and inner["converged"]),
                   "roots": roots}


def _summary(vlm, u, frequency_hz):
    x, y = _respond(vlm, u, frequency_hz)
    lin = vlm.base
    left = vlm.sides[0]

    def out(name):
        return y[lin.output_index(name)]

    def hub(side, comp):
        # The tire's hub force = its response to the hub motion + the blocked force.
        name = _side_name("hub_force_x" if comp == 0 else "hub_force_z", side)
        inp = _side_name("hub_fore_aft_force" if comp == 0 else "hub_vertical_force", side)
        return out(name) + u[lin.input_index(inp)]

    sw = out("sw_accel")
    res = {
        "sw_accel_order1_dps2": units.rad_to_deg(abs(sw)),
        "sw_accel_order1_phase_deg": float(np.degrees(np.angle(sw))),
        "tie_rod_force_order1_N": float(abs(out("tie_rod_force"))),
        "t1h_N": float(abs(hub(left, 0))),
        "r1h_N": float(abs(hub(left, 1))),
        "rack_force_order1_N": float(abs(out("rack_force"))),
    }
    for side in vlm.sides:
        res[f"tie_rod_force_order1_{side}_N"] = float(abs(out(_side_name("tie_rod_force",
                                                                          side))))
    return res, x, y


def order1_response(vehicle, *, model="corner", speed=None, nonuniformity=None,
                    friction="stuck", friction_model=None, method="linear", condition=None,
                    linear_model=None):
    """Order-1 (wheel-frequency) steady response to the tire nonuniformity, no transient.

    Args:
        vehicle: :class:`~nibble_drake.params.Vehicle`.
        model: "corner" or "axle". speed: m/s (default the operating speed).
        nonuniformity: side -> :class:`~nibble_drake.params.Nonuniformity` (default the
            vehicle's operating ones).
        friction: a friction model name ("iwan", "linear"; as for
            :func:`~nibble_drake.analysis.vehicle_run.simulate_vehicle`), or for method
            "linear" the friction state: "stuck" or contact -> amplitude.
        friction_model: "iwan", "thesis" or "linear" (default the vehicle file's).
        method: "linear" (FRF at the wheel frequency times the blocked hub forces) or
            "periodic" (first-harmonic balance with the friction's describing functions,
            amplitudes iterated to self-consistency).
        linear_model: a :class:`VehicleLinearModel` to reuse (same speed and model).

    Returns:
        dict with ``sw_accel_order1_dps2``, ``tie_rod_force_order1_N`` (and per side),
        ``t1h_N``, ``r1h_N``, ``rack_force_order1_N``, ``friction_amplitudes``,
        ``wheel_hz``, ``speed_mph``, ``method``, ``wall_time_s`` (+ harmonic-balance info;
        with the thesis friction ``thesis_mesh``: the tie-rod force amplitude F_TR (N) the
        eq. 5.7 stiffness is taken at, that stiffness, eq. 5.6's f_n and the extra
        damping).
    """
    if method not in ("linear", "periodic"):
        raise InputError(f"--method: expected linear or periodic, got {method!r}")
    if isinstance(friction, str) and friction in FRICTION_MODELS:
        friction_model, friction = friction, "stuck"  # a model name, as simulate_vehicle's
    start = time.perf_counter()
    vlm = linear_model or linearize_vehicle(vehicle, model=model, speed=speed,
                                            condition=condition, friction_model=friction_model)
    if nonuniformity is None:
        nonuniformity = {s: getattr(vehicle.operating, s) for s in vlm.sides}
    u = excitation_vector(vlm, nonuniformity)
    f = vlm.wheel_hz
    info = {}
    if method == "periodic":
        vlm, info = solve_friction_amplitudes(vlm, u, f)
        if not info["converged"]:
            raise SimulationError(f"harmonic balance did not converge at "
                                  f"{units.mps_to_mph(vlm.speed):.1f} mph (residual "
                                  f"{info['residual']:.2g})")
    else:
        if isinstance(friction, dict):
            vlm = vlm.with_amplitudes(friction)
        elif friction not in ("stuck", None):
            raise InputError(f"friction: expected 'stuck' or contact -> amplitude, got "
                             f"{friction!r}")
        vlm = vlm.with_amplitudes({}, reference_frequency_hz=f)
    res, x, _ = _summary(vlm, u, f)
    res.update({
        "speed_mph": units.mps_to_mph(vlm.speed), "wheel_hz": f, "model": vlm.model,
        "method": method, "friction": vlm.friction_model,
        "friction_amplitudes": {n: float(abs(x[c.state_index]))
                                for n, c in vlm.contacts.items()},
        "friction_amplitude_units": {n: c.unit for n, c in vlm.contacts.items()},
        "wall_time_s": time.perf_counter() - start,
    })
    for n, c in vlm.contacts.items():
        if isinstance(c.law, ThesisMeshStiffness):
            F = vlm.amplitudes.get(n, 0.0)
            res["thesis_mesh"] = {"tie_rod_force_amplitude_N": F,
                                  "stiffness_nm_per_rad": c.law(F),
                                  "resonance_hz": c.law.resonance_hz(F),
                                  "extra_damping_nm_s_per_rad": c.viscous_damping}
    if info:
        res["harmonic_balance"] = {k: v for k, v in info.items() if k != "amplitudes"}
        mults = quasi_floquet_multipliers(vlm)
        res["floquet_multipliers_abs_max"] = float(np.max(np.abs(mults)))
    return res


def nonzero_eigenvalues(vlm):
    """Eigenvalues (1/s) of the describing-function model at its amplitudes, without the
    zero ones: constant offsets (the wheel's spin angle, friction states, a standing
    tire's lateral contact) that neither grow nor decay."""
    lam = np.linalg.eigvals(vlm.linear_model().A)
    return lam[np.abs(lam) > 1e-6]


def quasi_floquet_multipliers(vlm):
    """``exp(lambda T)`` of the describing-function model over one wheel period T.

    The Floquet multipliers of the orbit in the quasi-linear (describing-function)
    approximation: inside the unit circle = the harmonic-balance orbit is stable.
    Zero eigenvalues (constant offsets, multipliers 1) are left out.
    """
    T = 1.0 / vlm.wheel_hz if vlm.wheel_hz > 0 else 0.0
    return np.exp(nonzero_eigenvalues(vlm) * T)


# --------------------------------------------------------------------- operating friction
def operating_friction_model(vehicle, *, model="corner", speed=None, nonuniformity=None,
                             condition=None, friction_model=None):
    """The linear model with the friction at the self-consistent amplitudes of the
    operating nonuniformity at ``speed`` (e.g. the 28 g case), and the HB info."""
    vlm = linearize_vehicle(vehicle, model=model, speed=speed, condition=condition,
                            friction_model=friction_model)
    if nonuniformity is None:
        nonuniformity = {s: getattr(vehicle.operating, s) for s in vlm.sides}
    u = excitation_vector(vlm, nonuniformity)
    return solve_friction_amplitudes(vlm, u, vlm.wheel_hz)


# ------------------------------------------------------------------------ Campbell
STEERING_LABEL = "steering-wheel torsion"


def steering_mode(result: ModalResult, *, low_hz=5.0, high_hz=30.0):
    """The non-penalty mode labelled steering-wheel torsion (lowest in the band)."""
    for m in result.physical():
        if m.label == STEERING_LABEL and low_hz <= m.frequency_hz <= high_hz:
            return m
    raise SimulationError(f"no mode labelled '{STEERING_LABEL}' between {low_hz:g} and "
                          f"{high_hz:g} Hz")


def campbell_vehicle(vehicle, *, speeds, model="corner", friction="stuck", condition=None,
                     friction_model=None, orders=(1, 2), progress=None):
    """Mode frequencies against speed, tracked by MAC, and their order-line crossings.

    Args:
        speeds: m/s, increasing (at least two).
        friction: "stuck" or "operating" (the self-consistent amplitudes of the
            vehicle's operating nonuniformity at each speed).

    Each mode of the first speed is followed by MAC on the mass-carrying coordinates
    (:func:`~nibble_drake.analysis.linear.track_modes`) and named by its label there; the
    labels along a track can change where two modes veer and exchange character.

    Returns:
        dict with ``speeds_mps``, ``wheel_hz``, ``tracks`` (name ->
        :class:`~nibble_drake.analysis.linear.ModeTrack`), ``crossings`` (list of dicts
        with ``mode`` (the track's name), ``order``, ``speed_mph``, ``frequency_hz``,
        ``label_at_crossing``: the track's label at the nearest speed) and ``min_mac``.
    """
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or speeds.size < 2 or np.any(np.diff(speeds) <= 0):
        raise InputError("--speeds-mph: expected at least two increasing speeds")
    if friction not in ("stuck", "operating"):
        raise InputError(f"--friction-state: expected stuck or operating, got {friction!r}")
    sets, wheel = [], []
    coords = None
    for k, v in enumerate(speeds):
        if friction == "operating" and v > 0:
            vlm, _ = operating_friction_model(vehicle, model=model, speed=float(v),
                                              condition=condition,
                                              friction_model=friction_model)
        else:
            vlm = linearize_vehicle(vehicle, model=model, speed=float(v), condition=condition,
                                    friction_model=friction_model)
        res = vlm.modes()
        sets.append(res.physical())
        wheel.append(vlm.wheel_hz)
        coords = vlm.position_indices
        if progress is not None:
            progress(k + 1, speeds.size)
    tracks = {}
    first = sets[0]
    for m in first:
        name = m.label
        if name in tracks:
            name = f"{name} ({m.frequency_hz:.1f} Hz)"
        tr = track_modes(sets, first.index(m), coordinates=coords)
        tracks[name] = tr
    mode_freqs = {n: tr.frequencies_hz for n, tr in tracks.items()}
    crossings = campbell(mode_freqs, units.mps_to_mph(speeds), np.asarray(wheel),
                         orders=orders)
    return {
        "speeds_mps": speeds, "wheel_hz": np.asarray(wheel), "tracks": tracks,
        "crossings": [{"mode": c.mode, "order": c.order, "speed_mph": c.speed,
                       "frequency_hz": c.frequency_hz,
                       "label_at_crossing": tracks[c.mode].labels[int(np.argmin(np.abs(
                           units.mps_to_mph(speeds) - c.speed)))]} for c in crossings],
        "min_mac": {n: tr.min_mac for n, tr in tracks.items()},
    }


__all__ = [
    "CONTACTS", "FrictionContact", "INPUTS", "OUTPUTS", "STEERING_LABEL",
    "VehicleLinearModel", "blocked_hub_force", "campbell_vehicle", "excitation_vector",
    "linearize_vehicle", "mac", "operating_friction_model", "order1_response",
    "nonzero_eigenvalues", "quasi_floquet_multipliers", "solve_friction_amplitudes",
    "steering_mode",
]
