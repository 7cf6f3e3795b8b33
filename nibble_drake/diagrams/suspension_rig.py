"""Suspension rig: one corner with forces applied at the wheel centre (thesis ch. 4).

The corner plant of :mod:`nibble_drake.systems.suspension` with its hub-force
input exported (``hub_force`` = [Fx, Fz], N, corner frame, added to the static
wheel load) and the inner tie rod either fixed (``rack="fixed"``, the thesis's
stand-alone suspension) or on a rack mass (``rack="mass"``). ``toe="locked"``
blocks the knuckle's rotation about the kingpin (thesis fig. 6.10).

Exported output ``rig_outputs`` (see ``OUTPUTS``): tie-rod force (N, tension
+), toe angle (rad, toe-in +), hub x, z (m), hub xdot, zdot (m/s), strut
force (N, compression +) and the upper-ball-joint gap (m, 3 components).
"""

import dataclasses as dc

import numpy as np
from pydrake.systems.framework import DiagramBuilder, LeafSystem_
from pydrake.systems.primitives import ConstantVectorSource, Multiplexer
from pydrake.systems.scalar_conversion import TemplateSystem

from nibble_drake.errors import InputError, SimulationError
from nibble_drake.systems.suspension import add_suspension

OUTPUTS = ("tie_rod_force", "toe_angle", "hub_x", "hub_z", "hub_xdot", "hub_zdot",
           "strut_force", "gap_x", "gap_y", "gap_z")
OUT = {name: i for i, name in enumerate(OUTPUTS)}
TOE_LOCK_FACTOR = 1000.0  # toe-lock stiffness / tie-rod toe stiffness (locked toe)


@TemplateSystem.define("RackMass_")
def RackMass_(T):
    """A rack as a mass on a spring-damper to ground (rig use only)."""

    class Impl(LeafSystem_[T]):
        """Rack mass (kg) on a spring (N/m) and damper (N s/m) to ground.

        Input ``rack_force`` (N, along +x_rack); output ``rack_state``
        [x, xdot] (m, m/s), state only.
        """

        def _construct(self, mass, stiffness, damping, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._args = (mass, stiffness, damping)
            index = self.DeclareContinuousState(1, 1, 0)
            self.DeclareVectorInputPort("rack_force", 1)
            self.DeclareStateOutputPort("rack_state", index)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._args, converter=converter)

        def DoCalcTimeDerivatives(self, context, derivatives):
            m, k, c = self._args
            x = context.get_continuous_state_vector().CopyToVector()
            f = self.get_input_port(0).Eval(context)[0]
            derivatives.get_mutable_vector().SetFromVector(
                np.array([x[1], (f - k * x[0] - c * x[1]) / m]))

    return Impl


RackMass = RackMass_[None]


@dc.dataclass
class SuspensionRig:
    """A built rig: the diagram and its parts.

    Attributes:
        diagram: the Diagram (input ``hub_force``, output ``rig_outputs``).
        model: :class:`nibble_drake.systems.suspension.SuspensionModel`.
        vehicle: the vehicle it was built from.
        toe, rack: the options it was built with.
    """

    diagram: object
    model: object
    vehicle: object
    toe: str
    rack: str

    def curb_context(self):
        """A diagram context at the curb static equilibrium (hub force 0)."""
        ctx = self.diagram.CreateDefaultContext()
        self.diagram.GetInputPort("hub_force").FixValue(ctx, np.zeros(2))
        return ctx

    def outputs(self, context):
        """The ``rig_outputs`` vector at a context, as a dict."""
        y = self.diagram.GetOutputPort("rig_outputs").Eval(context)
        return {name: float(y[i]) for i, name in enumerate(OUTPUTS)}


def tie_rod_toe_stiffness(vehicle):
    """N m/rad, rough toe stiffness of the tie rod: K_tr * (steering-arm lever)^2."""
    s = vehicle.suspension
    lever = np.hypot(s.geometry.knuckle_tie_rod_joint[0], s.geometry.knuckle_tie_rod_joint[1])
    return s.tie_rod_stiffness * lever ** 2


def build_suspension_rig(vehicle, *, toe="free", rack="fixed", lateral_force=True,
                         include_tread_ring_mass=True):
    """Build the corner rig (left corner).

    Args:
        vehicle: :class:`nibble_drake.params.Vehicle`.
        toe: "free" (normal tie rod) or "locked" (rotation about the kingpin
            blocked by a torsional spring 1000x the tie rod's toe stiffness).
        rack: "fixed" (inner tie rod on the chassis) or "mass" (inner tie rod on
            the rack mass ``steering.rack_mass`` with the hydraulic damping
            ``steering.hydraulic_damping`` and the column-mount stiffness seen
            at the rack, K_b2 / r_p^2).
        lateral_force: the lateral tire force at the contact point (road).
        include_tread_ring_mass: the whole wheel assembly on the knuckle
            (True: no tire model in the rig).
    """
    if toe not in ("free", "locked"):
        raise InputError(f"--toe: expected free or locked, got {toe!r}")
    if rack not in ("fixed", "mass"):
        raise InputError(f"rack: expected fixed or mass, got {rack!r}")
    builder = DiagramBuilder()
    k_lock = TOE_LOCK_FACTOR * tie_rod_toe_stiffness(vehicle) if toe == "locked" else 0.0
    model = add_suspension(builder, vehicle, sides=("left",), lateral_force=lateral_force,
                           include_tread_ring_mass=include_tread_ring_mass,
                           toe_lock_stiffness=k_lock, toe_lock_damping=1e-3 * k_lock)
    loads = model.loads
    builder.ExportInput(loads.GetInputPort("left_hub_force"), "hub_force")
    if rack == "fixed":
        src = builder.AddNamedSystem("fixed_rack", ConstantVectorSource(np.zeros(2)))
        builder.Connect(src.get_output_port(), loads.GetInputPort("rack_state"))
    else:
        st = vehicle.steering
        rm = builder.AddNamedSystem("rack", RackMass(
            st.rack_mass, st.column_mount_stiffness / st.pinion_radius ** 2,
            st.hydraulic_damping))
        builder.Connect(loads.GetOutputPort("rack_force"), rm.get_input_port(0))
        builder.Connect(rm.GetOutputPort("rack_state"), loads.GetInputPort("rack_state"))
    mux = builder.AddNamedSystem("rig_output_mux", Multiplexer([1, 1, 4, 1, 3]))
    for i, name in enumerate(("left_tie_rod_force", "left_toe_angle", "left_hub_state",
                              "left_strut_force", "left_upper_joint_gap")):
        builder.Connect(loads.GetOutputPort(name), mux.get_input_port(i))
    builder.ExportOutput(mux.get_output_port(), "rig_outputs")
    diagram = builder.Build()
    diagram.set_name("suspension_rig")
    return SuspensionRig(diagram=diagram, model=model, vehicle=vehicle, toe=toe, rack=rack)


def solve_static(rig, *, hub_force=(0.0, 0.0), context=None):
    """Static equilibrium of the rig under a constant extra hub force [Fx, Fz] (N).

    Starts from ``context`` (default the curb) and returns a new context at
    equilibrium (all velocities zero, rack at rest).
    """
    from scipy.optimize import root

    diagram, plant = rig.diagram, rig.model.plant
    ctx = (rig.curb_context() if context is None else context.Clone())
    diagram.GetInputPort("hub_force").FixValue(ctx, np.asarray(hub_force, float))
    pctx = plant.GetMyMutableContextFromRoot(ctx)
    nq = plant.num_positions()
    x_plant0 = plant.GetPositionsAndVelocities(pctx).copy()
    has_rack = rig.rack == "mass"
    if has_rack:
        rack = diagram.GetSubsystemByName("rack")
        rctx = rack.GetMyMutableContextFromRoot(ctx)

    def set_z(z):
        x = x_plant0.copy()
        x[:nq] = z[:nq]
        x[nq:] = 0.0
        plant.SetPositionsAndVelocities(pctx, x)
        if has_rack:
            rctx.SetContinuousState(np.array([z[nq], 0.0]))

    def residual(z):
        set_z(z)
        vdot = plant.EvalTimeDerivatives(pctx).get_vector().CopyToVector()[nq:]
        r = plant.CalcMassMatrix(pctx) @ vdot
        if has_rack:
            r = np.append(r, rack.get_input_port(0).Eval(rctx)[0] - rack._args[1] * z[nq])
        return r

    z0 = x_plant0[:nq].copy()
    if has_rack:
        z0 = np.append(z0, rctx.get_continuous_state_vector()[0])
    sol = root(residual, z0, method="hybr", options={"xtol": 1e-13})
    if np.max(np.abs(residual(sol.x))) > 1e-3:
        raise SimulationError(f"static equilibrium did not converge ({sol.message})")
    set_z(sol.x)
    return ctx



# ------------------------------------------------------------- linear analysis
def linearize_rig(rig, context):
    """Linearise the rig about an equilibrium context (AutoDiffXd).

    Returns the Drake LinearSystem: input ``hub_force`` [Fx, Fz] (N), output
    ``rig_outputs`` (see ``OUTPUTS``), state = the diagram's continuous state.
    """
    from pydrake.systems.primitives import Linearize

    d = rig.diagram
    return Linearize(d, context, input_port_index=d.GetInputPort("hub_force").get_index(),
                     output_port_index=d.GetOutputPort("rig_outputs").get_index(),
                     equilibrium_check_tolerance=1e-3)


def frequency_response(lin, freqs_hz, *, direction):
    """Complex FRF H(j w) = C (j w I - A)^-1 B + D for one hub-force direction.

    Returns an array (n_freq, n_outputs): outputs per newton of hub force.
    """
    col = {"fore_aft": 0, "vertical": 1}[direction]
    A, B, C, D = lin.A(), lin.B()[:, col], lin.C(), lin.D()[:, col]
    n = A.shape[0]
    out = []
    for f in np.asarray(freqs_hz, float):
        s = 2j * np.pi * f
        out.append(C @ np.linalg.solve(s * np.eye(n) - A, B) + D)
    return np.array(out)


def corner_modes(rig, lin):
    """Modes of the linearised corner, labelled.

    Each entry: ``frequency_hz`` (|lambda| / 2 pi), ``damping_ratio``,
    ``overdamped`` (a real pole: a relaxation, not an oscillation; listed
    once per real eigenvalue), ``label`` and the shares used for it. The
    strain energy of the mode shape is split by element: a mode with more
    than half of it in the upper-ball-joint loop-closure bushing is
    "loop closure (penalty)", more than half in the radial bushing slides
    "bushing radial"; otherwise the label is the largest of the wheel-centre
    fore-aft and vertical motion and the toe rotation times the wheel
    assembly's radius of gyration about the kingpin.
    """
    plant = rig.model.plant
    s = rig.vehicle.suspension
    nq = plant.num_positions()
    A, C = lin.A(), lin.C()
    M = _mass_matrix(rig)
    K = -M @ A[nq:2 * nq, :nq]
    K = 0.5 * (K + K.T)
    k_ball = s.ball_joint_stiffness
    idx = rig.model.state_indices("left")
    radial = []
    for arm, k_ax in (("lca", s.lca_bushing_axial_stiffness),
                      ("uca", s.uca_bushing_axial_stiffness)):
        for d in ("y", "z"):
            if f"{arm}_radial_{d}" in idx:
                radial.append((idx[f"{arm}_radial_{d}"], s.bushing_radial_to_axial_ratio * k_ax))
    r_g = float(np.sqrt(s.kingpin_inertia / s.wheel_assembly_mass))
    evals, evecs = np.linalg.eig(A)
    modes = []
    for lam, vec in zip(evals, evecs.T, strict=True):
        if lam.imag < -1e-9:
            continue
        q = vec[:nq]
        y = C @ vec
        gap = y[[OUT["gap_x"], OUT["gap_y"], OUT["gap_z"]]]
        pe = float(np.real(np.conj(q) @ K @ q))
        share_ball = float(k_ball * np.real(np.vdot(gap, gap)) / pe) if pe > 0 else 0.0
        share_radial = float(sum(k * abs(q[i]) ** 2 for i, k in radial) / pe) if pe > 0 else 0.0
        measures = {"fore-aft": abs(y[OUT["hub_x"]]), "wheel hop (vertical)": abs(y[OUT["hub_z"]]),
                    "toe about kingpin": abs(y[OUT["toe_angle"]]) * r_g}
        total = sum(measures.values()) or 1.0
        if share_ball > 0.5:
            label = "loop closure (penalty)"
        elif share_radial > 0.5:
            label = "bushing radial"
        else:
            label = max(measures, key=measures.get)
        modes.append({"frequency_hz": float(abs(lam) / (2 * np.pi)),
                      "damping_ratio": float(-lam.real / abs(lam)) if abs(lam) > 0 else 1.0,
                      "label": label, "overdamped": bool(abs(lam.imag) < 1e-9),
                      "loop_closure_energy_share": share_ball,
                      "radial_bushing_energy_share": share_radial,
                      "shares": {k: float(v / total) for k, v in measures.items()}})
    return sorted(modes, key=lambda m: m["frequency_hz"])


def _mass_matrix(rig, context=None):
    plant = rig.model.plant
    ctx = rig.curb_context() if context is None else context
    return plant.CalcMassMatrix(plant.GetMyContextFromRoot(ctx))


def rig_sweep(vehicle, *, direction, force_N, freqs_hz, toe="free", rack="fixed"):
    """Steady-state amplitudes of the rig under a sinusoidal hub force (linear FRF).

    Returns a dict with ``frequencies_hz``, ``tie_rod_force_amplitude_N``,
    ``knuckle_yaw_amplitude_deg`` (toe), ``hub_x_amplitude_mm``,
    ``hub_z_amplitude_mm``, and the rig's labelled ``modes``.
    """
    if direction not in ("fore_aft", "vertical"):
        raise InputError(f"--direction: expected fore_aft or vertical, got {direction!r}")
    rig = build_suspension_rig(vehicle, toe=toe, rack=rack)
    ctx = solve_static(rig)
    lin = linearize_rig(rig, ctx)
    H = frequency_response(lin, freqs_hz, direction=direction)
    amp = np.abs(H) * force_N
    return {
        "frequencies_hz": [float(f) for f in freqs_hz],
        "tie_rod_force_amplitude_N": amp[:, OUT["tie_rod_force"]].tolist(),
        "knuckle_yaw_amplitude_deg": np.degrees(amp[:, OUT["toe_angle"]]).tolist(),
        "hub_x_amplitude_mm": (1e3 * amp[:, OUT["hub_x"]]).tolist(),
        "hub_z_amplitude_mm": (1e3 * amp[:, OUT["hub_z"]]).tolist(),
        "modes": corner_modes(rig, lin),
        "_H": H,
    }


def wheel_travel_study(vehicle, *, travel_m=0.05, n=11):
    """Camber, toe, gap and tie-rod force over +-travel_m of wheel travel.

    Quasi-static: the rig (toe free, inner tie rod fixed) under extra vertical
    hub forces chosen to move the wheel centre over the range (solved
    statically, compliance included). Returns lists keyed ``travel_mm``,
    ``camber_deg``, ``toe_deg``, ``upper_joint_gap_mm``, ``tie_rod_force_N``,
    ``vertical_force_N``.
    """
    from nibble_drake.systems.suspension import corner_report

    rig = build_suspension_rig(vehicle)
    curb = solve_static(rig)
    lin = linearize_rig(rig, curb)
    compliance = float(np.real(frequency_response(lin, [0.0], direction="vertical")
                               [0, OUT["hub_z"]]))
    targets = np.linspace(-1.0, 1.0, n) * travel_m * 1.05
    rows = {k: [] for k in ("travel_mm", "camber_deg", "toe_deg", "upper_joint_gap_mm",
                            "tie_rod_force_N", "vertical_force_N")}
    order = np.argsort(np.abs(targets))
    results = {}
    for i in order:
        z_target = targets[i]
        force = z_target / compliance
        ctx = curb
        for _ in range(6):  # secant on the (slightly nonlinear) wheel rate
            ctx = solve_static(rig, hub_force=(0.0, force), context=ctx)
            z = rig.outputs(ctx)["hub_z"]
            if abs(z - z_target) < 1e-5:
                break
            force += (z_target - z) / compliance
        rep = corner_report(ctx, rig.model, "left")
        results[i] = (z, rep, force)
    for i in range(n):
        z, rep, force = results[i]
        rows["travel_mm"].append(1e3 * z)
        rows["camber_deg"].append(float(np.degrees(rep["alignment"]["camber"])))
        rows["toe_deg"].append(float(np.degrees(rep["alignment"]["toe"])))
        rows["upper_joint_gap_mm"].append(1e3 * rep["upper_joint_gap"])
        rows["tie_rod_force_N"].append(rep["tie_rod_force"])
        rows["vertical_force_N"].append(force)
    return rows


# Parameters whose share in the in-band corner modes is reported.
SENSITIVITY_PARAMETERS = (
    "suspension.tie_rod_stiffness", "suspension.kingpin_inertia", "tire.cornering_stiffness",
    "suspension.knuckle_mass", "suspension.wheel_assembly_mass", "suspension.spring_stiffness",
    "suspension.damper_coefficient", "suspension.lca_bushing_axial_stiffness",
    "suspension.uca_bushing_axial_stiffness")


def rig_modes(vehicle, *, toe="free", rack="fixed"):
    """Labelled modes of the rig about its curb equilibrium."""
    rig = build_suspension_rig(vehicle, toe=toe, rack=rack)
    return corner_modes(rig, linearize_rig(rig, solve_static(rig)))


def mode_sensitivities(vehicle, *, toe="free", rack="fixed", fmin=1.0, fmax=20.0,
                       parameters=SENSITIVITY_PARAMETERS, rel_step=0.05):
    """The underdamped, physical modes in [fmin, fmax] Hz and what puts them there.

    For each such mode: its frequency, damping ratio, label and the
    logarithmic sensitivity d ln f / d ln p of its frequency to each
    parameter p (central difference, +-``rel_step``), matched by label and
    nearest frequency; ``dominant_parameters`` holds the three largest.
    """
    from nibble_drake.vehicle import get_parameter, with_parameter

    base = [m for m in rig_modes(vehicle, toe=toe, rack=rack)
            if fmin <= m["frequency_hz"] <= fmax and not m["overdamped"]
            and m["label"] not in ("loop closure (penalty)", "bushing radial")]
    if not base:
        return []
    sens = [dict() for _ in base]
    for name in parameters:
        value = get_parameter(vehicle, name)
        f_pm = []
        for sgn in (+1, -1):
            modes = rig_modes(with_parameter(vehicle, name, value * (1 + sgn * rel_step)),
                              toe=toe, rack=rack)
            f_pm.append([min((m for m in modes if m["label"] == b["label"]),
                             key=lambda m, b=b: abs(m["frequency_hz"] - b["frequency_hz"]),
                             default={"frequency_hz": np.nan})["frequency_hz"] for b in base])
        for i in range(len(base)):
            sens[i][name] = float(np.log(f_pm[0][i] / f_pm[1][i])
                                  / np.log((1 + rel_step) / (1 - rel_step)))
    out = []
    for b, s in zip(base, sens, strict=True):
        top = sorted(s, key=lambda k: -abs(s[k]) if np.isfinite(s[k]) else 0.0)[:3]
        out.append({"label": b["label"], "frequency_hz": b["frequency_hz"],
                    "damping_ratio": b["damping_ratio"], "sensitivities": s,
                    "dominant_parameters": {k: s[k] for k in top}})
    return out
