"""The forward model for parameter effects (issue 17): fast re-linearisation on a grid.

:class:`ParamForwardModel` is the :class:`~nibble_drake.analysis.gap.model.forward.ForwardModel`
with two additions the ``param:NAME`` effects (param_effects.py) need to stay fast:

* **one linearisation per changed vehicle and condition**: the front axle's rolling
  linearisation does not depend on speed (checked once on the nominal: A, B, C, D at 50
  and 80 mph equal to 1e-10), so a changed vehicle's cores at every speed are one
  linearisation re-labelled (``linear.vehicle.response.at_speed``);
* **state-space interpolation** between grid nodes (``interpolation = "matrices"``): the
  vlm base matrices ``A, B, C, D`` at the four nodes around the value, combined with the
  Lagrange weights of a cubic in ``ln(value)``; the friction contacts are the nearest
  node's and their operating state is re-solved on the interpolated state space (as for
  any core). A resonance moving through the band stays a moving resonance (interpolating
  the predicted phasors instead was 35-60 % off near the toe mode's crossing; the state
  space 4e-4, tests/test_gap_params.py). Modal runs on the one-corner rigs and friction
  parameters (whose contacts change with the value) interpolate the predicted phasors
  cubically (``"cubic"``).

A nominal prediction (no parameter effect) is exactly the base class's.
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake.analysis.gap.model.forward import SPEED_STEP_MPH, ForwardModel, rig_of
from nibble_drake.units import MPH_TO_MPS

__all__ = ["ParamForwardModel"]


class ParamForwardModel(ForwardModel):
    """ForwardModel with shared-speed linearisations and state-space grid interpolation."""

    def __init__(self, vehicle, **kwargs):
        super().__init__(vehicle, **kwargs)
        self._init_param()

    def _init_param(self):
        self._speed_independent = {}
        self._interp_cores = {}
        self._pending = None  # the next core() call's interpolated core (matrices mode)

    @classmethod
    def wrap(cls, forward):
        """``forward`` as a ParamForwardModel sharing its caches (itself when it is one)."""
        if isinstance(forward, cls):
            return forward
        new = cls.__new__(cls)
        new.__dict__.update(forward.__dict__)  # the same linearisation cache (by vehicle)
        new._op_cache, new._frf_cache = {}, {}  # keyed by core ids: its own (cores freed)
        new._init_param()
        return new

    # ------------------------------------------------------------------ cores
    def core(self, speed_mph, condition, vehicle=None, *, rig=None):
        if self._pending is not None:
            pending, self._pending = self._pending, None
            return pending(speed_mph, condition, rig)
        return self.node_core(speed_mph, condition, vehicle, rig=rig)

    def node_core(self, speed_mph, condition, vehicle=None, *, rig=None):
        """The cached core of ``vehicle`` (a changed vehicle's rolling cores from one
        linearisation per condition when the nominal's are speed independent)."""
        vehicle = self.vehicle if vehicle is None else vehicle
        if condition == "modal" or vehicle is self.vehicle or \
                not self.speed_independent(condition):
            return super().core(speed_mph, condition, vehicle, rig=rig)
        key_speed = round(speed_mph / SPEED_STEP_MPH) * SPEED_STEP_MPH
        key = (repr(vehicle), condition, key_speed)
        if key not in self._cache:
            from nibble_drake.analysis.linear.vehicle.response import at_speed

            skey = (repr(vehicle), condition, "shared")
            base = self._cache.get(skey)
            if base is None:
                base = self._cache[skey] = super().core(key_speed, condition, vehicle)
            speed = key_speed * MPH_TO_MPS
            vlm = None if base.vlm is None else at_speed(base.vlm, vehicle, speed)
            self._cache[key] = dc.replace(base, speed=speed, vlm=vlm)
        return self._cache[key]

    def speed_independent(self, condition):
        """True when the nominal's rolling linearisation (road/shop) is the same at 50 and
        80 mph (A, B, C, D to 1e-10 of their largest entry)."""
        hit = self._speed_independent.get(condition)
        if hit is None:
            a, b = (super(ParamForwardModel, self).core(s, condition) for s in (50.0, 80.0))
            hit = all(x.shape == y.shape and float(np.max(np.abs(x - y), initial=0.0))
                      <= 1e-10 * max(float(np.max(np.abs(x), initial=0.0)), 1e-300)
                      for x, y in ((a.A, b.A), (a.B, b.B), (a.C, b.C), (a.D, b.D)))
            self._speed_independent[condition] = hit
        return hit

    # ---------------------------------------------------------- interpolation
    def _interpolated(self, run, effects, i, channels, core_hook, ref, parts,
                      friction_offset=None):
        eff, values = effects[i]
        mode = getattr(eff, "interpolation", "linear")
        param, nodes = eff.grid
        if mode == "linear" or len(nodes) < 4:
            return super()._interpolated(run, effects, i, channels, core_hook, ref, parts,
                                         friction_offset)
        v = float(np.clip(values[param], nodes[0], nodes[-1]))
        kw = {"channels": channels, "core_hook": core_hook, "reference": ref, "parts": parts,
              "friction_offset": friction_offset}

        def at(node, **extra):
            node_values = {**values, param: node, "_node": True}
            eff_list = effects[:i] + [(eff, node_values)] + effects[i + 1:]
            self._pending = extra.get("pending")
            try:
                return self.predict(run, effects=eff_list, **kw)
            finally:
                self._pending = None

        hit = [nd for nd in nodes if abs(math.log(v / nd)) < 1e-12]
        if hit:
            return at(hit[0])
        j = int(np.clip(np.searchsorted(nodes, v) - 1, 0, len(nodes) - 2))
        k = int(np.clip(j - 1, 0, len(nodes) - 4))
        four = nodes[k:k + 4]
        xs = [math.log(nd) for nd in four]
        x = math.log(v)
        weights = [math.prod((x - xs[m]) / (xs[n] - xs[m]) for m in range(4) if m != n)
                   for n in range(4)]
        near = four[int(np.argmax(weights))]
        if mode == "matrices" and (run.test != "modal" or rig_of(run) == "axle"):
            return at(near, pending=self._core_at(effects, i, four, weights, v, run))
        preds = [at(nd) for nd in four]
        if parts:
            return {p: _weighted([q[p] for q in preds], weights) for p in preds[0]}
        return _weighted(preds, weights)

    def _core_at(self, effects, i, nodes, weights, value, run=None):
        """``(speed_mph, condition, rig) -> core``: effect i's interpolated state space (of
        the vehicle at ``run``'s tire pressures, :meth:`run_vehicle`)."""
        eff, values = effects[i]
        param = eff.grid[0]
        vehicle = self.vehicle if run is None else self.run_vehicle(run)
        for e, vals in effects[:i]:
            vehicle = e.vehicle(vehicle, vals)
        vkey = repr(vehicle)

        def core_at(speed_mph, condition, rig):
            key_speed = round(speed_mph / SPEED_STEP_MPH) * SPEED_STEP_MPH
            key = (eff.name, value, vkey, condition, rig, key_speed)
            hit = self._interp_cores.get(key)
            if hit is None:
                cores = [self.node_core(speed_mph, condition,
                                        eff.vehicle(vehicle, {**values, param: nd}), rig=rig)
                         for nd in nodes]
                hit = _interp_core(cores, weights)
                if len(self._interp_cores) > 4000:
                    # the caches keyed by core ids go too (ids are reused once freed)
                    self._interp_cores.clear()
                    self._op_cache.clear()
                    self._frf_cache.clear()
                self._interp_cores[key] = hit
            return hit

        return core_at


def _interp_core(cores, weights):
    """The core whose vlm base matrices are ``sum weights[n] * cores[n]``'s (the contacts,
    vehicle and layout of the node with the largest weight; that node itself when the
    nodes' layouts differ)."""
    near = cores[int(np.argmax(weights))]
    if near.vlm is None or any(c.vlm is None or c.states != near.states
                               or c.vlm.base.A.shape != near.vlm.base.A.shape for c in cores):
        return near  # layouts differ (never seen): the nearest node
    mats = [sum(w * getattr(c.vlm.base, m) for c, w in zip(cores, weights, strict=True))
            for m in "ABCD"]
    vlm = dc.replace(near.vlm, base=dc.replace(near.vlm.base, A=mats[0], B=mats[1],
                                               C=mats[2], D=mats[3]))
    return dc.replace(near.from_vlm(*mats), vlm=vlm, amplitudes=None)


def _weighted(preds, weights):
    """``sum_n weights[n] * preds[n]`` per channel and order."""
    first = preds[0]
    return {c: {k: sum(w * p[c][k] for p, w in zip(preds, weights, strict=True))
                for k in first[c]} for c in first}
