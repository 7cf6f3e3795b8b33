"""The nominal vehicle's own parameter tolerance: a named set and its core transform
(issue 17); the diagnosis's nuisance fit of it is :mod:`~nibble_drake.analysis.gap.fit.nuisance`.

A built vehicle is not the nominal: its parameters scatter within a build tolerance. A gap
that a vehicle within that tolerance can produce is not significant and is not an effect.
:data:`TOLERANCES` names the parameters and their relative standard deviations (1 sigma);
:func:`tolerance_hook` applies relative deviations of them to a linearised
:class:`~nibble_drake.analysis.gap.model.forward.LinearCore` (exact for the linear steering rows,
a gain on the hub-force columns for the tire), the same transform the synthesis draws its
nuisance scatter with (synth.py), so the two cannot disagree about what "within tolerance"
means.

The diagnosis (diagnose.py) fits the deviations ``z`` (in sigma units) as nuisance
alongside every effect, linearised: the residuals' sensitivities ``G`` to ``z`` are taken
once on the nominal by central differences at +-1 sigma (:func:`sensitivities`), and for
any residual vector ``r`` the nuisance is ``argmin |r + G z|^2 + PRIOR_WEIGHT^2 |z|^2``
subject to ``|z_k| <= TOLERANCE_BOX`` (:func:`fit_nuisance`; a Gaussian prior at the
tolerance and a hard box at 3 sigma, so the nuisance cannot absorb an effect of visible
size). The residual left, ``r + G z``, is what significance and effect selection test.
"""

import dataclasses as dc

import numpy as np

from nibble_drake.analysis.gap.model.effects import add_force
from nibble_drake.analysis.gap.model.forward import HUB

__all__ = ["TOLERANCES", "TOLERANCE_BOX", "Tolerance", "scatter_hook", "tolerance_hook"]


@dc.dataclass(frozen=True)
class Tolerance:
    """One toleranced parameter: ``sigma`` is its relative standard deviation (1 sigma of the
    build scatter, dimensionless) and ``what`` the vehicle-file parameter(s) it moves."""

    sigma: float
    what: str


TOLERANCES = {
    "rack_mass": Tolerance(0.03, "steering.rack_mass (the rack row's inertia)"),
    "sw_inertia": Tolerance(0.03, "steering.sw_inertia (the steering-wheel row's inertia)"),
    "torsion_bar_stiffness": Tolerance(0.03, "steering.torsion_bar_stiffness"),
    "hydraulic_damping": Tolerance(0.03, "steering.hydraulic_damping"),
    "tire_force_transmission": Tolerance(0.03, "the tire's hub-force transmission (a gain on "
                                               "both hubs' force inputs)"),
}
"""The nominal vehicle's build tolerance (relative, 1 sigma): the parameters the synthesis
scatters and the diagnosis accepts as nuisance. Order matters for the synthesis's draws."""

TOLERANCE_BOX = 3.0
"""Largest nuisance deviation (in sigma) a vehicle "within tolerance" may have."""


def tolerance_hook(deviations):
    """A core -> core function applying relative parameter deviations
    ``{name in TOLERANCES: relative deviation}`` (missing names: 0) to a linearised core."""
    e = {k: float(deviations.get(k, 0.0)) for k in TOLERANCES}

    def hook(core):
        core = core.copy()
        p = core.vehicle.steering
        n = core.A.shape[0]
        x, th = core.state("steering.x0"), core.state("steering.x2")
        vx, w = core.state("steering.x3"), core.state("steering.x5")
        rp = p.pinion_radius
        dk = e["torsion_bar_stiffness"] * p.torsion_bar_stiffness
        g_sw = np.zeros(n)
        g_sw[th] -= dk
        g_sw[x] += dk / rp
        add_force(core, "sw", g_sw)
        g_r = np.zeros(n)
        g_r[th] += dk / rp
        g_r[x] -= dk / rp**2
        g_r[vx] -= e["hydraulic_damping"] * p.hydraulic_damping
        add_force(core, "rack", g_r)
        for key, row, out in (("rack_mass", vx, "rack_acceleration"),
                              ("sw_inertia", w, "sw_angular_acceleration")):
            s = 1.0 / (1.0 + e[key])
            o = core.output(out)
            core.A[row] *= s
            core.B[row] *= s
            core.C[o] *= s
            core.D[o] *= s
        hub = [*HUB["left"], *HUB["right"]]
        g = 1.0 + e["tire_force_transmission"]
        core.B[:, hub] *= g
        core.D[:, hub] *= g
        return core

    return hook


def scatter_hook(rng, scale):
    """A core -> core function applying parameter scatter to the linearised model: relative
    deviations of the named build tolerance (tolerance.TOLERANCES), each drawn from
    N(0, ``scale`` x its sigma / 0.03) (``scale`` 0.03 = the tolerance itself)."""
    e = {k: rng.normal(0.0, scale * t.sigma / 0.03) for k, t in TOLERANCES.items()}
    return tolerance_hook(e), e


