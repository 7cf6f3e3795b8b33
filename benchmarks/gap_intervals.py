"""Coverage of the diagnosis' parameter intervals (``uncertainty.parameters_90``).

    .venv/bin/python benchmarks/gap_intervals.py [--seeds 11,12,13] [--runs 12]

For each truth (gauge gain, steering dissipation, driver's hands, misalignment) and seed:
synthesise the runs (synth-measured, with its nuisance scatter), diagnose them against the
truth's effect and one other, and count how often the 90 % interval of each of the truth's
parameters contains the true value. Prints one line per parameter and the count
(docs/gap.md, "Parameter intervals": 11 of 18 at seeds 11-13 on the default 12 runs).
"""

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from nibble_drake.analysis.gap.checks.synth import synth_runs  # noqa: E402
from nibble_drake.analysis.gap.fit.diagnose import diagnose  # noqa: E402
from nibble_drake.analysis.gap.model.forward import ForwardModel  # noqa: E402
from nibble_drake.vehicle import load_vehicle  # noqa: E402

TRUTHS = ("strain_gauge_gain", "steering_dissipation", "driver_hands", "misalignment")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="11,12,13")
    ap.add_argument("--runs", default="12")
    args = ap.parse_args()
    vehicle = load_vehicle()
    forward = ForwardModel(vehicle)
    hit = total = 0
    for effect in TRUTHS:
        other = "steering_dissipation" if effect == "strain_gauge_gain" else "strain_gauge_gain"
        for seed in (int(s) for s in args.seeds.split(",")):
            t0 = time.monotonic()
            runs, truth = synth_runs(effect=effect, seed=seed, runs=args.runs,
                                     vehicle=vehicle, forward=forward)
            r = diagnose(runs, vehicle=vehicle, forward=forward, effects=[effect, other])
            intervals = r["uncertainty"]["parameters_90"].get(effect, {})
            for p, value in truth["parameters"][effect].items():
                if p not in intervals:
                    continue
                lo, hi = intervals[p]
                total += 1
                hit += lo <= value <= hi
                print(f"{effect} seed {seed} named {'+'.join(r['effects'])}: {p} true {value:g} "
                      f"fitted {r['parameters'][effect][p]:.4g} 90 % [{lo:g}, {hi:g}] "
                      f"{'covered' if lo <= value <= hi else 'MISSED'} "
                      f"({time.monotonic() - t0:.0f} s)", flush=True)
    print(f"covered {hit} of {total}")


if __name__ == "__main__":
    main()
