"""The model's value of each fact, on the fast paths only (never the time domain).

Paths, all existing functions of the project:

- **Road facts** (``critical_speed``, ``order1_amplitude``, ``tie_rod_force``, ``ratio``):
  the first-harmonic balance of the linearised vehicle with the friction's describing
  functions (:mod:`nibble_drake.analysis.linear.vehicle.response`: ``linear_models``,
  ``speed_sweep``, ``excitation``, ``order1``; ``method="periodic"``, the ``sweep``
  command's ``--method periodic``), the front axle by default, a wheel weight on the left
  rim. One linearisation per vehicle serves every speed when the ends of the speed range
  agree (checked once per vehicle, as the sweep does).
- **Critical speed**: the sweep on a coarse grid (:data:`COARSE_STEP_MPH`) over the fact's
  ``speed_range_mph``, then a 1 mph grid (:data:`REFINE_STEP_MPH`) over +-5 mph about each
  coarse maximum within :data:`CANDIDATE_FRACTION` of the largest, and the parabola
  through the fine maximum and its neighbours
  (:func:`~nibble_drake.analysis.studies.sensitivity.speed_sweep_metrics`, what
  ``sensitivity`` uses): the same number as a 1 mph sweep of the whole range whenever its
  maximum lies in a refined window. The frequency is the wheel (order-1) frequency at that
  speed, the level the parabola's peak.
- **Rig resonance** (eq. 5.6's backbone): the steering rig's describing-function resonance
  (peak SW acceleration, :func:`~nibble_drake.analysis.identification.rig_response.df_resonance_hz`,
  the model the iwan element was fitted on) for the iwan friction; the linearised rig
  (:func:`~nibble_drake.diagrams.steering_rig.linear_resonance_hz`, the thesis element at
  k_mesh2(F)) for the thesis and linear frictions. The ``backbone`` command's time-domain
  search starts from these very estimates.
- **Variations**: the same quantity on the vehicle with one parameter scaled
  (:func:`~nibble_drake.analysis.studies.vehicle_sensitivity.vehicle_with`), minus (or
  over) the unchanged vehicle's.

SI inside; each fact's value comes back in the fact's unit. An :class:`EvaluationCache`
shared across calls keeps the linearisations, order-1 solutions, sweeps and rig
resonances per vehicle (keyed by the hash of its YAML), so a fit evaluating many facts on
one vehicle pays each path once.
"""

import dataclasses as dc
import hashlib
import math
import time

import numpy as np

from nibble_drake import units
from nibble_drake.errors import InputError, SimulationError

DEFAULT_MODEL = "axle"
"""The front axle: both corners on one rack, as the truck was tested."""
METHOD = "periodic"
COARSE_STEP_MPH = 5.0
REFINE_STEP_MPH = 1.0
REFINE_HALF_WIDTH_MPH = 5.0
CANDIDATE_FRACTION = 0.8
"""Coarse local maxima within this fraction of the largest are refined too (two branches
of similar height, docs/analysis.md)."""
RIG_PEAK = "top"
"""The rig resonance's peak estimate (:func:`~nibble_drake.analysis.identification.
rig_response.top_fit_peak`): smooth in the parameters, where the three-point parabola of
the flat 10-20 lbf curves jumps by up to 0.25 Hz (1.7 sigma of a rig fact) for a 0.5 %
parameter change (docs/calibration.md, "The rig resonance's instrument")."""
SPEED_CHECK_MPH = (60.0, 90.0)
"""Speeds whose linearisations are compared to decide that one serves every speed."""


class EvaluationCache:
    """Memo of the fast paths, per vehicle (the SHA-1 of its YAML text) and model.

    Attributes:
        check_speed_dependence: compare the linearisations at :data:`SPEED_CHECK_MPH`
            once per vehicle (False: share the first one without the check, for a family
            of vehicles already checked).
        stats: counts of linearisations, harmonic-balance solves and rig evaluations.
    """

    def __init__(self, *, check_speed_dependence=True):
        self.check_speed_dependence = bool(check_speed_dependence)
        self.models = {}
        self.per_speed = {}
        self.order1 = {}
        self.sweeps = {}
        self.rig = {}
        self.stats = {"linearisations": 0, "hb_solves": 0, "rig_evaluations": 0}
        self._recent = []

    KEEP_MODELS = 3
    """Vehicles whose linear models are kept (the rest keep their scalar results only): a
    vehicle with a relaxation length is linearised at every speed, and a calibration
    evaluates 100-200 vehicles (a worker of calibrate-check reached 13 GB unbounded).
    Not all of it: pydrake 1.51 never frees a built diagram's Python systems (~3.5 MB
    per linearisation, measured in session 10), so ``calibrate-check`` runs each case in
    a fresh process."""

    def touch(self, key):
        """Mark vehicle ``key`` as in use; drop the linear models of older vehicles."""
        if key in self._recent:
            self._recent.remove(key)
        self._recent.append(key)
        while len(self._recent) > self.KEEP_MODELS:
            old = self._recent.pop(0)
            for memo in (self.models, self.per_speed, self.order1):
                for k in [k for k in memo if k[0] == old]:
                    del memo[k]

    @staticmethod
    def vehicle_key(vehicle):
        """A key of the vehicle's values (SHA-1 of its YAML text, ~10 ms)."""
        from nibble_drake.vehicle import dump_vehicle

        return hashlib.sha1(dump_vehicle(vehicle).encode()).hexdigest()


@dc.dataclass(frozen=True)
class _Setup:
    """What a road evaluation runs on: the vehicle, its key and the model options."""

    vehicle: object
    key: str
    model: str
    friction: str
    condition: str
    cache: EvaluationCache

    def id(self, *more):
        return (self.key, self.model, self.friction, self.condition, *more)


# ------------------------------------------------------------------ road: linear models
def _linear_model(s, speed_mph):
    """The linear model at ``speed_mph`` (shared across speeds when speed independent)."""
    from nibble_drake.analysis.linear.vehicle import response as vr

    s.cache.touch(s.key)
    base = s.cache.models.get(s.id())
    if base is None:
        models, shared = vr.linear_models(
            s.vehicle, SPEED_CHECK_MPH, model=s.model, friction_model=s.friction,
            condition=s.condition, check_speed_dependence=s.cache.check_speed_dependence)
        s.cache.stats["linearisations"] += 2 if s.cache.check_speed_dependence else 1
        base = s.cache.models[s.id()] = (models[0], shared)
    first, shared = base
    speed = units.mph_to_mps(float(speed_mph))
    if shared:
        return vr.at_speed(first, s.vehicle, speed)
    hit = s.cache.per_speed.get(s.id(float(speed_mph)))
    if hit is None:
        hit = vr.linearize(s.vehicle, speed=speed, model=s.model, friction_model=s.friction,
                           condition=s.condition)
        s.cache.stats["linearisations"] += 1
        s.cache.per_speed[s.id(float(speed_mph))] = hit
    return hit


def _order1(s, speed_mph, imbalance_g):
    """(Order1, input phasor u, linear model) at one speed, a wheel weight on the left rim."""
    from nibble_drake.analysis.linear.vehicle import response as vr

    k = s.id(float(speed_mph), float(imbalance_g))
    hit = s.cache.order1.get(k)
    if hit is None:
        vlm = _linear_model(s, speed_mph)
        u = vr.excitation(vlm, s.vehicle, imbalance_g=float(imbalance_g))
        r = vr.order1(vlm, u, method=METHOD)
        s.cache.stats["hb_solves"] += 1
        hit = s.cache.order1[k] = (r, u, vlm)
    return hit


def _channel_si(s, fact, channel):
    """Order-1 amplitude (SI) of ``channel`` at the fact's speed and imbalance."""
    r, u, vlm = _order1(s, fact.speed_mph, fact.imbalance_g)
    lin = vlm.base
    pairs = {"t1h": ("hub_force_x", "hub_fore_aft_force"),
             "r1h": ("hub_force_z", "hub_vertical_force")}
    try:
        if channel in pairs:
            out, inp = pairs[channel]
            return float(abs(r.outputs[lin.output_index(out)] + u[lin.input_index(inp)]))
        return float(abs(r.outputs[lin.output_index(channel)]))
    except (KeyError, ValueError, InputError):
        raise InputError(f"fact {fact.name!r}: channel {channel!r}: not an output of the "
                         f"{s.model} model ({', '.join(lin.output_names)})") from None


# ------------------------------------------------------------------ road: critical speed
def _grid(lo, hi, step):
    n = int(math.floor((hi - lo) / step + 1e-9))
    g = [lo + i * step for i in range(n + 1)]
    if hi - g[-1] > 1e-9:
        g.append(hi)
    return [round(x, 9) for x in g]


def _sweep(s, speeds_mph, imbalance_g, known):
    """Fill ``known`` {speed: deg/s^2} at ``speeds_mph`` (only the missing ones)."""
    from nibble_drake.analysis.linear.vehicle import response as vr

    todo = [v for v in speeds_mph if v not in known]
    if not todo:
        return
    _linear_model(s, todo[0])  # decides sharing, once per vehicle
    shared = s.cache.models[s.id()][1]
    models = ([_linear_model(s, v) for v in todo], shared)
    r = vr.speed_sweep(s.vehicle, todo, imbalance_g=float(imbalance_g), model=s.model,
                       method=METHOD, friction_model=s.friction, models=models)
    s.cache.stats["hb_solves"] += len(todo)
    known.update({v: float(a) for v, a in zip(todo, r.sw_accel_dps2, strict=True)})


def critical_speed(vehicle, imbalance_g, *, speed_range_mph=(60.0, 90.0), model=DEFAULT_MODEL,
                   friction=None, condition="road", cache=None):
    """The critical speed of a road sweep: the speed of the peak order-1 SW acceleration.

    Coarse grid, 1 mph refinement about the candidate maxima, parabolic vertex (see the
    module docstring). Args: ``imbalance_g`` g on the left rim, ``speed_range_mph``
    (low, high) mph; ``friction`` iwan|thesis|linear (default the vehicle's).

    Returns:
        dict: ``critical_speed_mph``, ``peak_dps2``, ``frequency_hz`` (the wheel frequency
        there), ``on_edge`` (the maximum at an end of the range: not a peak),
        ``growth_rate_per_s`` / ``stable`` (the largest real part of the linear model's
        eigenvalues at the grid maximum's solution, 1/s; unstable: the vehicle oscillates
        by itself there, the forced steady state is not what a run reaches),
        ``speeds_mph`` / ``sw_accel_dps2`` (every point computed), ``window_mph`` (the
        refined window the vertex comes from).
    """
    from nibble_drake.analysis.linear.vehicle import response as vr
    from nibble_drake.analysis.studies.sensitivity import speed_sweep_metrics

    s = _setup(vehicle, model, friction, condition, cache)
    lo, hi = (float(x) for x in speed_range_mph)
    k = s.id("critical", float(imbalance_g), lo, hi)
    if k in s.cache.sweeps:
        return s.cache.sweeps[k]
    known = {}
    coarse = _grid(lo, hi, COARSE_STEP_MPH)
    _sweep(s, coarse, imbalance_g, known)
    vals = np.array([known[v] for v in coarse])
    top = float(vals.max())
    cands = [coarse[i] for i in range(len(coarse))
             if vals[i] >= CANDIDATE_FRACTION * top
             and (i == 0 or vals[i] >= vals[i - 1])
             and (i == len(coarse) - 1 or vals[i] >= vals[i + 1])]
    best = None
    for c in cands:
        window = _grid(max(lo, c - REFINE_HALF_WIDTH_MPH), min(hi, c + REFINE_HALF_WIDTH_MPH),
                       REFINE_STEP_MPH)
        _sweep(s, window, imbalance_g, known)
        m = speed_sweep_metrics(window, [known[v] for v in window])
        if best is None or m["peak"] > best[0]["peak"]:
            best = (m, window)
    m, window = best
    crit = float(m["critical_speed_mph"])
    on_edge = bool(m["on_edge"] and crit in (lo, hi))
    at_max = max(window, key=lambda v: known[v])
    growth = _order1(s, at_max, imbalance_g)[0].growth_rate()
    speeds = sorted(known)
    out = {"critical_speed_mph": crit, "peak_dps2": float(m["peak"]),
           "frequency_hz": vr.wheel_hz(vehicle, units.mph_to_mps(crit)), "on_edge": on_edge,
           "growth_rate_per_s": growth, "stable": bool(growth < 1e-6),
           "speeds_mph": speeds, "sw_accel_dps2": [known[v] for v in speeds],
           "window_mph": [window[0], window[-1]], "imbalance_g": float(imbalance_g),
           "model": s.model, "friction": s.friction}
    s.cache.sweeps[k] = out
    return out


# ------------------------------------------------------------------ rig
def rig_resonance_hz(vehicle, force_n, *, friction=None, rig="steering", cache=None):
    """The steering modal-test rig's resonance (Hz, peak SW acceleration) at a shaker force
    amplitude ``force_n`` (N), on the fast path of ``friction`` (module docstring)."""
    from nibble_drake.analysis.identification.rig_response import df_resonance_hz
    from nibble_drake.diagrams.steering_rig import linear_resonance_hz

    if rig != "steering":
        raise InputError(f"rig {rig!r}: only the isolated steering rig ('steering') is "
                         "evaluated so far")
    cache = EvaluationCache() if cache is None else cache
    fm = vehicle.friction.model if friction is None else friction
    k = (cache.vehicle_key(vehicle), fm, rig, float(force_n))
    if k not in cache.rig:
        if fm == "iwan":
            if vehicle.friction.iwan.location != "mesh":
                raise InputError("friction.iwan.location: the rig's describing-function "
                                 "resonance supports 'mesh' only")
            f = float(df_resonance_hz(vehicle, [float(force_n)], peak=RIG_PEAK)[0])
            if not math.isfinite(f):
                raise SimulationError(f"steering rig at {force_n:.3g} N: no describing-"
                                      "function solution on the amplitude grid")
        else:
            f = float(linear_resonance_hz(vehicle, friction_model=fm,
                                          force_amplitude_n=float(force_n)))
        cache.stats["rig_evaluations"] += 1
        cache.rig[k] = f
    return cache.rig[k]


# ------------------------------------------------------------------ facts
def _setup(vehicle, model, friction, condition, cache):
    from nibble_drake.analysis.linear.vehicle import response as vr

    if model not in vr.MODELS:
        raise InputError(f"model: expected one of {', '.join(vr.MODELS)}, got {model!r}")
    cache = EvaluationCache() if cache is None else cache
    fm = vehicle.friction.model if friction is None else friction
    return _Setup(vehicle=vehicle, key=cache.vehicle_key(vehicle), model=model, friction=fm,
                  condition=condition, cache=cache)


def _quantity_si(vehicle, fact, cache, model, friction):
    """(SI value of the fact's quantity on ``vehicle``, details dict)."""
    if fact.kind == "rig_resonance":
        f = rig_resonance_hz(vehicle, fact.force_n, friction=friction, rig=fact.rig,
                             cache=cache)
        return f, {"force_N": fact.force_n, "path": "steering rig, describing function"
                   if (friction or vehicle.friction.model) == "iwan" else
                   "steering rig, linearised"}
    if fact.kind == "critical_speed":
        c = critical_speed(vehicle, fact.imbalance_g, speed_range_mph=fact.speed_range_mph,
                           model=model, friction=friction, condition=fact.road_condition,
                           cache=cache)
        value = {"speed": units.mph_to_mps(c["critical_speed_mph"]),
                 "frequency": c["frequency_hz"],
                 "level": units.deg_to_rad(c["peak_dps2"])}[fact.quantity]
        return value, {k: c[k] for k in ("critical_speed_mph", "peak_dps2", "frequency_hz",
                                           "on_edge", "stable", "window_mph")}
    s = _setup(vehicle, model, friction, fact.road_condition, cache)
    if fact.kind == "ratio":
        num, den = _channel_si(s, fact, fact.numerator), _channel_si(s, fact, fact.denominator)
        if den == 0:
            raise SimulationError(f"fact {fact.name!r}: {fact.denominator} is 0 in the model")
        return num / den, {"numerator_si": num, "denominator_si": den}
    value = _channel_si(s, fact, fact.channel)
    details = {"channel": fact.channel}
    if fact.gauge:
        value *= vehicle.sensors.strain_gauge_gain
        details["strain_gauge_gain"] = vehicle.sensors.strain_gauge_gain
    r, _, _ = _order1(s, fact.speed_mph, fact.imbalance_g)
    details["growth_rate_per_s"] = r.growth_rate()
    details["stable"] = bool(details["growth_rate_per_s"] < 1e-6)
    return value, details


def changed_vehicle(vehicle, variation):
    """The vehicle with ``variation.parameter`` scaled by ``variation.scale`` (a derived
    factor such as ``friction.iwan.stiffness_scale`` set to the scale)."""
    from nibble_drake.analysis.studies.vehicle_sensitivity import (
        DERIVED,
        parameter_value,
        vehicle_with,
    )

    name, scale = variation.parameter, float(variation.scale)
    if name in DERIVED:
        return vehicle_with(vehicle, {name: scale})
    return vehicle_with(vehicle, {name: parameter_value(vehicle, name) * scale})


def _evaluate(vehicle, fact, cache, model, friction):
    """(value in the fact's unit, details)."""
    if fact.variation is None:
        q, details = _quantity_si(vehicle, fact, cache, model, friction)
        return fact.from_si(q), details
    base = fact.base()
    q0, d0 = _quantity_si(vehicle, base, cache, model, friction)
    q1, d1 = _quantity_si(changed_vehicle(vehicle, fact.variation), base, cache, model,
                          friction)
    if fact.change == "relative":
        if q0 == 0:
            raise SimulationError(f"fact {fact.name!r}: the unchanged quantity is 0")
        value = q1 / q0 - 1.0
    else:
        value = fact.from_si(q1 - q0)
    return value, {"unchanged_si": q0, "changed_si": q1, "unchanged": d0, "changed": d1}


def evaluate_fact(vehicle, fact, *, cache=None, model=DEFAULT_MODEL, friction=None):
    """The model's value of ``fact`` on ``vehicle``, in the fact's unit (fast paths only).

    Args:
        fact: a :class:`~nibble_drake.analysis.calibration.facts.Fact`.
        cache: an :class:`EvaluationCache` to share across calls (a new one if None).
        model: ``axle`` (default, the tested configuration) or ``corner``, for the road facts.
        friction: iwan|thesis|linear (default the vehicle's ``friction.model``).

    For a variation fact the value is the change (relative, or a difference in the fact's
    unit); compare it with :meth:`Fact.agrees` for a qualitative one.
    """
    cache = EvaluationCache() if cache is None else cache
    return float(_evaluate(vehicle, fact, cache, model, friction)[0])


def evaluate_facts(vehicle, facts, *, cache=None, model=DEFAULT_MODEL, friction=None):
    """Every fact's model value beside its stated value (the calibration's before/after).

    Returns:
        list of dicts, one per fact in order: ``name``, ``kind``, ``unit``, ``status``,
        ``holdout``, ``value`` / ``uncertainty`` (the fact's; None if qualitative),
        ``expect`` / ``threshold``, ``model`` (the model's value, None on failure),
        ``residual`` ((model - value) / uncertainty), ``agrees`` (qualitative facts),
        ``seconds`` (wall time of this fact, cache shared), ``details`` and ``error``
        (the message when the evaluation failed, else None).
    """
    cache = EvaluationCache() if cache is None else cache
    rows = []
    for fact in facts:
        start = time.perf_counter()
        value, details, error = None, {}, None
        try:
            value, details = _evaluate(vehicle, fact, cache, model, friction)
            value = float(value)
        except (SimulationError, InputError) as e:
            error = str(e)
        rows.append({"name": fact.name, "kind": fact.kind, "unit": fact.unit,
                     "status": fact.status, "holdout": fact.holdout, "value": fact.value,
                     "uncertainty": fact.uncertainty, "expect": fact.expect,
                     "threshold": fact.threshold, "model": value,
                     "residual": fact.residual(value), "agrees": fact.agrees(value),
                     "seconds": time.perf_counter() - start, "details": details,
                     "error": error})
    return rows
