"""Speed-up of the harmonic-balance order-1 response over the time domain.

Run from the repository root (takes several minutes: one 4 s time-domain run per speed):

    /work/venv/bin/python benchmarks/bench_vehicle_periodic.py --speeds-mph 75 [--model corner]

Prints one JSON object: per speed the order-1 steering-wheel acceleration and tie-rod
force of ``simulate_vehicle`` (4 s, radau3, iwan friction) and of
``order1_response(method="periodic")``, their relative difference, wall times and the
speed-up (target >= 20).
"""

import argparse
import json
import sys
import time

from nibble_drake import units
from nibble_drake.analysis.linear.vehicle import order1_response
from nibble_drake.analysis.time_domain.vehicle_run import simulate_vehicle
from nibble_drake.vehicle import load_vehicle


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--speeds-mph", default="75")
    p.add_argument("--model", default="corner", choices=["corner", "axle"])
    p.add_argument("--friction", default="iwan", choices=["iwan", "thesis", "linear"])
    args = p.parse_args(argv)
    vehicle = load_vehicle()
    rows = []
    for mph in [float(s) for s in args.speeds_mph.split(",")]:
        v = units.mph_to_mps(mph)
        t0 = time.perf_counter()
        per = order1_response(vehicle, model=args.model, speed=v, method="periodic",
                              friction_model=args.friction)
        t_per = time.perf_counter() - t0
        sys.stderr.write(f"{mph:g} mph: periodic {t_per:.2f} s; time domain ...\n")
        t0 = time.perf_counter()
        run = simulate_vehicle(vehicle, model=args.model, speed=v, friction=args.friction,
                               duration=4.0)
        t_time = time.perf_counter() - t0
        s = run.summary
        rows.append({
            "speed_mph": mph,
            "time_sw_accel_order1_dps2": s["sw_accel_order1_dps2"],
            "periodic_sw_accel_order1_dps2": per["sw_accel_order1_dps2"],
            "sw_accel_rel_diff": per["sw_accel_order1_dps2"] / s["sw_accel_order1_dps2"] - 1,
            "time_tie_rod_force_order1_N": s["tie_rod_force_order1_N"],
            "periodic_tie_rod_force_order1_N": per["tie_rod_force_order1_N"],
            "time_wall_s": t_time, "periodic_wall_s": t_per, "speed_up": t_time / t_per,
        })
    print(json.dumps({"model": args.model, "friction": args.friction, "rows": rows}))


if __name__ == "__main__":
    main()
