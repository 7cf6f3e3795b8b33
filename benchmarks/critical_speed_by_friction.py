"""Critical speed by friction model: harmonic-balance sweeps and operating-state Campbell.

Run from the repository root (about 1-3 min; no time-domain run):

    python benchmarks/critical_speed_by_friction.py [--models axle,corner]
        [--frictions thesis,iwan,linear] [--speeds-mph 60:85:1] [--imbalance-g 28]

For each model and friction model: the order-1 steering-wheel acceleration over the speeds
(``order1_response(method="periodic")``, the numbers of ``nibble-drake sweep --method
periodic``), its peak (the critical speed), the value and the tie-rod force at 75 mph, the
net rack force F_TR and eq. 5.6's f_n(F_TR) at each speed, the harmonic-balance roots (the
thesis element), and the order-1 crossings of the modes with the friction at each speed's
own amplitude (as ``nibble-drake campbell --friction-state operating``). One linearisation
per speed serves all friction models (``VehicleLinearModel.with_friction_model``).
Prints one JSON object (docs/analysis.md, "Critical speed by friction model").
"""

import argparse
import dataclasses as dc
import json
import sys

import numpy as np

from nibble_drake import units
from nibble_drake.analysis.linear import campbell, track_modes
from nibble_drake.analysis.linear import vehicle as vl
from nibble_drake.commands.common import parse_grid
from nibble_drake.systems.friction import empirical_resonance_hz
from nibble_drake.vehicle import load_vehicle


def measure(vehicle, model, frictions, speeds_mph):
    th = vehicle.friction.thesis
    rows = {fm: [] for fm in frictions}
    sets = {fm: [] for fm in frictions}
    wheel, coords = [], None
    for mph in speeds_mph:
        base = vl.linearize_vehicle(vehicle, model=model, speed=units.mph_to_mps(mph),
                                    friction_model="linear")
        u = vl.excitation_vector(base, {s: getattr(vehicle.operating, s) for s in base.sides})
        wheel.append(base.wheel_hz)
        coords = base.position_indices
        for fm in frictions:
            m = base.with_friction_model(fm)
            r = vl.order1_response(vehicle, model=model, speed=base.speed, method="periodic",
                                   friction_model=fm, linear_model=m)
            op, _ = vl.solve_friction_amplitudes(m, u, m.wheel_hz)
            sets[fm].append(op.modes().physical())
            rows[fm].append({
                "speed_mph": float(mph), "wheel_hz": base.wheel_hz,
                "sw_accel_order1_dps2": r["sw_accel_order1_dps2"],
                "tie_rod_force_order1_N": r["tie_rod_force_order1_N"],
                "rack_force_order1_N": r["rack_force_order1_N"],
                "eq56_resonance_at_rack_force_hz": float(
                    empirical_resonance_hz(r["rack_force_order1_N"], th)),
                "thesis_mesh": r.get("thesis_mesh"),
                "roots_N": r.get("harmonic_balance", {}).get("roots")})
        sys.stderr.write(f"{model} {mph:g} mph\n")
    out = {}
    for fm in frictions:
        first = sets[fm][0]
        tracks = {}
        for m in first:
            name = m.label if m.label not in tracks else f"{m.label} ({m.frequency_hz:.1f} Hz)"
            tracks[name] = track_modes(sets[fm], first.index(m), coordinates=coords)
        cr = campbell({n: t.frequencies_hz for n, t in tracks.items()}, np.asarray(speeds_mph),
                      np.asarray(wheel), orders=(1,))
        peak = max(rows[fm], key=lambda e: e["sw_accel_order1_dps2"])
        at75 = [e for e in rows[fm] if e["speed_mph"] == 75.0]
        out[fm] = {
            "critical_speed_mph": peak["speed_mph"], "peak_dps2": peak["sw_accel_order1_dps2"],
            "at_75_mph": at75[0] if at75 else None, "sweep": rows[fm],
            "crossings": [{"mode": c.mode, "speed_mph": c.speed, "frequency_hz": c.frequency_hz,
                           "label_at_crossing": tracks[c.mode].labels[int(np.argmin(np.abs(
                               np.asarray(speeds_mph) - c.speed)))]} for c in cr]}
    return out


def study_arguments(argv, *, description, frictions, speeds_mph, extra=()):
    """Parse the studies' common options; returns (args, vehicle with the left-rim weight,
    speeds in mph, friction model names). ``extra``: (flag, default) pairs to add."""
    p = argparse.ArgumentParser(description=description)
    for flag, default in extra:
        p.add_argument(flag, default=default)
    p.add_argument("--frictions", default=frictions)
    p.add_argument("--speeds-mph", default=speeds_mph)
    p.add_argument("--imbalance-g", type=float, default=28.0)
    args = p.parse_args(argv)
    vehicle = load_vehicle()
    op = vehicle.operating
    vehicle = dc.replace(vehicle, operating=dc.replace(
        op, left=dc.replace(op.left, rim_mass=units.g_to_kg(args.imbalance_g))))
    speeds = [float(s) for s in parse_grid(args.speeds_mph, "--speeds-mph", positive=True)]
    return args, vehicle, speeds, args.frictions.split(",")


def main(argv=None):
    args, vehicle, speeds, frictions = study_arguments(
        argv, description=__doc__, frictions="thesis,iwan,linear", speeds_mph="60:85:1",
        extra=[("--models", "axle,corner")])
    result = {m: measure(vehicle, m, frictions, speeds) for m in args.models.split(",")}
    print(json.dumps({"imbalance_g": args.imbalance_g, "speeds_mph": speeds,
                      "results": result}, default=float))


if __name__ == "__main__":
    main()
