"""First-harmonic balance of a linear model closed by one describing-function element.
"""

import dataclasses as dc

import numpy as np

from nibble_drake.analysis.periodic.describing_functions import DescribingFunction


# --------------------------------------------------------------------------- harmonic balance
@dc.dataclass
class HarmonicBalanceSolution:
    """One single-harmonic solution with one describing-function element.

    Attributes:
        element_amplitude: A, amplitude of the element's displacement (m or rad).
        element: the element's :class:`DescribingFunction` at A.
        response: complex amplitude of the response output (``y ~ Re(Y e^{jwt})``).
        element_displacement: complex amplitude X of the element displacement.
        stable_branch: True where ``A - |X(A)|`` crosses zero upwards (the usual
            stable branch of a softening/hardening response; a heuristic, not a proof).
    """

    element_amplitude: float
    element: DescribingFunction
    response: complex
    element_displacement: complex
    stable_branch: bool

    @property
    def response_amplitude(self):
        return abs(self.response)


def harmonic_balance(lin, *, excitation_input, element_input, element_output,
                     response_output, frequency_hz, excitation_amplitude,
                     element_describing_function, amplitude_range=(1e-9, 1.0), n_grid=400):
    """First-harmonic balance of a linear model closed by one nonlinear element.

    ``lin`` is the linear part with the element removed. The element sees the
    displacement ``x`` at ``element_output`` and pushes back on the structure through
    ``element_input`` with ``-F_element``; under ``x = A sin`` its first harmonic is
    ``F_element = (k_eq(A) + j d(A)/A) X``. With ``H_..`` the FRFs of ``lin`` at
    ``w = 2 pi frequency_hz`` and P the excitation amplitude:

        X = H_xp P / (1 + H_xe (k_eq + j d/A)),    Y = H_yp P - H_ye (k_eq + j d/A) X

    and the solutions are the roots of ``A = |X(A)|``, bracketed on a logarithmic grid
    over ``amplitude_range`` and refined by Brent's method. Several roots (a multivalued
    response, e.g. a Duffing jump region) are all returned.

    Args:
        lin: :class:`~nibble_drake.analysis.linear.LinearModel`.
        excitation_input, element_input: input names of the excitation and of the force
            the element applies (same sign convention as the excitation).
        element_output, response_output: output names.
        element_describing_function: callable A -> :class:`DescribingFunction`.

    Returns:
        list of :class:`HarmonicBalanceSolution`, by increasing amplitude.
    """
    from scipy.optimize import brentq

    from nibble_drake.analysis.linear import frf_matrix

    ip, ie = lin.input_index(excitation_input), lin.input_index(element_input)
    ox, oy = lin.output_index(element_output), lin.output_index(response_output)
    H = frf_matrix(lin.A, lin.B[:, [ip, ie]], lin.C[[ox, oy], :],
                   lin.D[np.ix_([ox, oy], [ip, ie])], [frequency_hz])[0]
    (h_xp, h_xe), (h_yp, h_ye) = H
    p = float(excitation_amplitude)

    def x_of(a):
        df = element_describing_function(a)
        z = df.stiffness + 1j * df.quadrature_force / a
        return h_xp * p / (1.0 + h_xe * z), z, df

    def g(a):
        return a - abs(x_of(a)[0])

    lo, hi = amplitude_range
    grid = np.geomspace(lo, hi, n_grid)
    vals = np.array([g(a) for a in grid])
    out = []
    for k in range(n_grid - 1):
        if vals[k] == 0.0 or vals[k] * vals[k + 1] < 0:
            a = grid[k] if vals[k] == 0.0 else brentq(
                g, grid[k], grid[k + 1], xtol=1e-14 * grid[k + 1], rtol=1e-12)
            x, z, df = x_of(a)
            out.append(HarmonicBalanceSolution(
                element_amplitude=float(a), element=df,
                response=complex(h_yp * p - h_ye * z * x), element_displacement=complex(x),
                stable_branch=bool(vals[k + 1] > vals[k])))
    return out
