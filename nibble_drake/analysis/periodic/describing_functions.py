"""Describing functions of scalar (possibly hysteretic) force laws.

:func:`describing_function` gives the equivalent stiffness and damping of a force law under
``x = A sin(theta)`` from numerical Fourier coefficients; :func:`jenkins_describing_function`
is the closed form for a Jenkins element (spring k in series with a slider of slip force f),
with Dahl and cubic-spring companions.
"""

import dataclasses as dc
import math

import numpy as np


# --------------------------------------------------------------------------- describing fns
@dc.dataclass
class DescribingFunction:
    """Equivalent linear element of a force law under ``x = A sin(theta)``.

    ``F(theta) ~ k_eq A sin(theta) + d cos(theta)`` (first harmonic).

    Attributes:
        amplitude: A (m or rad).
        stiffness: k_eq, N/m (or N m/rad).
        quadrature_force: d, N (positive for a dissipative element).
        dissipation_per_cycle: ``pi A d``, J.
    """

    amplitude: float
    stiffness: float
    quadrature_force: float

    @property
    def dissipation_per_cycle(self):
        return math.pi * self.amplitude * self.quadrature_force

    def damping(self, omega):
        """Equivalent viscous damping ``c_eq = d / (omega A)`` at ``omega`` rad/s."""
        return self.quadrature_force / (omega * self.amplitude)


def describing_function(force_law, amplitude, *, n_samples=4096, warmup_cycles=1):
    """Describing function of a scalar force law from numerical Fourier coefficients.

    Args:
        force_law: callable mapping displacement samples ``x`` (a 1-D array starting at
            0 and rising, ``x = A sin(theta)`` over whole cycles) to the force samples;
            a hysteretic law processes them in order from its virgin state.
        amplitude: A > 0.
        n_samples: samples per cycle.
        warmup_cycles: cycles discarded before the analysed one (settles the loop).

    Returns:
        :class:`DescribingFunction`.
    """
    if not amplitude > 0:
        raise ValueError("amplitude must be > 0")
    cycles = int(warmup_cycles) + 1
    theta = 2.0 * np.pi * np.arange(cycles * n_samples + 1) / n_samples
    force = np.asarray(force_law(amplitude * np.sin(theta)), dtype=float)
    if force.shape != theta.shape:
        raise ValueError("force_law must return one force per displacement sample")
    th, f = theta[-n_samples - 1:-1], force[-n_samples - 1:-1]
    a1 = 2.0 / n_samples * np.sum(f * np.sin(th))
    b1 = 2.0 / n_samples * np.sum(f * np.cos(th))
    return DescribingFunction(amplitude=float(amplitude), stiffness=float(a1 / amplitude),
                              quadrature_force=float(b1))


def jenkins_force_law(stiffness, slip_force):
    """Force law of a Jenkins element (exact stop operator), for :func:`describing_function`.

    The spring force follows ``k dx`` and is clipped to ``[-f, f]`` (slider slips).
    """

    def law(x):
        x = np.asarray(x, dtype=float)
        out = np.empty_like(x)
        f_prev, x_prev = 0.0, 0.0
        for i, xi in enumerate(x):
            f_prev = min(max(f_prev + stiffness * (xi - x_prev), -slip_force), slip_force)
            x_prev = xi
            out[i] = f_prev
        return out

    return law


def jenkins_describing_function(amplitude, stiffness, slip_force):
    """Closed-form describing function of a Jenkins element (docs/analysis.md).

    With ``delta = f/k``: for ``A <= delta`` the element is stuck (``k_eq = k``, ``d = 0``);
    otherwise ``k_eq = (k/pi)(theta - sin(2 theta)/2)`` with ``cos(theta) = 1 - 2 delta/A``
    and ``d = 4 f (A - delta) / (pi A)``.
    """
    delta = slip_force / stiffness
    if amplitude <= delta:
        return DescribingFunction(float(amplitude), float(stiffness), 0.0)
    th = math.acos(1.0 - 2.0 * delta / amplitude)
    k_eq = stiffness / math.pi * (th - 0.5 * math.sin(2.0 * th))
    d = 4.0 * slip_force * (amplitude - delta) / (math.pi * amplitude)
    return DescribingFunction(float(amplitude), float(k_eq), float(d))


def dahl_force_law(stiffness, coulomb_force):
    """Force law of a Dahl element (exponent 1), exact per monotonic sample step.

    ``dF/dx = sigma (1 - sgn(dx) F / Fc)``: along a step of sign s the force relaxes
    exponentially towards ``s Fc`` with length ``Fc / sigma``.
    """
    sigma, fc = float(stiffness), float(coulomb_force)

    def law(x):
        x = np.asarray(x, dtype=float)
        out = np.empty_like(x)
        f_prev, x_prev = 0.0, 0.0
        for i, xi in enumerate(x):
            dx = xi - x_prev
            target = math.copysign(fc, dx) if dx != 0 else f_prev
            f_prev = target + (f_prev - target) * math.exp(-sigma * abs(dx) / fc)
            x_prev = xi
            out[i] = f_prev
        return out

    return law


def dahl_describing_function(amplitude, stiffness, coulomb_force):
    """Closed-form describing function of a Dahl element (docs/analysis.md).

    With ``s = sigma A / Fc``: ``k_eq = 2 sigma I1(s) / (s cosh s)`` and
    ``d = (4 Fc / pi)(1 - tanh(s) / s)``.
    """
    from scipy.special import i1

    s = stiffness * amplitude / coulomb_force
    k_eq = 2.0 * stiffness * float(i1(s)) / (s * math.cosh(s))
    d = 4.0 * coulomb_force / math.pi * (1.0 - math.tanh(s) / s)
    return DescribingFunction(float(amplitude), float(k_eq), float(d))


def cubic_spring_describing_function(amplitude, cubic_stiffness):
    """Describing function of ``F = k3 x^3``: ``k_eq = 3 k3 A^2 / 4``, no quadrature."""
    return DescribingFunction(float(amplitude), 0.75 * cubic_stiffness * amplitude ** 2, 0.0)
