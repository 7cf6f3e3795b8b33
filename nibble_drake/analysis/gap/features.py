"""Order features of measured runs: order-1/2 phasors with their noise, per channel.

For each road/shop run and each channel the forward model knows, the first and
second wheel orders are fitted on the settled tail
(:func:`nibble_drake.analysis.signals.order_amplitudes`): by angle-domain
tracking on ``wheel_angle_left`` when present, else at the wheel frequency of
``speed_mph``. The noise of a fitted phasor is estimated from the fit residual
(white residual: standard error ``residual_rms * sqrt(2 / N)`` per component);
it makes the gap significance noise-aware.
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake.analysis.gap.forward import MODEL_OUTPUTS
from nibble_drake.analysis.signals import order_amplitudes

__all__ = ["RunFeatures", "run_features"]


@dc.dataclass
class RunFeatures:
    """Order phasors of one run: ``phasors[channel][order]`` (complex, SI) and ``noise``
    (the same shape, real: standard error of each phasor's modulus, SI)."""

    run: object
    wheel_hz: float
    phasors: dict
    noise: dict

    @property
    def speed_mph(self):
        return self.run.speed_mph

    @property
    def name(self):
        return self.run.name


def run_features(run, vehicle, *, settle_s=0.5):
    """The :class:`RunFeatures` of a road/shop run (None for runs it cannot use).

    Runs that are modal, without a left-wheel weight, or with a right-wheel
    weight are skipped (None); the caller reports them.
    """
    if run.test == "modal" or not run.imbalance or \
            any(i.wheel != "left" for i in run.imbalance):
        return None
    settle = min(settle_s, 0.25 * run.duration_s)
    if "wheel_angle_left" in run.channels:
        kw = {"wheel_angle": run.channels["wheel_angle_left"]}
    else:
        kw = {"wheel_hz": run.speed_mps / (2 * math.pi * vehicle.tire.rolling_radius)}
    phasors, noise, wheel_hz = {}, {}, None
    for name in MODEL_OUTPUTS:
        if name not in run.channels:
            continue
        fit = order_amplitudes(run.time, run.channels[name], orders=(1, 2), settle_s=settle,
                               **kw)
        wheel_hz = fit.wheel_hz
        n = max(int(np.sum(run.time >= fit.t_start)), 4)
        se = fit.residual_rms * math.sqrt(2.0 / n)
        phasors[name] = {k: fit[k].phasor for k in (1, 2)}
        noise[name] = {k: se for k in (1, 2)}
    if not phasors:
        return None
    run.wheel_hz_measured = wheel_hz
    return RunFeatures(run=run, wheel_hz=wheel_hz, phasors=phasors, noise=noise)
