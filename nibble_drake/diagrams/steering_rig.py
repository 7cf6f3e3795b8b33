"""The steering modal test of Appendix D: a sinusoidal shaker on the outer tie-rod end.

The outer tie-rod ball joint is off the knuckle and clamped to an electromechanical
shaker; the far tie rod is free (``other_side_stiffness`` is the vehicle's value, 0 for
the F-150). The shaker force reaches the rack unchanged through the (massless) tie rod,
so the rig drives the steering's ``tie_rod_force`` input with F(t) = F_a sin(2 pi f t).
Responses are the rack, housing, pinion and steering-wheel motions.

Steady-state amplitudes come from the time domain: each frequency is simulated from the
previous frequency's settled state (warm start), and the first harmonic of each response
is its Fourier projection over an integer number of periods of the settled tail, computed
by integrator states inside the diagram (exact to the integrator's accuracy, no sampling).
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.systems.analysis import (
    ApplySimulatorConfig,
    Simulator,
    SimulatorConfig,
)
from pydrake.systems.framework import BasicVector_, DiagramBuilder, LeafSystem_
from pydrake.systems.primitives import Multiplexer
from pydrake.systems.scalar_conversion import TemplateSystem

from nibble_drake.errors import SimulationError
from nibble_drake.systems.compiled import check_leaf, compile_leaves, set_leaf_state
from nibble_drake.systems.friction import add_steering_friction
from nibble_drake.systems.steering import Steering, steering_matrices

# Channels the rig analyses (first harmonic), in this order.
CHANNELS = ("sw_angular_acceleration", "sw_angle", "rack_displacement", "housing_displacement",
            "pinion_angular_acceleration", "rack_acceleration", "shaker_force")


@TemplateSystem.define("Shaker_")
def Shaker_(T):
    """Sinusoidal force F_a sin(2 pi f t) (N); F_a (N) and f (Hz) are numeric parameters.

    Output ``force`` (N). Parameters live in the context, so a frequency sweep changes
    them without rebuilding the diagram.
    """

    class Impl(LeafSystem_[T]):
        def _construct(self, amplitude_n=1.0, frequency_hz=14.0, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._init = (float(amplitude_n), float(frequency_hz))
            self._param = self.DeclareNumericParameter(BasicVector_[T](list(self._init)))
            self.DeclareVectorOutputPort("force", 1, self._calc,
                                         prerequisites_of_calc={self.time_ticket(),
                                                                self.all_parameters_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._init, converter=converter)

        def _calc(self, context, output):
            amp, freq = context.get_numeric_parameter(self._param).CopyToVector()
            output.SetAtIndex(0, amp * np.sin(2 * math.pi * freq * context.get_time()))

        def set_excitation(self, context, *, amplitude_n, frequency_hz):
            """Set the force amplitude (N) and frequency (Hz) in this system's context."""
            context.get_mutable_numeric_parameter(self._param).SetFromVector(
                [amplitude_n, frequency_hz])

    return Impl


Shaker = Shaker_[None]


@TemplateSystem.define("HarmonicProjector_")
def HarmonicProjector_(T):
    """Running Fourier integrals of n signals at frequency f (Hz, numeric parameter).

    States [S_1..S_n, C_1..C_n] with dS_i/dt = u_i sin(2 pi f t), dC_i/dt = u_i cos(2 pi f t).
    Over a window of whole periods T_w, the first harmonic u_i ~ a sin + b cos has
    a = 2 dS/T_w, b = 2 dC/T_w. Input ``signals`` (n), no outputs needed.
    """

    class Impl(LeafSystem_[T]):
        def _construct(self, n=1, frequency_hz=14.0, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._n = int(n)
            self._f0 = float(frequency_hz)
            self._param = self.DeclareNumericParameter(BasicVector_[T]([self._f0]))
            self.DeclareContinuousState(2 * self._n)
            self._u = self.DeclareVectorInputPort("signals", self._n)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._n, other._f0, converter=converter)

        def DoCalcTimeDerivatives(self, context, derivatives):
            f = context.get_numeric_parameter(self._param).GetAtIndex(0)
            ph = 2 * math.pi * f * context.get_time()
            u = self._u.Eval(context)
            derivatives.get_mutable_vector().SetFromVector(
                np.concatenate([u * np.sin(ph), u * np.cos(ph)]))

        def set_frequency(self, context, frequency_hz):
            context.get_mutable_numeric_parameter(self._param).SetAtIndex(0, frequency_hz)

    return Impl


HarmonicProjector = HarmonicProjector_[None]


@dc.dataclass
class SteeringRig:
    """A built rig: the diagram and the systems a caller talks to."""

    diagram: object
    steering: object
    shaker: object
    projector: object
    friction: dict
    model: str


def build_steering_rig(vehicle, *, friction_model=None, force_amplitude_n=66.723,
                       frequency_hz=14.0, with_projector=True, export_force_input=False,
                       leaf="python"):
    """Build the modal-test diagram.

    Args:
        vehicle: a :class:`~nibble_drake.params.Vehicle`.
        friction_model: "iwan", "thesis", "linear" (None: ``vehicle.friction.model``).
        force_amplitude_n: shaker force amplitude (N); the thesis friction reads it as F_TR.
        frequency_hz: initial shaker frequency (Hz).
        with_projector: add the first-harmonic integrators of :data:`CHANNELS`.
        export_force_input: no shaker; export the steering's ``tie_rod_force`` as the
            diagram input ``shaker_force`` (N), for linearisation.
        leaf: "python" or "compiled" (the steering and its friction elements evaluated in
            C++, :func:`~nibble_drake.systems.compiled.compile_leaves`; the shaker and the
            projector stay Python, their parameters are set per frequency).
    """
    check_leaf(leaf)
    model = vehicle.friction.model if friction_model is None else friction_model
    b = DiagramBuilder()
    steering = b.AddNamedSystem("steering", Steering(params=vehicle.steering))
    shaker = None
    if export_force_input:
        b.ExportInput(steering.GetInputPort("tie_rod_force"), "shaker_force")
        force_port = None
    else:
        shaker = b.AddNamedSystem("shaker", Shaker(amplitude_n=force_amplitude_n,
                                                   frequency_hz=frequency_hz))
        b.Connect(shaker.get_output_port(), steering.GetInputPort("tie_rod_force"))
        force_port = shaker.get_output_port()
    friction = add_steering_friction(b, steering, vehicle, model=model,
                                     force_amplitude_n=force_amplitude_n,
                                     tie_rod_force_port=force_port)
    projector = None
    if with_projector and shaker is not None:
        mux = b.AddNamedSystem("rig_channels", Multiplexer([1] * len(CHANNELS)))
        rp = vehicle.steering.pinion_radius
        sources = [
            steering.GetOutputPort("sw_angular_acceleration"),
            _select(b, steering.GetOutputPort("steering_wheel_state"), 0, "sw_angle"),
            _select(b, steering.GetOutputPort("rack_state"), 0, "rack_displacement"),
            _select(b, steering.GetOutputPort("housing_state"), 0, "housing_displacement"),
            _gain(b, steering.GetOutputPort("rack_acceleration"), 1.0 / rp,
                  "pinion_angular_acceleration_gain"),
            steering.GetOutputPort("rack_acceleration"),
            shaker.get_output_port(),
        ]
        for i, port in enumerate(sources):
            b.Connect(port, mux.get_input_port(i))
        projector = b.AddNamedSystem("projector", HarmonicProjector(n=len(CHANNELS),
                                                                    frequency_hz=frequency_hz))
        b.Connect(mux.get_output_port(), projector.get_input_port())
    steering_out = ("sw_angular_acceleration", "steering_wheel_state", "rack_state",
                    "housing_state", "pinion_state", "rack_acceleration",
                    "rack_housing_acceleration", "mesh_force", "energy", "power")
    for name in steering_out:
        b.ExportOutput(steering.GetOutputPort(name), name)
    diagram = b.Build()
    diagram.set_name("steering_rig")
    if leaf == "compiled":
        names = ["steering"] + [f.get_name() for f in friction.values() if f is not None]
        diagram, new = compile_leaves(diagram, names)
        steering = new["steering"]
        friction = {k: (new[f.get_name()] if f is not None else None)
                    for k, f in friction.items()}
        shaker = new["shaker"] if shaker is not None else None
        projector = new["projector"] if projector is not None else None
    return SteeringRig(diagram, steering, shaker, projector, friction, model)


def _select(builder, port, index, name):
    from pydrake.systems.primitives import MatrixGain

    row = np.zeros((1, port.size()))
    row[0, index] = 1.0
    g = builder.AddNamedSystem(name, MatrixGain(row))
    builder.Connect(port, g.get_input_port())
    return g.get_output_port()


def _gain(builder, port, k, name):
    from pydrake.systems.primitives import Gain

    g = builder.AddNamedSystem(name, Gain(k, 1))
    builder.Connect(port, g.get_input_port())
    return g.get_output_port()


# ------------------------------------------------------------ linearisation
def linearize_rig(vehicle, *, friction_model="linear", force_amplitude_n=66.723):
    """Small-amplitude linearisation of the rig about rest, friction stuck.

    Every friction element linearises to its stuck spring at zero deflection (the smoothed
    slider's rate is dz/dt = v there), so "iwan" and "linear" give the same model; "thesis"
    gives its eq. 5.7 stiffness at ``force_amplitude_n`` (N).

    Returns:
        (A, B, C, D, output_names): input the shaker force (N); outputs the exported
        steering outputs flattened in :func:`build_steering_rig` order.
    """
    from pydrake.systems.primitives import Linearize

    rig = build_steering_rig(vehicle, friction_model=friction_model, export_force_input=True,
                             with_projector=False, force_amplitude_n=force_amplitude_n)
    ctx = rig.diagram.CreateDefaultContext()
    rig.diagram.get_input_port(0).FixValue(ctx, [0.0])
    lin = Linearize(rig.diagram, ctx, equilibrium_check_tolerance=1e-6)
    names = []
    for i in range(rig.diagram.num_output_ports()):
        port = rig.diagram.get_output_port(i)
        names += [port.get_name()] * port.size()
    return lin.A(), lin.B(), lin.C(), lin.D(), names


def linear_frf(vehicle, frequencies_hz, *, output="sw_angular_acceleration",
               friction_model="linear", force_amplitude_n=66.723, linearization=None):
    """Complex FRF of one rig output per unit shaker force (rad/s^2 per N etc.)."""
    A, B, C, D, names = linearization or linearize_rig(
        vehicle, friction_model=friction_model, force_amplitude_n=force_amplitude_n)
    row = names.index(output)
    n = A.shape[0]
    out = []
    for f in np.atleast_1d(frequencies_hz):
        s = 2j * math.pi * f
        out.append(C[row] @ np.linalg.solve(s * np.eye(n) - A, B[:, 0]) + D[row, 0])
    return np.array(out)


def linear_resonance_hz(vehicle, *, output="sw_angular_acceleration", lo=5.0, hi=30.0,
                        friction_model="linear", force_amplitude_n=66.723):
    """Peak frequency (Hz) of |FRF| of ``output`` of the linearised (stuck) rig."""
    from scipy.optimize import minimize_scalar

    lin = linearize_rig(vehicle, friction_model=friction_model,
                        force_amplitude_n=force_amplitude_n)
    f = np.arange(lo, hi, 0.05)
    mag = np.abs(linear_frf(vehicle, f, output=output, linearization=lin))
    i = int(np.argmax(mag))
    res = minimize_scalar(lambda x: -abs(linear_frf(vehicle, [x], output=output,
                                                    linearization=lin)[0]),
                          bounds=(f[max(i - 1, 0)], f[min(i + 1, f.size - 1)]),
                          method="bounded", options={"xatol": 1e-4})
    return float(res.x)


# --------------------------------------------------------------- simulation
@dc.dataclass
class SweepSettings:
    """How each frequency is settled and measured."""

    settle_periods: int = 6  # periods simulated before the first measurement
    block_periods: int = 5  # periods per measurement block
    max_blocks: int = 8  # give up settling after this many blocks
    tolerance: float = 3e-3  # relative change of the SW amplitude between blocks
    accuracy: float = 1e-4  # integrator accuracy (relative)
    # runge_kutta3 is ~5x faster than radau3 here (measured: 2.7 s vs 14 s for the same
    # 32 periods, amplitudes within 0.6%); the friction states are not stiff enough at
    # these amplitudes to need the implicit scheme. radau3 stays selectable.
    integrator: str = "runge_kutta3"
    first_settle_periods: int = 25  # from rest, the first frequency settles longer
    # compiled: the steering and friction evaluated in C++ (traced from the Python
    # systems, same results); python: the readable reference systems.
    leaf: str = "compiled"


class RigSimulator:
    """A simulator of a built rig that measures steady first harmonics per frequency."""

    def __init__(self, rig: SteeringRig, settings: SweepSettings = None, *, vehicle=None,
                 force_amplitude_n=None):
        """Args:
            rig: a rig from :func:`build_steering_rig` (with its shaker and projector).
            settings: settling and integrator settings.
            vehicle, force_amplitude_n: given, every frequency of a linear rig ("linear",
                or "thesis" without its breakaway) starts on its exact linear steady state
                (from the linearisation), and a nonlinear one starts its first frequency
                there; otherwise each frequency starts from the previous settled state.
        """
        self.rig = rig
        self.settings = settings or SweepSettings()
        self._lin = None
        if vehicle is not None:
            self._lin = _LinearStart(vehicle, rig.model, force_amplitude_n)
            th = vehicle.friction.thesis
            self._linear_model = rig.model == "linear" or (
                rig.model == "thesis" and not th.apply_rack_pinion_breakaway)
        self.simulator = Simulator(rig.diagram)
        cfg = SimulatorConfig(integration_scheme=self.settings.integrator,
                              accuracy=self.settings.accuracy,
                              max_step_size=0.01, use_error_control=True)
        ApplySimulatorConfig(cfg, self.simulator)
        self.context = self.simulator.get_mutable_context()
        self._started = False

    def _sub(self, system):
        return system.GetMyMutableContextFromRoot(self.context)

    def _projector_states(self):
        return self._sub(self.rig.projector).get_continuous_state_vector().CopyToVector()

    def measure(self, frequency_hz, amplitude_n):
        """Settle at one frequency and return the first harmonics of :data:`CHANNELS`.

        Returns:
            dict: "amplitude" (array per channel), "phase_rad" (per channel, of
            a sin + b cos written as amp sin(wt + phase)), "periods" simulated, "settled".
        """
        s = self.settings
        shaker_ctx = self._sub(self.rig.shaker)
        self.rig.shaker.set_excitation(shaker_ctx, amplitude_n=amplitude_n,
                                       frequency_hz=frequency_hz)
        self.rig.projector.set_frequency(self._sub(self.rig.projector), frequency_hz)
        period = 1.0 / frequency_hz
        # Restart time at 0 (the force is 0 there, as at the end of the previous block).
        self.context.SetTime(0.0)
        settle = s.settle_periods if self._started else s.first_settle_periods
        block = s.block_periods
        if self._lin is not None and (self._linear_model or not self._started):
            self._lin.set_state(self.rig, self.context, frequency_hz, amplitude_n)
            if self._linear_model:  # on its steady state already: short check blocks
                settle, block = 1, max(2, s.block_periods // 2)
        self._started = True
        n = len(CHANNELS)
        z = self._sub(self.rig.projector).get_mutable_continuous_state_vector()
        z.SetFromVector(np.zeros(z.size()))
        self.simulator.Initialize()
        t = settle * period
        self._advance(t)
        prev = None
        total = settle
        for _ in range(s.max_blocks):
            z0 = self._projector_states()
            t += block * period
            self._advance(t)
            total += block
            z1 = self._projector_states()
            tw = block * period
            a = 2.0 * (z1[:n] - z0[:n]) / tw
            b = 2.0 * (z1[n:] - z0[n:]) / tw
            amp = np.hypot(a, b)
            if prev is not None and abs(amp[0] - prev[0]) <= s.tolerance * max(amp[0], 1e-12):
                return {"amplitude": amp, "phase_rad": np.arctan2(b, a), "periods": total,
                        "settled": True}
            prev = amp
        return {"amplitude": amp, "phase_rad": np.arctan2(b, a), "periods": total,
                "settled": False}

    def _advance(self, t):
        try:
            self.simulator.AdvanceTo(t)
        except RuntimeError as e:
            raise SimulationError(f"steering rig: {str(e).splitlines()[0]}") from None


class _LinearStart:
    """Exact steady state of the linearised rig under F sin(2 pi f t), at t = 0."""

    def __init__(self, vehicle, model, force_amplitude_n):
        from pydrake.systems.primitives import Linearize

        self.rig = build_steering_rig(vehicle, friction_model=model, export_force_input=True,
                                      with_projector=False, force_amplitude_n=force_amplitude_n)
        self.ctx = self.rig.diagram.CreateDefaultContext()
        self.rig.diagram.get_input_port(0).FixValue(self.ctx, [0.0])
        lin = Linearize(self.rig.diagram, self.ctx, equilibrium_check_tolerance=1e-6)
        self.A, self.B = lin.A(), lin.B()[:, 0]

    def _systems(self, rig):
        return [rig.steering] + [rig.friction[k] for k in ("rack_housing", "rack_pinion")
                                 if rig.friction[k] is not None]

    def set_state(self, rig, context, frequency_hz, amplitude_n):
        w = 2 * math.pi * frequency_hz
        X = np.linalg.solve(1j * w * np.eye(self.A.shape[0]) - self.A, self.B) * amplitude_n
        self.ctx.SetContinuousState(X.imag)  # F sin(wt) = Im(F e^{iwt}), at t = 0
        for mine, theirs in zip(self._systems(self.rig), self._systems(rig), strict=True):
            x = mine.GetMyContextFromRoot(self.ctx).get_continuous_state_vector().CopyToVector()
            set_leaf_state(theirs, context, x)


def sweep(vehicle, frequencies_hz, *, force_amplitude_n, friction_model=None,
          settings: SweepSettings = None, progress=None):
    """Time-domain steady-state sweep (in the order given, warm-started); ``progress()``
    (optional) is called after each frequency.

    Returns:
        dict of arrays: "frequencies_hz", "sw_accel_amplitude" (rad/s^2), "sw_accel_phase"
        (rad, relative to the force), "sw_angle_phase" (rad), plus per-channel amplitudes
        (SI) under "amplitudes" and the settled flags.
    """
    settings = settings or SweepSettings()
    rig = build_steering_rig(vehicle, friction_model=friction_model,
                             force_amplitude_n=force_amplitude_n,
                             frequency_hz=float(np.atleast_1d(frequencies_hz)[0]),
                             leaf=settings.leaf)
    sim = RigSimulator(rig, settings, vehicle=vehicle, force_amplitude_n=force_amplitude_n)
    return _run(sim, frequencies_hz, force_amplitude_n, progress)


def _run(sim, frequencies_hz, force_amplitude_n, progress=None):
    freqs = np.asarray(frequencies_hz, dtype=float)
    amps = np.zeros((freqs.size, len(CHANNELS)))
    phases = np.zeros_like(amps)
    settled = []
    for i, f in enumerate(freqs):
        r = sim.measure(f, force_amplitude_n)
        amps[i] = r["amplitude"]
        phases[i] = r["phase_rad"]
        settled.append(r["settled"])
        if progress is not None:
            progress()
    force_phase = phases[:, CHANNELS.index("shaker_force")]
    rel = np.angle(np.exp(1j * (phases - force_phase[:, None])))
    return {
        "frequencies_hz": freqs,
        "sw_accel_amplitude": amps[:, 0],
        "sw_accel_phase": rel[:, 0],
        "sw_angle_phase": rel[:, 1],
        "amplitudes": {name: amps[:, j] for j, name in enumerate(CHANNELS)},
        "settled": np.array(settled),
    }


def peak_of(frequencies_hz, amplitude):
    """Peak of a sampled amplitude curve: (frequency Hz, amplitude), parabolic in the 3 points.

    At a grid end the end point is returned.
    """
    f = np.asarray(frequencies_hz, dtype=float)
    a = np.asarray(amplitude, dtype=float)
    i = int(np.argmax(a))
    if 0 < i < a.size - 1:
        y0, y1, y2 = a[i - 1:i + 2]
        x0, x1, x2 = f[i - 1:i + 2]
        den = (x0 - x1) * (x0 - x2) * (x1 - x2)
        if den != 0:
            ca = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den
            cb = (x2**2 * (y0 - y1) + x1**2 * (y2 - y0) + x0**2 * (y1 - y2)) / den
            if ca < 0:
                xv = -cb / (2 * ca)
                if x0 <= xv <= x2:
                    cc = y1 - ca * x1**2 - cb * x1
                    return float(xv), float(ca * xv**2 + cb * xv + cc)
    return float(f[i]), float(a[i])


def phase_resonance_hz(frequencies_hz, sw_angle_phase):
    """Frequency (Hz) where the SW angle lags the force by 90 deg (interpolated), or None."""
    f = np.asarray(frequencies_hz, dtype=float)
    ph = np.unwrap(np.asarray(sw_angle_phase, dtype=float))
    # Wrap into (-2 pi, 0]: a lag.
    ph = ph - 2 * math.pi * np.ceil(ph.max() / (2 * math.pi)) if ph.size else ph
    d = ph + math.pi / 2
    for i in range(d.size - 1):
        if d[i] == 0:
            return float(f[i])
        if d[i] * d[i + 1] < 0:
            return float(f[i] - d[i] * (f[i + 1] - f[i]) / (d[i + 1] - d[i]))
    return None


__all__ = ["build_steering_rig", "linearize_rig", "linear_frf", "linear_resonance_hz",
           "sweep", "peak_of", "phase_resonance_hz", "SweepSettings", "RigSimulator",
           "CHANNELS", "steering_matrices"]


def _sweep_chunk(a):
    vehicle, freqs, force, model, settings, queue = a
    return sweep(vehicle, freqs, force_amplitude_n=force, friction_model=model,
                 settings=settings, progress=None if queue is None else lambda: queue.put(1))


def sweep_parallel(vehicle, frequencies_hz, *, force_amplitude_n, friction_model=None,
                   settings: SweepSettings = None, jobs=2, progress=None):
    """:func:`sweep` split into ``jobs`` contiguous frequency chunks run in processes.

    Each chunk warm-starts itself (its first frequency settles from rest for longer), so
    the result equals a single sweep to the settling tolerance. ``progress()`` (optional)
    is called in this process after each frequency of any chunk.
    """
    freqs = np.asarray(frequencies_hz, dtype=float)
    jobs = max(1, min(int(jobs), freqs.size // 8 or 1))
    if jobs == 1:
        return sweep(vehicle, freqs, force_amplitude_n=force_amplitude_n,
                     friction_model=friction_model, settings=settings, progress=progress)
    import multiprocessing
    import queue as queue_lib
    from concurrent.futures import ProcessPoolExecutor

    chunks = np.array_split(freqs, jobs)
    manager = multiprocessing.Manager() if progress is not None else None
    q = manager.Queue() if manager is not None else None
    args = [(vehicle, c, force_amplitude_n, friction_model, settings, q) for c in chunks]
    try:
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            futures = [ex.submit(_sweep_chunk, a) for a in args]
            while q is not None and not all(f.done() for f in futures):
                try:
                    q.get(timeout=0.5)
                    progress()
                except queue_lib.Empty:
                    pass
            parts = [f.result() for f in futures]
        while q is not None and not q.empty():
            q.get()
            progress()
    finally:
        if manager is not None:
            manager.shutdown()
    out = {k: np.concatenate([p[k] for p in parts])
           for k in ("frequencies_hz", "sw_accel_amplitude", "sw_accel_phase",
                     "sw_angle_phase", "settled")}
    out["amplitudes"] = {name: np.concatenate([p["amplitudes"][name] for p in parts])
                         for name in CHANNELS}
    return out
