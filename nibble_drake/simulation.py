"""Running Drake simulations safely: integrator config, guards, bounded time.

Every time-domain run in the toolkit goes through :func:`advance` so that an
integrator failure, a divergence (non-finite or exploding state) or a run that
takes too long ends with a :class:`~nibble_drake.errors.SimulationError` that
says what happened, at which simulated time, instead of a Drake traceback or a
hang.
"""

import time

import numpy as np
from pydrake.systems.analysis import (
    ApplySimulatorConfig,
    Simulator,
    SimulatorConfig,
)
from pydrake.systems.framework import EventStatus

from nibble_drake.errors import SimulationError

DEFAULT_SCHEME = "radau3"
"""Stiff, L-stable, error-controlled: the default for bushings and friction."""


def simulator_config(*, accuracy=1e-6, scheme=DEFAULT_SCHEME, max_step_size=1e-2):
    """A SimulatorConfig with error control on.

    Args:
        accuracy: Drake's accuracy (roughly 10^-digits of relative accuracy).
        scheme: a name from ``GetIntegrationSchemes()``.
        max_step_size: s.
    """
    return SimulatorConfig(integration_scheme=scheme, accuracy=accuracy,
                           max_step_size=max_step_size, use_error_control=True)


def make_simulator(system, context=None, *, config=None):
    """A Simulator for ``system`` (optionally on a given context) with ``config``."""
    sim = Simulator(system, context) if context is not None else Simulator(system)
    ApplySimulatorConfig(config or simulator_config(), sim)
    return sim


def advance(simulator, t_final, *, max_wall_s=600.0, max_abs_state=1e6, label="simulation"):
    """AdvanceTo ``t_final`` with divergence and wall-time guards.

    Args:
        simulator: a Drake Simulator (initialised or not).
        t_final: s.
        max_wall_s: wall-clock budget, s; exceeded -> SimulationError.
        max_abs_state: any |state| above this is treated as divergence.
        label: what is being simulated, for messages.

    Raises:
        SimulationError: naming the failure and the simulated time.
    """
    start = time.perf_counter()

    def monitor(context):
        x = context.get_continuous_state_vector().CopyToVector()
        # One reduction per step: a NaN makes the maximum NaN, so "not <=" catches it too.
        peak = np.max(np.abs(x)) if x.size else 0.0
        if not peak <= max_abs_state:
            if not np.isfinite(peak):
                return EventStatus.Failed(None, "non-finite state")
            return EventStatus.Failed(None, f"state exceeded {max_abs_state:g} (divergence)")
        if time.perf_counter() - start > max_wall_s:
            return EventStatus.Failed(None, f"wall-time budget {max_wall_s:g} s exceeded")
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    try:
        simulator.AdvanceTo(t_final)
    except RuntimeError as e:
        t = simulator.get_context().get_time()
        first = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise SimulationError(f"{label} stopped at t = {t:.4f} s: {first}") from None
    finally:
        simulator.clear_monitor()
    return simulator
