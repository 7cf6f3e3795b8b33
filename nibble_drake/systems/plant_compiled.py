"""The compiled form of a Diagram built around one MultibodyPlant (the corner, the axle).

:func:`compile_plant_diagram` traces every system but the plant once, symbolically (the
Python leaf systems are TemplateSystems, Drake's primitives convert too), with every
connection between them resolved by substitution, and rebuilds the Diagram from Drake's
C++ primitives:

- ``equations``: one ``SymbolicVectorSystem`` with the state of all those systems (in the
  source Diagram's order) and their time derivatives; its output is the state and the
  spatial forces' components that are not constant;
- ``kinematics``: the plant state -> rotation (9), position (3) and spatial velocity (6)
  of every body the equations read, the plant's own kinematics traced symbolically
  (the equations read them as variables, so each is evaluated once per evaluation, not
  inside every force that uses it);
- ``wrenches`` + ``applied_wrenches``: each body's net wrench about its origin in body
  axes, applied by Drake's ``Propeller`` (six unit "propellers" per body, exact);
- ``channels``: the exported outputs (evaluated only when something reads them, i.e.
  when a logger samples);
- ``instruments`` (systems that read the plant's accelerations: the arm accelerometers,
  logged only): their outputs as expressions of ``[q, v, vdot]``, ``vdot`` the plant's
  generalized acceleration output.

Measured on the corner (48 states, 75 mph, state changed every call): one
``CalcTimeDerivatives`` 383 us in the Python form, 85 us compiled from it, 60 us compiled
from the arrangement with the strut, the rack and the tie rods in the plant (what
``build_vehicle_model(leaf="compiled")`` traces; the plant 16 us of it); the axle 861 ->
104 us (benchmarks/results.md). Drake's ``Expression`` evaluation costs about 1-4 ns per character
of an expression's text and shares nothing between outputs; a ``SymbolicVectorSystem``
costs about 2 us plus 0.1 us per input variable per evaluation (its stateless dummy
derivative included). Forms measured and not kept: the generalized forces ``sum J^T F``
as expressions (100 us alone: a Jacobian per force point); the forces written against
the plant state directly (1.4 ms: every force re-evaluates the kinematics); and common
subexpressions hoisted into 1-4 stages of their own (123-350 us: each stage's input
population costs more than the sharing saves).
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform_, RotationMatrix_
from pydrake.multibody.math import SpatialVelocity_
from pydrake.multibody.plant import MultibodyPlant, Propeller, PropellerInfo
from pydrake.multibody.tree import BodyIndex
from pydrake.symbolic import Expression, MakeVectorVariable, Variable
from pydrake.systems.framework import DiagramBuilder, InputPortIndex, OutputPortIndex
from pydrake.systems.primitives import Demultiplexer, MatrixGain, Multiplexer

from nibble_drake.errors import InputError
from nibble_drake.systems.compiled import _connect, _copy, _expr, _ids, svs

KINEMATIC_PORTS = {
    "body_poses": "get_body_poses_output_port",
    "body_spatial_velocities": "get_body_spatial_velocities_output_port",
    "body_spatial_accelerations": "get_body_spatial_accelerations_output_port",
}
"""The plant's abstract outputs a compiled reader may read, by the plant method that gives them."""


def _flat_pose(X):
    R = X.rotation().matrix()
    return [R[i, j] for i in range(3) for j in range(3)] + list(X.translation())


def _pose_of(vars18):
    R = np.array(vars18[:9], dtype=object).reshape(3, 3)
    return (RigidTransform_[Expression](RotationMatrix_[Expression](
        np.vectorize(Expression)(R)), np.array([Expression(v) for v in vars18[9:12]])),
        SpatialVelocity_[Expression](np.array([Expression(v) for v in vars18[12:15]]),
                                     np.array([Expression(v) for v in vars18[15:18]])))


def _force_flat(F):
    """[p_BoBq_B (3), torque (3), force (3)] of an ExternallyAppliedSpatialForce."""
    return list(F.p_BoBq_B) + list(F.F_Bq_W.rotational()) + list(F.F_Bq_W.translational())


# ------------------------------------------------------------------ diagrams
def _reads_acceleration(system, conns, plant):
    acc = int(plant.get_body_spatial_accelerations_output_port().get_index())
    return any(dst is system and src is plant and int(j) == acc
               for (dst, _), (src, j) in conns.items())


def compile_plant_diagram(diagram):
    """``diagram`` (one MultibodyPlant and systems around it) with its equations in C++.

    Everything but the plant and the acceleration-reading instruments is traced once on
    Expression, as one Diagram (every internal connection resolved by substitution), into
    one ``SymbolicVectorSystem`` (the *equations*) whose state is those systems' state in
    the source Diagram's order. The plant's kinematics it reads come from a second one (the
    *kinematics*: the plant state -> pose and spatial velocity of the bodies read), the
    spatial forces it applies go to the plant as a body-axes wrench at each body's origin
    through Drake's ``Propeller`` (six unit "propellers" per body: exact, C++). Systems
    that read the plant's accelerations (instruments, logged only) are compiled against
    the plant's state and generalized accelerations.

    The compiled Diagram's continuous state is the source Diagram's (the plant first) and
    the constant dummy states of its stateless stages
    (:func:`~nibble_drake.systems.compiled.svs`).

    Returns:
        The compiled Diagram (same exported port names and sizes).
    """
    conns = diagram.connection_map()
    systems = list(diagram.GetSystems())
    plants = [x for x in systems if isinstance(x, MultibodyPlant)]
    if len(plants) > 1 or (plants and systems[0] is not plants[0]):
        raise InputError(f"{diagram.get_name()}: expected at most one MultibodyPlant, "
                         "added first")
    plant = plants[0] if plants else None
    kin_ports = ({int(getattr(plant, m)().get_index()): k for k, m in KINEMATIC_PORTS.items()}
                 if plant is not None else {})
    loggers = [x for x in systems if plant is not None and x is not plant
               and _reads_acceleration(x, conns, plant)]
    rest = [x for x in systems if x is not plant and x not in loggers]

    # 1. The rest as one Diagram, its plant-side ports exported.
    rb = DiagramBuilder()
    copies = {id(x): rb.AddNamedSystem(x.get_name(), _copy(x)) for x in rest}
    reads, exported_in = {}, []  # abstract reads of the plant; source exported inputs
    force_out = gen_out = None
    if plant is not None:
        kin_ports[int(plant.get_state_output_port().get_index())] = "state"
        kin_ports[int(plant.get_generalized_acceleration_output_port().get_index())] = \
            "generalized_acceleration"
        spatial_in = int(plant.get_applied_spatial_force_input_port().get_index())
        generalized_in = int(plant.get_applied_generalized_force_input_port().get_index())
    for (dst, i), (src, j) in conns.items():
        if id(dst) in copies and src is plant:
            name = f"{dst.get_name()}.{dst.get_input_port(i).get_name()}"
            rb.ExportInput(copies[id(dst)].get_input_port(i), name)
            if int(j) not in kin_ports:
                raise InputError(f"{name}: cannot compile a read of the plant's "
                                 f"{plant.get_output_port(j).get_name()}")
            reads[name] = kin_ports[int(j)]
        elif dst is plant and id(src) in copies:
            if int(i) == spatial_in and force_out is None:
                force_out = rb.ExportOutput(copies[id(src)].get_output_port(j), "__forces__")
            elif int(i) == generalized_in and gen_out is None:
                gen_out = rb.ExportOutput(copies[id(src)].get_output_port(j),
                                          "__generalized_forces__")
            else:
                raise InputError(f"{diagram.get_name()}: one spatial-force and one "
                                 "generalized-force source into the plant can be compiled")
        elif id(dst) in copies and id(src) in copies:
            rb.Connect(copies[id(src)].get_output_port(j), copies[id(dst)].get_input_port(i))
    for i in range(diagram.num_input_ports()):
        name = diagram.get_input_port(i).get_name()
        first = True
        for x, j in diagram.GetInputPortLocators(InputPortIndex(i)):
            if id(x) not in copies:
                raise InputError(f"{diagram.get_name()}.{name}: an exported input of the "
                                 "plant or an instrument cannot be compiled")
            if first:
                rb.ExportInput(copies[id(x)].get_input_port(j), name)
                exported_in.append(name)
                first = False
            else:
                rb.ConnectInput(name, copies[id(x)].get_input_port(j))
    out_names = []
    for i in range(diagram.num_output_ports()):
        x, j = diagram.get_output_port_locator(OutputPortIndex(i))
        if id(x) in copies:
            name = diagram.get_output_port(i).get_name()
            rb.ExportOutput(copies[id(x)].get_output_port(j), name)
            out_names.append(name)
    rest_diagram = rb.Build()

    # 2. Trace it, the plant kinematics as variables.
    psym = plant.ToSymbolic() if plant is not None else None
    pctx = psym.CreateDefaultContext() if plant is not None else None
    nb = psym.num_bodies() if plant is not None else 0
    sym = rest_diagram.ToSymbolic()
    ctx = sym.CreateDefaultContext()
    t = Variable("t")
    ctx.SetTime(Expression(t))
    nx = ctx.num_continuous_states()
    x = MakeVectorVariable(nx, "x") if nx else np.array([], dtype=object)
    if nx:
        ctx.SetContinuousState([Expression(e) for e in x])
    body_vars = [MakeVectorVariable(18, f"body{i}_") for i in range(nb)]
    inputs = {}
    # The plant's state and generalized accelerations, where something reads them as vectors.
    plant_x = (MakeVectorVariable(psym.num_multibody_states(), "plant_x")
               if plant is not None else np.array([], dtype=object))
    plant_vdot = (MakeVectorVariable(psym.num_velocities(), "plant_vdot")
                  if plant is not None else np.array([], dtype=object))
    for name, kind in reads.items():
        port = sym.GetInputPort(name)
        if kind == "body_poses":
            port.FixValue(ctx, AbstractValue.Make([_pose_of(bv)[0] for bv in body_vars]))
        elif kind == "body_spatial_velocities":
            port.FixValue(ctx, AbstractValue.Make([_pose_of(bv)[1] for bv in body_vars]))
        elif kind == "state":
            port.FixValue(ctx, [Expression(e) for e in plant_x])
        elif kind == "generalized_acceleration":
            port.FixValue(ctx, [Expression(e) for e in plant_vdot])
        else:
            raise InputError(f"{name}: cannot compile a read of the plant's {kind}")
    for name in exported_in:
        port = sym.GetInputPort(name)
        inputs[name] = MakeVectorVariable(port.size(), f"{name}_")
        port.FixValue(ctx, [Expression(e) for e in inputs[name]])
    f = np.array([], dtype=object)
    if nx:
        d = sym.AllocateTimeDerivatives()
        sym.CalcTimeDerivatives(ctx, d)
        f = np.array(d.get_vector().CopyToVector(), dtype=object)
    outs = [np.array(sym.GetOutputPort(n).Eval(ctx), dtype=object).reshape(-1)
            for n in out_names]
    forces = list(sym.get_output_port(force_out).Eval(ctx)) if force_out is not None else []
    # The forces' non-constant components are outputs of the equations (each evaluated
    # once), the wrench assembly a second system that reads them as variables.
    flat, flat_vars, forces_v = [], [], []
    for k, F in enumerate(forces):
        comps = []
        for m, c in enumerate(_force_flat(F)):
            c = _expr(c)
            if c.GetVariables().size() == 0:
                comps.append(c)
            else:
                v = Variable(f"force{k}_{m}")
                flat.append(c)
                flat_vars.append(v)
                comps.append(Expression(v))
        forces_v.append((int(F.body_index), comps))
    wrench_bodies, wrenches = _body_wrenches(forces_v, body_vars)
    gen = ([_expr(e) for e in sym.get_output_port(gen_out).Eval(ctx)]
           if gen_out is not None else [])
    if _ids(list(f) + flat + gen) & _ids(plant_vdot):
        raise InputError(f"{diagram.get_name()}: a derivative or a force reads the plant's "
                         "accelerations (an algebraic loop)")
    n_flat = len(flat)
    flat = flat + gen  # the generalized forces ride with the forces' components
    used = _ids(list(f) + [e for y in outs for e in y] + flat)
    r_ids = {v.get_id() for i, _ in forces_v for v in body_vars[i][:9]}
    used = used | r_ids  # the wrench assembly reads the force bodies' rotations
    bodies = [i for i in range(nb) if used & _ids(body_vars[i])]

    # 3. The compiled Diagram: plant, equations, kinematics, propellers, instruments.
    b = DiagramBuilder()
    new_plant = b.AddNamedSystem(plant.get_name(), plant.Clone()) if plant else None
    # The equations: state, derivatives and the forces (every derivative evaluation).
    # The exported channels: a second system, evaluated when something reads them.
    # Only the kinematic quantities something reads (of 18 per body).
    kin_index = [(i, k) for i in bodies for k in range(18) if body_vars[i][k].get_id() in used]
    kin_vars = np.array([body_vars[i][k] for i, k in kin_index], dtype=object)
    plant_x_used = [k for k, v in enumerate(plant_x) if v.get_id() in used]
    plant_vdot_used = [k for k, v in enumerate(plant_vdot) if v.get_id() in used]
    pieces = ([("__kinematics__", kin_vars)] if bodies else []) + (
        [("__plant_state__", plant_x[plant_x_used])] if plant_x_used else []) + (
        [("__plant_vdot__", plant_vdot[plant_vdot_used])] if plant_vdot_used else []) + [
        (n, inputs[n]) for n in exported_in]
    need = _ids(list(f) + flat)
    eq_pieces = [(n, v) for n, v in pieces if need & _ids(v)]
    eq_sys = b.AddNamedSystem("equations", svs(
        time=t, state=x, input=np.concatenate([v for _, v in eq_pieces]) if eq_pieces else (),
        dynamics=f, output=list(x) + flat))
    kin = None
    if bodies:
        y_kin = []
        qv_vars = np.concatenate([MakeVectorVariable(psym.num_positions(), "q"),
                                  MakeVectorVariable(psym.num_velocities(), "v")])
        psym.SetPositionsAndVelocities(pctx, [Expression(e) for e in qv_vars])
        poses = psym.get_body_poses_output_port().Eval(pctx)
        vels = psym.get_body_spatial_velocities_output_port().Eval(pctx)
        full = {i: _flat_pose(poses[i]) + list(vels[i].rotational()) + list(
            vels[i].translational()) for i in bodies}
        y_kin = [full[i][k] for i, k in kin_index]
        kin = b.AddNamedSystem("kinematics", svs(time=t, input=qv_vars, output=y_kin))
        b.Connect(new_plant.get_state_output_port(), kin.get_input_port(0))
    ch_sys = None
    if outs:
        ch_pieces = ([("__state__", x)] if nx else []) + pieces
        ch_sys = b.AddNamedSystem("channels", svs(
            time=t, input=np.concatenate([v for _, v in ch_pieces]) if ch_pieces else (),
            output=[e for y in outs for e in y]))
    parts = [(n, m) for n, m in (("x", nx), ("forces", n_flat), ("generalized", len(gen)))
             if m]
    dm = b.AddSystem(Demultiplexer([m for _, m in parts]))
    b.Connect(eq_sys.get_output_port(0), dm.get_input_port(0))
    part = {n: dm.get_output_port(k) for k, (n, _) in enumerate(parts)}
    state_port, flat_port = part.get("x"), part.get("forces")
    if "generalized" in part:
        b.Connect(part["generalized"], new_plant.get_applied_generalized_force_input_port())
    picks = {}
    for name, rows, port in (("__plant_state__", plant_x_used,
                              new_plant.get_state_output_port() if plant else None),
                             ("__plant_vdot__", plant_vdot_used,
                              new_plant.get_generalized_acceleration_output_port()
                              if plant else None)):
        if rows:
            sel = np.zeros((len(rows), port.size()))
            sel[np.arange(len(rows)), rows] = 1.0
            g = b.AddSystem(MatrixGain(sel))
            b.Connect(port, g.get_input_port(0))
            picks[name] = g.get_output_port(0)
    exported = set()

    def feed(system, names):
        if not names:
            return
        mux = b.AddSystem(Multiplexer([len(v) for _, v in names]))
        b.Connect(mux.get_output_port(0), system.get_input_port(0))
        for k, (n, _) in enumerate(names):
            source = {"__kinematics__": kin.get_output_port(0) if kin else None,
                      "__state__": state_port, **picks}.get(n, n)
            _connect(b, exported, source, mux.get_input_port(k))

    feed(eq_sys, eq_pieces)
    if ch_sys is not None:
        feed(ch_sys, ch_pieces)
    for n in exported_in:  # inputs nothing reads stay ports of the compiled Diagram
        if n not in exported:
            sink = b.AddSystem(Multiplexer([len(inputs[n])]))
            b.ExportInput(sink.get_input_port(0), n)
            exported.add(n)
    if wrenches:
        info = []
        for body in wrench_bodies:
            for axis in range(3):  # force along, then moment about, each body axis
                info.append(PropellerInfo(BodyIndex(body), _axis_frame(axis), 1.0, 0.0))
            for axis in range(3):
                info.append(PropellerInfo(BodyIndex(body), _axis_frame(axis), 0.0, 1.0))
        prop = b.AddNamedSystem("applied_wrenches", Propeller(info))
        r_bodies = sorted(wrench_bodies)
        r_vars = [v for i in r_bodies for v in body_vars[i][:9]]
        wsys = b.AddNamedSystem("wrenches", svs(
            time=t, input=np.array(r_vars + flat_vars, dtype=object), output=wrenches))
        wmux = b.AddSystem(Multiplexer([9 * len(r_bodies), n_flat]))
        b.Connect(wmux.get_output_port(0), wsys.get_input_port(0))
        b.Connect(flat_port, wmux.get_input_port(1))
        rsel = np.zeros((9 * len(r_bodies), len(kin_index)))
        for a, i in enumerate(r_bodies):
            for k in range(9):
                rsel[9 * a + k, kin_index.index((i, k))] = 1.0
        rgain = b.AddSystem(MatrixGain(rsel))
        b.Connect(kin.get_output_port(0), rgain.get_input_port(0))
        b.Connect(rgain.get_output_port(0), wmux.get_input_port(0))
        b.Connect(wsys.get_output_port(0), prop.get_command_input_port())
        b.Connect(new_plant.get_body_poses_output_port(), prop.get_body_poses_input_port())
        b.Connect(prop.get_spatial_forces_output_port(),
                  new_plant.get_applied_spatial_force_input_port())
    if ch_sys is not None:
        dmc = b.AddSystem(Demultiplexer([len(y) for y in outs]))
        b.Connect(ch_sys.get_output_port(0), dmc.get_input_port(0))
        for k, n in enumerate(out_names):
            b.ExportOutput(dmc.get_output_port(k), n)
    log_ports = {}
    for x_sys in loggers:
        log_ports[id(x_sys)] = _add_compiled_instrument(b, x_sys, conns, plant, psym,
                                                        new_plant, kin_ports, t)
    for i in range(diagram.num_output_ports()):
        src, j = diagram.get_output_port_locator(OutputPortIndex(i))
        if id(src) in log_ports:
            b.ExportOutput(log_ports[id(src)][src.get_output_port(j).get_name()],
                           diagram.get_output_port(i).get_name())
        elif plant is not None and src is plant:
            b.ExportOutput(new_plant.get_output_port(j), diagram.get_output_port(i).get_name())
    out = b.Build()
    out.set_name(diagram.get_name())
    return out


def _add_compiled_instrument(b, system, conns, plant, psym, new_plant, kin_ports, t):
    """A system that reads only the plant's kinematics (accelerations included), compiled:
    its outputs as expressions of [q, v, vdot] (the plant's state and generalized
    acceleration outputs), one stateless ``SymbolicVectorSystem``. Returns its output
    ports by name."""
    pctx = psym.CreateDefaultContext()  # its own context of the symbolic plant
    nq, nv = psym.num_positions(), psym.num_velocities()
    qv = np.concatenate([MakeVectorVariable(nq, "q"), MakeVectorVariable(nv, "v")])
    vdot = MakeVectorVariable(nv, "vdot")
    psym.SetPositionsAndVelocities(pctx, [Expression(e) for e in qv])
    values = {
        "body_poses": lambda: list(psym.get_body_poses_output_port().Eval(pctx)),
        "body_spatial_velocities": lambda: list(
            psym.get_body_spatial_velocities_output_port().Eval(pctx)),
        "body_spatial_accelerations": lambda: list(psym.CalcSpatialAccelerationsFromVdot(
            pctx, [Expression(e) for e in vdot])),
    }
    sym = system.ToSymbolic()
    ctx = sym.CreateDefaultContext()
    ctx.SetTime(Expression(t))
    for (dst, i), (src, j) in conns.items():
        if dst is system:
            if src is not plant or kin_ports.get(int(j)) not in values:
                raise InputError(f"{system.get_name()}: an instrument must read the plant's "
                                 "kinematics only")
            sym.get_input_port(i).FixValue(ctx, AbstractValue.Make(values[kin_ports[int(j)]]()))
    names, ys = [], []
    for k in range(sym.num_output_ports()):
        port = sym.get_output_port(k)
        names.append(port.get_name())
        ys.append(np.array(port.Eval(ctx), dtype=object).reshape(-1))
    inst = b.AddNamedSystem(system.get_name(), svs(
        time=t, input=np.concatenate([qv, vdot]), output=[e for y in ys for e in y]))
    mux = b.AddSystem(Multiplexer([nq + nv, nv]))
    b.Connect(new_plant.get_state_output_port(), mux.get_input_port(0))
    b.Connect(new_plant.get_generalized_acceleration_output_port(), mux.get_input_port(1))
    b.Connect(mux.get_output_port(0), inst.get_input_port(0))
    dm = b.AddSystem(Demultiplexer([len(y) for y in ys]))
    b.Connect(inst.get_output_port(0), dm.get_input_port(0))
    return {n: dm.get_output_port(k) for k, n in enumerate(names)}


def _axis_frame(axis):
    """A propeller frame whose z axis is body axis ``axis`` (0 x, 1 y, 2 z)."""
    from pydrake.math import RigidTransform, RollPitchYaw

    rpy = [(0.0, np.pi / 2, 0.0), (-np.pi / 2, 0.0, 0.0), (0.0, 0.0, 0.0)][axis]
    return RigidTransform(RollPitchYaw(*rpy), np.zeros(3))


def _transpose_times(R, a):
    """R^T a for 3x3 / 3 object arrays of Expressions (written out: numpy's object
    matmul warns on Expressions)."""
    return [R[0, j] * a[0] + R[1, j] * a[1] + R[2, j] * a[2] for j in range(3)]


def _body_wrenches(forces, body_vars):
    """Each body's net wrench about its origin in body axes, from spatial forces.

    ``forces``: (body index, [p_BoBq_B (3), torque_W (3), force_W (3)]) each.

    Returns (body indices, flat list [f_B (3), m_B (3)] per body): the commands of six unit
    propellers per body. R and p of a body come from its kinematics variables.
    """
    order, acc = [], {}
    for i, comps in forces:
        R = np.array([_expr(e) for e in body_vars[i][:9]], dtype=object).reshape(3, 3)
        r_W = _transpose_times(R.T, comps[:3])
        f_W = np.array(comps[6:9], dtype=object)
        m_W = np.array(comps[3:6], dtype=object)
        m_W = m_W + np.array([r_W[1] * f_W[2] - r_W[2] * f_W[1],
                              r_W[2] * f_W[0] - r_W[0] * f_W[2],
                              r_W[0] * f_W[1] - r_W[1] * f_W[0]], dtype=object)
        if i not in acc:
            order.append(i)
            acc[i] = (f_W, m_W)
        else:
            acc[i] = (acc[i][0] + f_W, acc[i][1] + m_W)
    flat = []
    for i in order:
        R = np.array([_expr(e) for e in body_vars[i][:9]], dtype=object).reshape(3, 3)
        f_W, m_W = acc[i]
        flat += _transpose_times(R, f_W) + _transpose_times(R, m_W)
    return order, flat
