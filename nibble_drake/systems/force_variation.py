"""Drive the vehicle with measured force variation instead of grams.

Tire engineers get High Speed Uniformity (HSU) machine results: first and
second wheel-order radial (R1H, R2H) and tangential (T1H, T2H) force
variation, amplitude and phase, measured on a fixed spindle at a reference
drum speed. :class:`ForceVariationSource_` is a drop-in for the tire system
(same ``hub_state`` input and ``hub_force`` output) that synthesises those
forces at the wheel's orders at any speed.

Speed scaling per source type (``source`` of each harmonic):

- ``imbalance``: amplitude ~ Omega^2 (centrifugal force of an unbalanced mass;
  exact for a rim weight on a fixed spindle, see the HSU-rig tests).
- ``runout`` and ``stiffness``: speed-independent. Run-out forces the contact
  patch geometrically (R1H ~ k_contact in series with the sidewall, times the
  run-out) and stiffness variation acts on the static deflection (R ~ dk d0 =
  eps W); neither involves an inertia term. The rigid-ring model shows how far
  that holds: with Table 3.2, 1 mm of run-out gives R1H = 99, 109, 125 N at
  20, 60, 100 mph (``tire-hsu --speeds-mph 20,60,100 --runout-mm 1``;
  viscoelastic stiffening of the sidewall), so a constant is a first
  approximation within ~25% over the highway range.
- ``fixed``: no scaling; the reference amplitude at every speed.

Phase: ``F = A cos(order * Omega t - phase)``, Omega t the wheel angle since the
reference mark passed the contact point. Directions: tangential = +x
(forward), radial = +z (up), forces on the hub.

File format (YAML or JSON), loaded by :func:`load_hsu_results`::

    reference_speed_kmh: 120        # or reference_speed_mph / reference_speed_mps
    r1h: {amplitude_N: 40.0, phase_deg: 0.0, source: runout}
    t1h: {amplitude_N: 25.0, phase_deg: 90.0, source: imbalance}
    r2h: {amplitude_N: 10.0, phase_deg: 30.0, source: stiffness}
    t2h: {amplitude_N: 5.0}         # phase 0, source fixed

Each of r1h, t1h, r2h, t2h is optional (absent = 0).
"""

import math
from pathlib import Path

import numpy as np
import yaml
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from nibble_drake.errors import InputError
from nibble_drake.params import ForceVariationHarmonic, HsuResults
from nibble_drake.units import DEG_TO_RAD, KMH_TO_MPS, MPH_TO_MPS

SOURCE_EXPONENTS = {"imbalance": 2.0, "runout": 0.0, "stiffness": 0.0, "fixed": 0.0}
"""Amplitude ~ (Omega / Omega_ref)^exponent, per source type."""

_KEYS = {"r1h": ("radial", 1), "t1h": ("tangential", 1),
         "r2h": ("radial", 2), "t2h": ("tangential", 2)}
_SPEED_KEYS = {"reference_speed_mps": 1.0, "reference_speed_kmh": KMH_TO_MPS,
               "reference_speed_mph": MPH_TO_MPS}
_HARMONIC_KEYS = ("amplitude_N", "phase_deg", "source")


def _number(value, where):
    if isinstance(value, bool) or not isinstance(value, int | float) \
            or not math.isfinite(float(value)):
        raise InputError(f"{where}: expected a finite number, got {value!r:.40}")
    return float(value)


def hsu_results_from_dict(data, source="HSU results"):
    """Parse the documented HSU mapping (units in the keys) into :class:`HsuResults` (SI).

    Raises:
        InputError: naming ``source`` and the key.
    """
    if not isinstance(data, dict):
        raise InputError(f"{source}: expected a mapping with reference_speed_* and "
                         f"r1h/t1h/r2h/t2h, got {type(data).__name__}")
    for key in data:
        if key not in _KEYS and key not in _SPEED_KEYS:
            raise InputError(f"{source}: {key}: unknown key (expected one of "
                             f"{', '.join(list(_SPEED_KEYS) + list(_KEYS))})")
    speeds = [k for k in _SPEED_KEYS if k in data]
    if len(speeds) != 1:
        raise InputError(f"{source}: expected exactly one of {', '.join(_SPEED_KEYS)}, "
                         f"got {len(speeds)}")
    speed = _number(data[speeds[0]], f"{source}: {speeds[0]}") * _SPEED_KEYS[speeds[0]]
    if speed <= 0:
        raise InputError(f"{source}: {speeds[0]}: expected a speed > 0")
    harmonics = []
    for key, (direction, order) in _KEYS.items():
        if key not in data:
            continue
        entry = data[key]
        where = f"{source}: {key}"
        if not isinstance(entry, dict):
            raise InputError(f"{where}: expected a mapping with amplitude_N, phase_deg, "
                             f"source, got {entry!r:.40}")
        for k in entry:
            if k not in _HARMONIC_KEYS:
                raise InputError(f"{where}.{k}: unknown key (expected one of "
                                 f"{', '.join(_HARMONIC_KEYS)})")
        if "amplitude_N" not in entry:
            raise InputError(f"{where}.amplitude_N: missing")
        amplitude = _number(entry["amplitude_N"], f"{where}.amplitude_N")
        if amplitude < 0:
            raise InputError(f"{where}.amplitude_N: expected >= 0, got {amplitude}")
        phase = _number(entry.get("phase_deg", 0.0), f"{where}.phase_deg") * DEG_TO_RAD
        kind = entry.get("source", "fixed")
        if kind not in SOURCE_EXPONENTS:
            raise InputError(f"{where}.source: expected one of "
                             f"{', '.join(SOURCE_EXPONENTS)}, got {kind!r}")
        harmonics.append(ForceVariationHarmonic(direction=direction, order=order,
                                                amplitude=amplitude, phase=phase,
                                                source=kind))
    return HsuResults(reference_speed=speed, harmonics=harmonics)


def load_hsu_results(path):
    """Load an HSU results file (YAML or JSON, format in the module docstring).

    Raises:
        InputError: naming the file and the key.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise InputError(f"{path}: cannot read HSU results file ({e.strerror})") from None
    try:
        data = yaml.safe_load(text)  # JSON is YAML
    except yaml.YAMLError as e:
        first = str(e).splitlines()[0] if str(e) else "parse error"
        raise InputError(f"{path}: not valid YAML/JSON ({first})") from None
    return hsu_results_from_dict(data, str(path))


def scaled_amplitude(harmonic, *, speed, reference_speed):
    """Amplitude (N) of one harmonic at ``speed`` (m/s), by its source's scaling."""
    p = SOURCE_EXPONENTS[harmonic.source]
    return harmonic.amplitude * (speed / reference_speed) ** p


@TemplateSystem.define("ForceVariationSource_")
def ForceVariationSource_(T):
    """Scalar-type family of the HSU force-variation source."""

    class Impl(LeafSystem_[T]):
        """Hub force synthesised from HSU results; a drop-in for the tire.

        Input: ``hub_state`` [x, z, xdot, zdot] (m, m/s), accepted and unused
        (the measured forces are blocked forces). Outputs (time only, no
        feedthrough): ``hub_force`` [Fx, Fz] (N, Fz includes ``static_load``),
        ``hub_spin_torque`` [0] (N m).

        Args:
            hsu: :class:`~nibble_drake.params.HsuResults`.
            speed: vehicle speed, m/s. rolling_radius: m (Omega = speed / R).
            static_load: N, added to Fz.
        """

        def _construct(self, hsu=None, speed=0.0, rolling_radius=0.38195, static_load=0.0,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            hsu = HsuResults() if hsu is None else hsu
            self._args = (hsu, speed, rolling_radius, static_load)
            self.omega = speed / rolling_radius
            self.static_load = float(static_load)
            self.terms = [(0 if h.direction == "tangential" else 1, h.order,
                           scaled_amplitude(h, speed=speed, reference_speed=hsu.reference_speed),
                           h.phase) for h in hsu.harmonics]
            self.DeclareVectorInputPort("hub_state", 4)
            self.DeclareVectorOutputPort("hub_force", 2, self._calc,
                                         prerequisites_of_calc={self.time_ticket()})
            self.DeclareVectorOutputPort(
                "hub_spin_torque", 1,
                lambda context, output: output.SetFromVector(np.zeros(1)),
                prerequisites_of_calc={self.nothing_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._args, converter=converter)

        def _calc(self, context, output):
            t = context.get_time()
            f = [0.0 * t, self.static_load + 0.0 * t]
            for axis, order, amplitude, phase in self.terms:
                f[axis] = f[axis] + amplitude * np.cos(order * self.omega * t - phase)
            output.SetFromVector(np.array(f))

    return Impl


ForceVariationSource = ForceVariationSource_[None]
"""The force-variation source for float."""
