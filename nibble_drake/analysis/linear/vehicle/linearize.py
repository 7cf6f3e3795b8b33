"""Linearisation of the integrated vehicle (corner / front axle) at straight running.

The vehicle Diagram (:func:`~nibble_drake.diagrams.corner.build_vehicle_model`) is
linearised by AutoDiffXd through every subsystem (tire, suspension plant, steering,
friction) at straight running: uniform tires (no nonuniformity, so the Diagram is
time-invariant), curb configuration, rack centred, friction elements unloaded, on the
``linear`` friction build (:mod:`~nibble_drake.analysis.linear.vehicle.friction`). The
bookkeeping here gives the model its mass matrix and coordinate names, groups and labels
(for the modes' energy fractions) and the loop-closure bushings' stiffness (for flagging
penalty modes).
"""

import dataclasses as dc
import time
import warnings

import numpy as np

from nibble_drake import units
from nibble_drake.analysis.linear import (
    linearize,
)
from nibble_drake.analysis.linear.vehicle.friction import _contacts, _friction_banks
from nibble_drake.analysis.linear.vehicle.model import (
    GROUPS,
    INPUTS,
    MODELS,
    OUTPUTS,
    VehicleLinearModel,
    _side_name,
)
from nibble_drake.errors import InputError, SimulationError
from nibble_drake.params import Nonuniformity
from nibble_drake.systems.steering import steering_matrices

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

def _uniform(sides):
    return {s: Nonuniformity() for s in sides}


def _named_ports(table, sides, units_):
    """Ports and names of :data:`INPUTS` or :data:`OUTPUTS` for ``sides`` (a per-side entry
    once per side, suffixed; the others once); each name's unit goes into ``units_``."""
    ports, names = [], []
    for name, (port, unit) in table.items():
        for s in sides:
            if "{s}" not in port and s != sides[0]:
                continue
            ports.append(port.format(s=s))
            names.append(_side_name(name, s) if "{s}" in port else name)
            units_[names[-1]] = unit
    return ports, names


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
    units_ = {}
    in_ports, in_names = _named_ports(INPUTS, sides, units_)
    # one column per distinct port component (two names may share one port)
    unique = list(dict.fromkeys(in_ports))
    out_ports, out_names = _named_ports(OUTPUTS, sides, units_)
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
        build_time_s=time.perf_counter() - start, vehicle_model=vm, condition=vm.condition)
    if friction == "stuck" or friction is None:
        return vlm
    if isinstance(friction, dict):
        return vlm.with_amplitudes(friction)
    raise InputError(f"friction: expected 'stuck' or a mapping contact -> amplitude, got "
                     f"{friction!r}")
