"""Admissible nonuniformity: the largest amplitude whose response stays at or below a threshold.

Generic over the model: ``response(amplitude, speed) -> float`` (e.g. the order-1
steering-wheel acceleration in deg/s^2 for an imbalance in g or a first-harmonic radial
force variation T1H in N, at a speed in mph), assumed nondecreasing in amplitude. For a
linear system the response is proportional to the amplitude, and one evaluation per speed
gives the answer (``a* = threshold * a_probe / r(a_probe)``); otherwise the amplitude is
bracketed by doubling from a probe and refined with ``scipy.optimize.brentq``.

The vehicle-specific wrappers (imbalance in g, T1H in N, the default 400 deg/s^2 threshold,
a tire given by its HSU results) come with the vehicle model.
"""

import dataclasses
import math
from collections.abc import Callable, Sequence

from nibble_drake.errors import InputError, SimulationError

# "Barely acceptable" (rating 6) steering-wheel angular acceleration: thesis abstract and
# its citation [6] (the text names the SAE J1060/J1066 subjective scales).
DEFAULT_THRESHOLD_DEG_S2 = 400.0


@dataclasses.dataclass(frozen=True)
class SpeedTolerance:
    """The admissible amplitude at one speed.

    Attributes:
        speed: the speed (units of the caller's grid).
        admissible: largest amplitude with response <= threshold (amplitude units);
            ``amplitude_max`` when even that stays below (``limited`` is then False).
        limited: whether the threshold (not ``amplitude_max``) sets ``admissible``.
        method: ``"linear"`` (proportional shortcut) or ``"brentq"``.
        evaluations: response evaluations used.
    """

    speed: float
    admissible: float
    limited: bool
    method: str
    evaluations: int


def _finite(value, amplitude, speed):
    value = float(value)
    if not math.isfinite(value):
        raise SimulationError(f"response at amplitude {amplitude:g}, speed {speed:g} is "
                              f"not finite ({value})")
    return value


def is_proportional(response, speed, *, probe, rtol=1e-9):
    """Whether r(2 probe) == 2 r(probe) and r(probe / 2) == r(probe) / 2 to ``rtol``."""
    r1 = _finite(response(probe, speed), probe, speed)
    r2 = _finite(response(2 * probe, speed), 2 * probe, speed)
    rh = _finite(response(0.5 * probe, speed), 0.5 * probe, speed)
    return (math.isclose(r2, 2 * r1, rel_tol=rtol, abs_tol=0.0)
            and math.isclose(rh, 0.5 * r1, rel_tol=rtol, abs_tol=0.0))


def admissible_at_speed(response: Callable, speed, threshold, *, probe=1.0,
                        amplitude_max=math.inf, linear=False, xtol=None, rtol=1e-10):
    """Largest amplitude ``a`` in [0, amplitude_max] with ``response(a, speed) <= threshold``.

    Args:
        response: ``response(amplitude, speed) -> float``, nondecreasing in amplitude.
        speed: the speed.
        threshold: the response limit (> 0, response units).
        probe: a typical amplitude (starting point of the bracket; the linear probe).
        amplitude_max: the search stops here (the amplitude is then not limited).
        linear: True to trust proportionality (one evaluation), ``"auto"`` to test it
            (:func:`is_proportional`, three evaluations) and use the shortcut when it holds.
        xtol, rtol: brentq tolerances on the amplitude (default xtol: 1e-12 * probe).

    Returns:
        A :class:`SpeedTolerance`.
    """
    from scipy.optimize import brentq

    if not (threshold > 0 and math.isfinite(threshold)):
        raise InputError(f"--threshold: expected a positive number, got {threshold!r}")
    if not (probe > 0 and math.isfinite(probe)):
        raise InputError(f"probe amplitude: expected a positive number, got {probe!r}")
    count = [0]

    def r(a):
        count[0] += 1
        return _finite(response(a, speed), a, speed)

    if linear == "auto":
        linear = is_proportional(response, speed, probe=probe)
        count[0] += 3
    if linear:
        r1 = r(probe)
        if r1 <= 0:
            return SpeedTolerance(float(speed), float(amplitude_max), False, "linear", count[0])
        a = threshold * probe / r1
        limited = a < amplitude_max
        return SpeedTolerance(float(speed), float(min(a, amplitude_max)), limited, "linear",
                              count[0])
    if r(0.0) > threshold:
        return SpeedTolerance(float(speed), 0.0, True, "brentq", count[0])
    lo, hi = 0.0, min(probe, amplitude_max)
    while r(hi) <= threshold:
        if hi >= amplitude_max:
            return SpeedTolerance(float(speed), float(amplitude_max), False, "brentq",
                                  count[0])
        lo, hi = hi, min(2 * hi, amplitude_max)
        if count[0] > 200:
            raise SimulationError(f"no amplitude reaches the threshold at speed {speed:g} "
                                  "(response does not grow)")
    a = brentq(lambda x: r(x) - threshold, lo, hi, xtol=xtol or 1e-12 * probe, rtol=rtol)
    return SpeedTolerance(float(speed), float(a), True, "brentq", count[0])


def admissible_amplitude(response: Callable, speeds: Sequence, threshold, *, mapper=map,
                         **kwargs):
    """Admissible amplitude per speed, the overall (minimum) value and its limiting speed.

    ``mapper`` maps a function over the speeds (``map``, or an executor's map for parallel
    speeds); other keywords go to :func:`admissible_at_speed`.

    Returns:
        ``{"per_speed": [SpeedTolerance, ...], "overall": float, "limiting_speed": float,
        "threshold": float}``.
    """
    speeds = [float(s) for s in speeds]
    if not speeds:
        raise InputError("--speeds: expected at least one speed")
    per = list(mapper(lambda s: admissible_at_speed(response, s, threshold, **kwargs),
                      speeds))
    worst = min(range(len(per)), key=lambda i: per[i].admissible)
    return {"per_speed": per, "overall": per[worst].admissible,
            "limiting_speed": per[worst].speed, "threshold": float(threshold)}


def passes(response_at_speed: Callable, speeds: Sequence, threshold):
    """Pass/fail of one tire: its response at every speed at or below ``threshold``.

    ``response_at_speed(speed) -> float`` is the response with the tire's own
    nonuniformity (e.g. from its HSU results). Returns ``{"pass", "max_response",
    "speed_of_max", "margin"}`` where margin = threshold - max_response.
    """
    values = [(_finite(response_at_speed(float(s)), math.nan, float(s)), float(s))
              for s in speeds]
    if not values:
        raise InputError("--speeds: expected at least one speed")
    peak, at = max(values)
    return {"pass": bool(peak <= threshold), "max_response": peak, "speed_of_max": at,
            "margin": float(threshold) - peak}
