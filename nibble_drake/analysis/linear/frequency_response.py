"""Frequency responses: :func:`frf` evaluates ``H(jw) = C (jwI - A)^-1 B + D`` with batched solves.

Units: frequencies in Hz at the interfaces, rad/s inside.
"""

import dataclasses as dc

import numpy as np

from nibble_drake.analysis.linear.state_space import TWO_PI


# --------------------------------------------------------------------------- FRF
@dc.dataclass
class FrequencyResponse:
    """A frequency response H(j 2 pi f) of one output to one input.

    Attributes:
        frequencies_hz: the frequencies, Hz.
        response: complex H.
        units: e.g. "m/s^2 / N" (empty when the model carries no units).
        input_name, output_name: the channel.
    """

    frequencies_hz: np.ndarray
    response: np.ndarray
    units: str = ""
    input_name: str = ""
    output_name: str = ""

    @property
    def magnitude(self):
        return np.abs(self.response)

    @property
    def phase_deg(self):
        """Phase in degrees, unwrapped along frequency."""
        return np.degrees(np.unwrap(np.angle(self.response)))

    def to_dict(self):
        return {"frequencies_hz": self.frequencies_hz.tolist(),
                "magnitude": self.magnitude.tolist(), "phase_deg": self.phase_deg.tolist(),
                "units": self.units, "input": self.input_name, "output": self.output_name}


def frf_matrix(A, B, C, D, freqs_hz, *, chunk=256):
    """``H[k] = C (j w_k I - A)^-1 B + D`` for all k: shape (len(freqs), ny, nu).

    Uses batched linear solves (no inverses), ``chunk`` frequencies at a time.
    """
    A, B, C, D = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (A, B, C, D))
    w = TWO_PI * np.atleast_1d(np.asarray(freqs_hz, dtype=float))
    n = A.shape[0]
    out = np.empty((w.size, C.shape[0], B.shape[1]), dtype=complex)
    eye = np.eye(n)
    for s in range(0, w.size, chunk):
        ws = w[s:s + chunk]
        mats = 1j * ws[:, None, None] * eye[None] - A[None]
        X = np.linalg.solve(mats, np.broadcast_to(B, (ws.size,) + B.shape).astype(complex))
        out[s:s + chunk] = C[None] @ X + D[None]
    return out


def frf(lin, input, output, freqs_hz):
    """Frequency response of ``output`` to ``input`` of a :class:`LinearModel`.

    Args:
        lin: the linear model.
        input, output: names (or indices) of an input column and an output row.
        freqs_hz: frequencies, Hz.

    Returns:
        :class:`FrequencyResponse`.
    """
    j, i = lin.input_index(input), lin.output_index(output)
    H = frf_matrix(lin.A, lin.B[:, [j]], lin.C[[i], :], lin.D[np.ix_([i], [j])], freqs_hz)
    in_name, out_name = lin.input_names[j], lin.output_names[i]
    return FrequencyResponse(
        frequencies_hz=np.atleast_1d(np.asarray(freqs_hz, dtype=float)), response=H[:, 0, 0],
        units=frf_units(lin.units.get(in_name, ""), lin.units.get(out_name, "")),
        input_name=in_name, output_name=out_name)


def frf_units(input_unit, output_unit):
    """Unit string of a transfer function, e.g. ``frf_units("N", "m/s^2") == "m/s^2 / N"``."""
    if not input_unit and not output_unit:
        return ""
    return f"{output_unit or '1'} / {input_unit or '1'}"
