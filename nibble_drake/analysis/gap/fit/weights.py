"""The fit's weights, its residual layout and the rule that makes a channel usable.

One place for what every fit, interval, nuisance and plan of the diagnosis shares:

* a channel of a run is **usable** when its measured (or, for planning, predicted)
  order-1 amplitude is above :data:`USABLE_SNR` times its phasor noise
  (:func:`usable`): below it the log ratio is noise;
* a usable channel's residual is its complex order-1 log ratio ``e1`` and its order-2
  difference relative to the order-1 amplitude ``e2`` (dimensionless; the imaginary part
  of ``e1`` is a phase in rad), each weighted by ``1 / hypot(noise, floor)``
  (:func:`weights`) with the floors :data:`FIT_FLOOR` (order 1) and :data:`FIT_FLOOR_2`
  (order 2): the model's own accuracy, not only the sensor noise;
* the residual rows of a run are, per channel in sorted order,
  ``[Re e1 w1, Im e1 w1, Re e2 w2, Im e2 w2]`` (:func:`components`,
  :func:`residual_vector`): row ``4 m + ORDER1_AMPLITUDE`` is channel ``m``'s
  log-amplitude, ``4 m + ORDER1_PHASE`` its phase.
"""

import math

import numpy as np

__all__ = ["FIT_FLOOR", "FIT_FLOOR_2", "ORDER1_AMPLITUDE", "ORDER1_PHASE", "ROWS_PER_CHANNEL",
           "USABLE_SNR", "components", "residual_vector", "usable", "weights"]

FIT_FLOOR = 0.03
"""Floor of a channel's relative error in the fit's weights ``1 / hypot(noise, floor)``
(log-amplitude and phase in rad): the model's own accuracy, not only the sensor noise."""
FIT_FLOOR_2 = 0.01
"""The same floor for the order-2 difference relative to the order-1 amplitude."""
USABLE_SNR = 10.0
"""A channel is used when its order-1 amplitude exceeds this many times its phasor noise."""
ROWS_PER_CHANNEL = 4
ORDER1_AMPLITUDE, ORDER1_PHASE = 0, 1
"""Offsets of a channel's order-1 log-amplitude and phase rows in its block of four."""


def usable(amplitude, noise):
    """True when an order-1 amplitude (complex or magnitude) is above :data:`USABLE_SNR`
    times the phasor ``noise`` (same unit)."""
    return abs(amplitude) > USABLE_SNR * noise


def weights(noise_1, noise_2, floors=(FIT_FLOOR, FIT_FLOOR_2)):
    """``(w1, w2)``: the fit weights of a channel whose relative phasor noise is ``noise_1``
    at order 1 and ``noise_2`` at order 2 (both relative to the order-1 amplitude)."""
    return 1.0 / math.hypot(noise_1, floors[0]), 1.0 / math.hypot(noise_2, floors[1])


def components(e1, e2, w1, w2):
    """One channel's four residual rows (see the module text); arrays broadcast."""
    return [e1.real * w1, e1.imag * w1, e2.real * w2, e2.imag * w2]


def residual_vector(ratios):
    """The weighted residual vector of runs' log ratios (``fit.locate.log_ratios``: per
    run ``{channel: (e1, n1, e2, n2)}``), laid out as in the module text."""
    res = []
    for r in ratios:
        for c in sorted(r):
            e1, n1, e2, n2 = r[c]
            res += components(e1, e2, *weights(n1, n2))
    return np.asarray(res)
