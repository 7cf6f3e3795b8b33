"""Excitation of the vehicle's linear model: the blocked hub force of a tire nonuniformity.

A nonuniformity acts on the linear model as its blocked hub force (the hub held; for a
wheel weight m at R_H exactly the rotating force ``m R_H Omega^2``) injected at
``hub_force_input_{side}``, the input that adds to the tire's hub force, so the tire's own
dynamic stiffness against hub motion stays in the model.
"""

import math

import numpy as np

from nibble_drake.analysis.linear.vehicle.model import _side_name
from nibble_drake.systems.tire import RingModel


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
