"""Combining a run's predicted parts: the reference wheel's and the other wheel's phasors.

A road/shop prediction has two parts (:class:`~.forward.Excitation`): the reference
wheel's weights in its own angle and the other wheel's in its own; :func:`other_factor`
turns the other into the reference angle by the measured offset, :func:`combine` adds them
per order, :func:`blend` interpolates two predictions. Phasors in SI (the channels' units).
"""

import numpy as np

__all__ = ["blend", "combine", "other_factor"]


def other_factor(reference, order=1):
    """Factor taking the other wheel's phasors (its own angle) to the reference angle."""
    if reference.offset_rad is None:
        return None
    sign = 1.0 if (reference.side or "left") == "left" else -1.0
    return np.exp(1j * order * sign * reference.offset_rad)


def combine(parts, factor):
    """``ref + factor**k * other`` per channel and order ``k`` (1, 2)."""
    ref, other = parts["ref"], parts["other"]
    return {c: {1: ref[c][1] + factor * other[c][1], 2: ref[c][2] + factor**2 * other[c][2]}
            for c in ref}


def blend(a, b, w):
    """``(1 - w) a + w b`` per channel and order (two predictions, ``w`` in [0, 1])."""
    return {c: {k: (1 - w) * a[c][k] + w * b[c][k] for k in a[c]} for c in a}
