"""Harmonics of a periodic signal.

:func:`orbit_harmonic` samples a named output over one period of a converged orbit
(:func:`~nibble_drake.analysis.periodic.shooting.periodic_steady_state`) with the same
integrator and takes its Fourier coefficient; :func:`harmonic_fit` fits one to samples.
"""

import dataclasses as dc

import numpy as np
from pydrake.systems.analysis import (
    ApplySimulatorConfig,
    Simulator,
)

from nibble_drake.analysis.linear.ports import eval_selected_output, select_port
from nibble_drake.analysis.periodic.shooting import default_simulator_config


# --------------------------------------------------------------------------- harmonics
@dc.dataclass
class Harmonic:
    """One harmonic of a periodic signal: ``y(t) ~ mean + amplitude cos(k w (t - t0) + phase)``.

    Attributes:
        amplitude: in the output's units.
        phase_deg: degrees, relative to ``t0``.
        mean: the average over the period.
        order: k.
        times, values: the samples used (over exactly one period).
    """

    amplitude: float
    phase_deg: float
    mean: float
    order: int
    times: np.ndarray
    values: np.ndarray

    def to_dict(self):
        return {"amplitude": self.amplitude, "phase_deg": self.phase_deg,
                "mean": self.mean, "order": self.order}


def orbit_harmonic(system, context, orbit, output, *, order=1, n_samples=128,
                   simulator_config=None):
    """First (or ``order``-th) harmonic of a named scalar output over a periodic orbit.

    The orbit is re-simulated for one period from ``orbit.x0`` at ``orbit.t0`` with the
    integrator settings the orbit was found with (unless ``simulator_config`` is given),
    sampling the output at ``n_samples`` equally spaced times.

    Args:
        system, context: as given to :func:`periodic_steady_state`.
        orbit: the :class:`PeriodicOrbit`.
        output: output name with component, e.g. ``"sw_accel"`` or ``"state[0]"``.
    """
    sel = select_port(system, output, kind="output")
    if len(sel.components) != 1:
        raise ValueError(f"output '{output}' has {len(sel.components)} components; "
                         "select one with [i]")
    ctx = context.Clone()
    ctx.SetTime(orbit.t0)
    ctx.SetContinuousState(orbit.x0)
    sim = Simulator(system, ctx)
    config = simulator_config or orbit.simulator_config or default_simulator_config(
        orbit.period)
    ApplySimulatorConfig(config, sim)
    sim.Initialize()
    times = orbit.t0 + orbit.period * np.arange(n_samples) / n_samples
    values = np.empty(n_samples)
    for k, t in enumerate(times):
        sim.AdvanceTo(t)
        values[k] = float(eval_selected_output(system, ctx, sel)[0])
    return _fourier(times, values, orbit.t0, order)


def _fourier(times, values, t0, order):
    n = values.size
    theta = 2.0 * np.pi * order * np.arange(n) / n
    c = 2.0 / n * np.sum(values * np.exp(-1j * theta))
    return Harmonic(amplitude=float(abs(c)), phase_deg=float(np.degrees(np.angle(c))),
                    mean=float(values.mean()), order=int(order), times=times,
                    values=values)


def harmonic_fit(times, values, *, frequency_hz, order=1):
    """Least-squares fit of ``mean + a cos(k w t) + b sin(k w t)`` to samples.

    Use it on an integer number of periods of a settled tail. Returns
    ``(amplitude, phase_deg, mean)`` with ``y ~ mean + amplitude cos(k w t + phase)``.
    """
    t = np.asarray(times, dtype=float)
    y = np.asarray(values, dtype=float)
    w = 2.0 * np.pi * frequency_hz * order
    basis = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    mean, a, b = np.linalg.lstsq(basis, y, rcond=None)[0]
    c = complex(a, -b)
    return float(abs(c)), float(np.degrees(np.angle(c))), float(mean)
