"""Benchmark: wall time of a 12-run diagnosis from a cold start (issue 9: < 2 min, 2 cores).

    /work/venv/bin/python benchmarks/gap_diagnose.py [--effect NAME] [--seed S] [--screen-params]
        [--refit-friction]

(``--screen-params``: diagnose with the vehicle-parameter screen, issue 17; e.g.
``--effect param:suspension.tie_rod_stiffness=0.5 --seed 3 --screen-params``.)

Synthesises 12 runs (synth-measured), then times ``diagnose`` in a fresh
ForwardModel (every linearisation built inside the timed part). ``--refit-friction``:
truth and diagnosis with the friction re-solved at every trial (issue 17's criterion:
under 60 s).
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from nibble_drake.analysis.gap.checks.synth import synth_runs, write_synth  # noqa: E402
from nibble_drake.analysis.gap.fit.diagnose import diagnose  # noqa: E402
from nibble_drake.analysis.gap.io.runs import load_runs  # noqa: E402
from nibble_drake.analysis.gap.model.forward import ForwardModel  # noqa: E402
from nibble_drake.vehicle import load_vehicle  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--effect", default="steering_dissipation+strain_gauge_gain")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--screen-params", action="store_true")
    ap.add_argument("--refit-friction", action="store_true")
    args = ap.parse_args()
    vehicle = load_vehicle()
    runs, _ = synth_runs(effect=args.effect, seed=args.seed, runs="12", vehicle=vehicle,
                         forward=ForwardModel(vehicle, refit_friction=args.refit_friction))
    with tempfile.TemporaryDirectory() as tmp:
        write_synth(runs, {}, tmp)
        t0 = time.perf_counter()
        loaded = load_runs(tmp)
        res = diagnose(loaded, vehicle=vehicle, screen_params=args.screen_params,
                       forward=ForwardModel(vehicle, refit_friction=args.refit_friction))
        wall = time.perf_counter() - t0
    print(f"12-run diagnosis: {wall:.1f} s wall; effects {res['effects']}, "
          f"parameters {res['parameters']}, shrink {res['shrink_fraction']:.3f}")
    if args.screen_params:
        print("screen top 3: " + ", ".join(f"{r['name']} {r['score']:.3f} (x{r['scale']:g})"
                                           for r in res["parameter_screen"][:3]))


if __name__ == "__main__":
    main()
