"""The vehicle's Campbell diagram: its modes tracked over speed and their order crossings."""


import numpy as np

from nibble_drake import units
from nibble_drake.analysis.linear import (
    ModalResult,
    campbell,
    track_modes,
)
from nibble_drake.analysis.linear.vehicle.balance import operating_friction_model
from nibble_drake.analysis.linear.vehicle.linearize import linearize_vehicle
from nibble_drake.errors import InputError, SimulationError

# ------------------------------------------------------------------------ Campbell
STEERING_LABEL = "steering-wheel torsion"


def steering_mode(result: ModalResult, *, low_hz=5.0, high_hz=30.0):
    """The non-penalty mode labelled steering-wheel torsion (lowest in the band)."""
    for m in result.physical():
        if m.label == STEERING_LABEL and low_hz <= m.frequency_hz <= high_hz:
            return m
    raise SimulationError(f"no mode labelled '{STEERING_LABEL}' between {low_hz:g} and "
                          f"{high_hz:g} Hz")


def campbell_vehicle(vehicle, *, speeds, model="corner", friction="stuck", condition=None,
                     friction_model=None, orders=(1, 2), progress=None):
    """Mode frequencies against speed, tracked by MAC, and their order-line crossings.

    Args:
        speeds: m/s, increasing (at least two).
        friction: "stuck" or "operating" (the self-consistent amplitudes of the
            vehicle's operating nonuniformity at each speed).

    Each mode of the first speed is followed by MAC on the mass-carrying coordinates
    (:func:`~nibble_drake.analysis.linear.track_modes`) and named by its label there; the
    labels along a track can change where two modes veer and exchange character.

    Returns:
        dict with ``speeds_mps``, ``wheel_hz``, ``tracks`` (name ->
        :class:`~nibble_drake.analysis.linear.ModeTrack`), ``crossings`` (list of dicts
        with ``mode`` (the track's name), ``order``, ``speed_mph``, ``frequency_hz``,
        ``label_at_crossing``: the track's label at the nearest speed) and ``min_mac``.
    """
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or speeds.size < 2 or np.any(np.diff(speeds) <= 0):
        raise InputError("--speeds-mph: expected at least two increasing speeds")
    if friction not in ("stuck", "operating"):
        raise InputError(f"--friction-state: expected stuck or operating, got {friction!r}")
    sets, wheel = [], []
    coords = None
    for k, v in enumerate(speeds):
        if friction == "operating" and v > 0:
            vlm, _ = operating_friction_model(vehicle, model=model, speed=float(v),
                                              condition=condition,
                                              friction_model=friction_model)
        else:
            vlm = linearize_vehicle(vehicle, model=model, speed=float(v), condition=condition,
                                    friction_model=friction_model)
        res = vlm.modes()
        sets.append(res.physical())
        wheel.append(vlm.wheel_hz)
        coords = vlm.position_indices
        if progress is not None:
            progress(k + 1, speeds.size)
    tracks = {}
    first = sets[0]
    for m in first:
        name = m.label
        if name in tracks:
            name = f"{name} ({m.frequency_hz:.1f} Hz)"
        tr = track_modes(sets, first.index(m), coordinates=coords)
        tracks[name] = tr
    mode_freqs = {n: tr.frequencies_hz for n, tr in tracks.items()}
    crossings = campbell(mode_freqs, units.mps_to_mph(speeds), np.asarray(wheel),
                         orders=orders)
    return {
        "speeds_mps": speeds, "wheel_hz": np.asarray(wheel), "tracks": tracks,
        "crossings": [{"mode": c.mode, "order": c.order, "speed_mph": c.speed,
                       "frequency_hz": c.frequency_hz,
                       "label_at_crossing": tracks[c.mode].labels[int(np.argmin(np.abs(
                           units.mps_to_mph(speeds) - c.speed)))]} for c in crossings],
        "min_mac": {n: tr.min_mac for n, tr in tracks.items()},
    }
