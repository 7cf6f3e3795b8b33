"""Time-domain resonance of the steering rig per force level (the softening backbone).

"Resonance" is what the modal test reads off the steering wheel: the frequency of the
largest steady first-harmonic steering-wheel angular-acceleration amplitude at a constant
shaker force amplitude. The phase resonance (wheel angle lagging the force by 90 deg) is
reported beside it.

Method per force level: a bracket centred on an estimate (describing function for iwan,
the linearised rig otherwise), an upward warm-started time-domain sweep on a 0.3 Hz grid
(extended if the peak sits at an end), then two more time-domain points at +-0.1 Hz about
the parabolic peak and a final parabola through the three best points.
"""

import math

import numpy as np

from nibble_drake.diagrams.steering_rig import (
    CHANNELS,
    RigSimulator,
    SweepSettings,
    build_steering_rig,
    linear_resonance_hz,
    peak_of,
    phase_resonance_hz,
)
from nibble_drake.systems.friction import empirical_resonance_hz

METHOD = ("time domain, warm-started sweep on a 0.3 Hz grid about a describing-function / "
          "linear estimate, refined by two points at +-0.1 Hz and a parabola through the "
          "three largest SW-acceleration amplitudes")


def estimate_resonance_hz(vehicle, force_n, *, friction_model):
    """A cheap estimate to bracket the time-domain search (Hz)."""
    if friction_model == "iwan" and vehicle.friction.iwan.location == "mesh":
        from nibble_drake.analysis.identification.rig_response import df_resonance_hz

        f = float(df_resonance_hz(vehicle, [force_n])[0])
        if math.isfinite(f):
            return f
    return linear_resonance_hz(vehicle, friction_model=friction_model,
                               force_amplitude_n=force_n)


class _Measurer:
    """Time-domain amplitudes at arbitrary frequencies, warm-started, cached."""

    def __init__(self, vehicle, force_n, friction_model, settings, start_hz):
        rig = build_steering_rig(vehicle, friction_model=friction_model,
                                 force_amplitude_n=force_n, frequency_hz=start_hz,
                                 leaf=(settings or SweepSettings()).leaf)
        self.sim = RigSimulator(rig, settings, vehicle=vehicle, force_amplitude_n=force_n)
        self.force_n = force_n
        self.points = {}

    def __call__(self, f):
        f = round(float(f), 6)
        if f not in self.points:
            r = self.sim.measure(f, self.force_n)
            ph = r["phase_rad"] - r["phase_rad"][CHANNELS.index("shaker_force")]
            self.points[f] = (r["amplitude"], np.angle(np.exp(1j * ph)), r["settled"])
        return self.points[f][0][0]

    def table(self):
        fs = np.array(sorted(self.points))
        amp = np.array([self.points[f][0][0] for f in fs])
        angle_phase = np.array([self.points[f][1][CHANNELS.index("sw_angle")] for f in fs])
        settled = all(self.points[f][2] for f in fs)
        return fs, amp, angle_phase, settled


def time_domain_resonance(vehicle, force_n, *, friction_model=None, settings=None,
                          step_hz=0.3, half_points=3, center_hz=None):
    """Resonance (Hz) of the rig at one shaker force amplitude (N), from the time domain.

    Returns:
        dict: "resonance_hz", "peak_sw_accel" (rad/s^2), "phase_resonance_hz" (or None),
        "frequencies_hz" and "sw_accel_amplitude" (the points simulated), "settled".
    """
    model = vehicle.friction.model if friction_model is None else friction_model
    c = estimate_resonance_hz(vehicle, force_n, friction_model=model) if center_hz is None \
        else float(center_hz)
    grid = c + step_hz * np.arange(-half_points, half_points + 1)
    grid = grid[grid > 1.0]
    m = _Measurer(vehicle, force_n, model, settings or SweepSettings(), float(grid[0]))
    for f in grid:
        m(f)
    for _ in range(6):  # extend while the peak sits at an end of the bracket
        fs, amp, _, _ = m.table()
        i = int(np.argmax(amp))
        if i == fs.size - 1:
            m(fs[-1] + step_hz)
        elif i == 0 and fs[0] - step_hz > 1.0:
            # A downward step: restart the warm start from the new low end.
            m(fs[0] - step_hz)
        else:
            break
    fs, amp, _, _ = m.table()
    f_peak, _ = peak_of(fs, amp)
    for f in (f_peak - step_hz / 3, f_peak + step_hz / 3):
        m(f)
    fs, amp, angle_phase, settled = m.table()
    best = np.argsort(amp)[-3:]
    f_peak, a_peak = peak_of(fs[np.sort(best)], amp[np.sort(best)]) if _ordered(best) \
        else peak_of(fs, amp)
    return {
        "resonance_hz": f_peak,
        "peak_sw_accel": a_peak,
        "phase_resonance_hz": phase_resonance_hz(fs, angle_phase),
        "frequencies_hz": fs,
        "sw_accel_amplitude": amp,
        "settled": settled,
    }


def _ordered(idx):
    s = np.sort(idx)
    return s.size == 3 and s[2] - s[0] == 2


def backbone(vehicle, forces_n, *, friction_model=None, settings=None, jobs=1, progress=None):
    """Time-domain resonance per force level and eq. 5.6 beside it; ``progress()``
    (optional) is called after each force level.

    Returns:
        dict with arrays "resonance_hz", "empirical_hz", "phase_resonance_hz",
        "peak_sw_accel" (rad/s^2) and "settled", one entry per force (N).
    """
    forces = [float(f) for f in np.atleast_1d(forces_n)]
    args = [(vehicle, f, friction_model, settings) for f in forces]
    if jobs > 1 and len(forces) > 1:
        from concurrent.futures import ProcessPoolExecutor

        results = []
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            for r in ex.map(_one, args):  # in order: a level done when the map yields it
                results.append(r)
                if progress is not None:
                    progress()
    else:
        results = []
        for a in args:
            results.append(_one(a))
            if progress is not None:
                progress()
    emp = empirical_resonance_hz(np.array(forces), vehicle.friction.thesis)
    return {
        "resonance_hz": np.array([r["resonance_hz"] for r in results]),
        "empirical_hz": emp,
        "phase_resonance_hz": [r["phase_resonance_hz"] for r in results],
        "peak_sw_accel": np.array([r["peak_sw_accel"] for r in results]),
        "settled": [bool(r["settled"]) for r in results],
        "points": results,
    }


def _one(a):
    vehicle, f, model, settings = a
    return time_domain_resonance(vehicle, f, friction_model=model, settings=settings)
