"""The friction state re-solved with each effect (issue 17; the forward model's default for
Iwan vehicles): the contacts' describing-function amplitudes re-balanced on the effected
linear core, warm-started from the run's last balance."""

import dataclasses as dc

import numpy as np

__all__ = ["refit_core"]


def refit_core(core, u, freq_hz, *, initial=None, warm=None):
    """The stuck ``core`` (as the effects and nuisance left it) with its contacts re-solved
    by harmonic balance (``solve_friction_amplitudes``) for the input phasor ``u`` (N) at
    ``freq_hz``. Start: ``warm``'s last balance for this run (a dict the caller keeps; a
    fit's trials differ little), else ``initial`` (the nominal's amplitudes). Axle cores."""
    from nibble_drake.analysis.linear.vehicle import solve_friction_amplitudes

    vlm = dc.replace(core.vlm, base=dc.replace(core.vlm.base, A=core.A, B=core.B,
                                               C=core.C, D=core.D))
    u = np.asarray(u, dtype=complex)
    warm = {} if warm is None else warm
    key = (core.condition, round(float(core.speed), 6), core.rig, round(float(freq_hz), 6),
           np.round(u, 9).tobytes())
    try:
        model, info = solve_friction_amplitudes(vlm, u, float(freq_hz),
                                                initial=warm.get(key, initial))
    except (np.linalg.LinAlgError, ValueError):
        return core
    if info.get("converged", True):
        if len(warm) > 20000:
            warm.clear()
        warm[key] = dict(model.amplitudes)
    return core.from_vlm(*model.matrices(float(freq_hz)))
