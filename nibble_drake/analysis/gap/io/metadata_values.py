"""Values of a run's JSON metadata: checked numbers and objects, and the modal shaker.

:func:`number_in` and :func:`mapping_in` check one value of the metadata and raise
:class:`~nibble_drake.analysis.gap.io.channels.RunFileError` naming the file and the key;
:class:`Shaker` is a modal test's excitation as performed (force, frequency, and the side
of the tie rod the shaker drives, docs/measured-data.md section 2) and
:func:`parse_shaker` reads it from the ``shaker`` key.
"""

import dataclasses as dc
import json
import math

from nibble_drake.analysis.gap.io.channels import RunFileError
from nibble_drake.units import kpa_to_pa, pa_to_kpa

__all__ = ["PRESSURE_KPA_RANGE", "SHAKER_SIDES", "Shaker", "mapping_in", "number_in",
           "parse_shaker", "parse_tire_pressure", "tire_pressure_metadata"]

SHAKER_SIDES = ("right", "left")
"""The tie rod a modal test's shaker drives (``shaker.side``); ``"right"`` by default, as
the format had before the key existed."""


@dc.dataclass
class Shaker:
    """Modal-test excitation: sine force amplitude (N), frequency (Hz) and the side of the
    tie rod whose outer end the shaker drives (``"right"`` or ``"left"``; the shaker's rod
    is off its knuckle on the ``steering`` and ``vehicle_one_knuckle`` rigs, and its gauge
    reads the shaker force)."""

    force_amplitude_N: float  # N, zero-to-peak (the format key keeps the unit N)
    frequency_hz: float  # Hz
    side: str = "right"

    def metadata(self):
        """The ``shaker`` object of the JSON metadata (``side`` written when not the
        default, so files of right-side tests stay as they were)."""
        meta = {"force_amplitude_N": float(self.force_amplitude_N),
                "frequency_hz": float(self.frequency_hz)}
        if self.side != SHAKER_SIDES[0]:
            meta["side"] = self.side
        return meta


def number_in(value, where, src, *, positive=False, nonnegative=False):
    """``value`` (metadata key ``where`` of file ``src``) as a finite float; RunFileError
    when it is not a number (a numeric string is accepted), not finite, or not > 0
    (``positive``) / >= 0 (``nonnegative``)."""
    bad = f"{src}: {where}: expected a number, got {json.dumps(value)[:40]}"
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise RunFileError(bad)
    try:
        x = float(value)
    except (ValueError, OverflowError):
        raise RunFileError(bad) from None
    if not math.isfinite(x):
        raise RunFileError(f"{src}: {where}: expected a finite number, got {value}")
    if positive and x <= 0:
        raise RunFileError(f"{src}: {where}: expected a value > 0, got {value}")
    if nonnegative and x < 0:
        raise RunFileError(f"{src}: {where}: expected a value >= 0, got {value}")
    return x


def mapping_in(value, where, src):
    """``value`` (metadata key ``where`` of file ``src``) when it is a JSON object, else
    RunFileError."""
    if not isinstance(value, dict):
        raise RunFileError(f"{src}: {where}: expected a JSON object, got "
                           f"{type(value).__name__}")
    return value


def parse_shaker(raw, test, src, warnings):
    """The ``shaker`` key as a :class:`Shaker` (N, Hz; required for a modal test) or None;
    an unknown key inside it is a warning appended to ``warnings``."""
    raw_shaker = raw.get("shaker")
    if test == "modal" and raw_shaker is None:
        raise RunFileError(f"{src}: missing key 'shaker' (required for a modal test: "
                           "{\"force_amplitude_N\", \"frequency_hz\"})")
    if raw_shaker is None:
        return None
    raw_shaker = mapping_in(raw_shaker, "shaker", src)
    for key in ("force_amplitude_N", "frequency_hz"):
        if key not in raw_shaker:
            raise RunFileError(f"{src}: shaker: missing key '{key}'")
    for key in sorted(set(raw_shaker) - {"force_amplitude_N", "frequency_hz", "side"}):
        warnings.append(f"shaker: ignored unknown key '{key}'")
    side = raw_shaker.get("side", SHAKER_SIDES[0])
    if not isinstance(side, str) or side.strip().lower() not in SHAKER_SIDES:
        raise RunFileError(f"{src}: shaker.side: expected \"left\" or \"right\" (the tie rod "
                           f"the shaker drives), got {json.dumps(side)[:40]}")
    return Shaker(number_in(raw_shaker["force_amplitude_N"], "shaker.force_amplitude_N", src,
                            positive=True),
                  number_in(raw_shaker["frequency_hz"], "shaker.frequency_hz", src,
                            positive=True),
                  side.strip().lower())


PRESSURE_KPA_RANGE = (50.0, 1500.0)
"""kPa: the tire pressures a run's ``tire_pressure_kpa`` may state (the bounds of a vehicle
file's ``tire.reference_pressure``; the vehicle's own range, 0.3-2 x its reference, is
checked where the pressure is used, by the forward model)."""


def parse_tire_pressure(raw, test, src):
    """The ``tire_pressure_kpa`` key (``{"left": kPa, "right": kPa}``, both sides; road and
    shop runs) as ``{"left": Pa, "right": Pa}``, or None when absent."""
    value = raw.get("tire_pressure_kpa")
    if value is None:
        return None
    if test == "modal":
        raise RunFileError(f"{src}: tire_pressure_kpa: only for a road or shop test (this run "
                           "is modal)")
    value = mapping_in(value, "tire_pressure_kpa", src)
    unknown = sorted(set(value) - {"left", "right"}, key=str)
    if unknown:
        raise RunFileError(f"{src}: tire_pressure_kpa: unknown key {unknown[0]!r} (expected "
                           "\"left\" and \"right\", kPa)")
    out = {}
    lo, hi = PRESSURE_KPA_RANGE
    for side in ("left", "right"):
        if side not in value:
            raise RunFileError(f"{src}: tire_pressure_kpa: missing key '{side}' (give both "
                               "front tires' pressures, kPa)")
        p = number_in(value[side], f"tire_pressure_kpa.{side}", src, positive=True)
        if not lo <= p <= hi:
            raise RunFileError(f"{src}: tire_pressure_kpa.{side}: expected {lo:g}-{hi:g} kPa, "
                               f"got {value[side]}")
        out[side] = kpa_to_pa(p)
    return out


def tire_pressure_metadata(pressure):
    """The ``tire_pressure_kpa`` object of the JSON metadata from ``{"left": Pa, "right":
    Pa}`` (kPa, rounded to 1e-6 kPa)."""
    return {side: round(pa_to_kpa(float(pressure[side])), 6) for side in ("left", "right")}
