"""Two-reference order tracking over a whole record: each wheel's orders on one channel when
the two wheels roll at their own rates (a drifting run, issue 29; docs/measured-data.md
section 8, "Drifting runs").

:func:`two_reference_fit` is the least squares of
``y ~ c + sum_side sum_k (a cos(k theta_side) + b sin(k theta_side))`` on the settled record
with each wheel's own measured angle (rad), so that two first orders a beat apart are
separated; the window-by-window form is
:func:`nibble_drake.analysis.signals.two_reference_orders`. Units: those of the signal; s, rad,
Hz.
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake.analysis.signals import two_reference_design, wheel_angles
from nibble_drake.errors import InputError

__all__ = ["TwoReferenceFit", "two_reference_fit"]



@dc.dataclass(frozen=True)
class TwoReferenceFit:
    """Each wheel's orders on one channel over a whole record (two-reference order tracking).

    Attributes:
        orders: the wheel orders fitted (per wheel).
        left, right: ``{order: phasor}``, ``A e^{i phi}`` of ``A cos(order theta_side + phi)``
            (unit of the signal; theta each wheel's own angle, rad).
        left_se, right_se: ``{order: standard error}`` of each phasor's components (unit of the
            signal): ``residual_rms`` times the root mean of the two columns' diagonal of
            ``(A^T A)^-1``, so a short record against the beat period (the two references
            barely told apart) shows as a large error.
        residual_rms: rms of the fit residual (unit of the signal).
        coherence: ``|mean e^{i (theta_R - theta_L)}|`` over the record: 1 for a locked axle
            (the two first orders cannot be separated), ~0 once the record covers whole beats.
        wheel_hz: ``{"left", "right"}`` mean wheel frequencies over the record, Hz.
        t_start: first time used, s. samples: number of samples fitted.
    """

    orders: tuple
    left: dict
    right: dict
    left_se: dict
    right_se: dict
    residual_rms: float
    coherence: float
    wheel_hz: dict
    t_start: float
    samples: int

    def side(self, side):
        """``(phasors, standard errors)`` of ``"left"`` or ``"right"``."""
        if side == "left":
            return self.left, self.left_se
        if side == "right":
            return self.right, self.right_se
        raise InputError(f"side: expected left or right, got {side!r}")


def two_reference_fit(t, y, wheel_angle_left, wheel_angle_right, *, orders=(1, 2),
                      settle_s=0.0):
    """Two-reference order tracking of one channel over the settled record: least squares of
    ``y ~ c + sum_side sum_k (a cos(k theta_side) + b sin(k theta_side))`` with each wheel's
    own measured (unwrapped) angle, rad, so that two wheels rolling at their own rates are
    separated. The record should cover about a beat period (1 / |f_L - f_R|) or more: the
    result's ``coherence`` and standard errors say how well the two are told apart.
    Returns :class:`TwoReferenceFit`."""
    try:
        orders = tuple(int(k) for k in orders)
    except (TypeError, ValueError):
        raise InputError(f"orders: expected positive integers, got {orders!r}") from None
    if not orders or any(k < 1 for k in orders) or len(set(orders)) != len(orders):
        raise InputError(f"orders: expected distinct positive integers, got {orders!r}")
    t, y = np.asarray(t, dtype=float).ravel(), np.asarray(y, dtype=float).ravel()
    if t.shape != y.shape or not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise InputError("y: expected finite samples, one per time sample")
    angles = wheel_angles(t, wheel_angle_left, wheel_angle_right)
    keep = t >= t[0] + float(settle_s)
    t, y = t[keep], y[keep]
    angles = [a[keep] for a in angles]
    A = two_reference_design(angles, orders)
    if t.size <= A.shape[1]:
        raise InputError(f"y: {t.size} settled samples, expected more than {A.shape[1]}")
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    resid = y - A @ coef
    dof = max(t.size - A.shape[1], 1)
    rms = float(math.sqrt(float(resid @ resid) / dof))
    try:
        diag = np.diag(np.linalg.inv(A.T @ A))
    except np.linalg.LinAlgError:
        diag = np.full(A.shape[1], np.inf)
    out, se = {}, {}
    j = 1
    for side in ("left", "right"):
        out[side], se[side] = {}, {}
        for k in orders:
            out[side][k] = complex(coef[j], -coef[j + 1])
            se[side][k] = rms * float(math.sqrt(max(0.5 * (diag[j] + diag[j + 1]), 0.0)))
            j += 2
    span = t[-1] - t[0]
    hz = {s: float(abs(a[-1] - a[0]) / (2 * math.pi * span)) if span > 0 else math.nan
          for s, a in zip(("left", "right"), angles, strict=True)}
    coherence = float(abs(np.mean(np.exp(1j * (angles[1] - angles[0])))))
    return TwoReferenceFit(orders=tuple(orders), left=out["left"], right=out["right"],
                           left_se=se["left"], right_se=se["right"], residual_rms=rms,
                           coherence=coherence, wheel_hz=hz, t_start=float(t[0]),
                           samples=int(t.size))
