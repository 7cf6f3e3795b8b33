"""Benchmark (issue 18): ``diagnose --suggest`` against random runs, and its wall time.

    .venv/bin/python benchmarks/gap_suggest.py [--cases 24] [--seed 18] [--workers 1]
    .venv/bin/python benchmarks/gap_suggest.py --timing-only

1. Acceptance (:func:`nibble_drake.analysis.gap.checks.plan_check.suggestion_check`): ambiguous
   cases (3 road runs of a withheld small library effect whose first diagnosis is wrong or
   unsure); 3 runs added by ``--suggest 3`` vs 3 drawn at random from the same test plan,
   both synthesised from the same truth and seed; both accuracies and the wall times.
2. The wall time ``--suggest 3`` adds to the 12-run thesis diagnosis
   (``synth-measured --effect steering_dissipation+strain_gauge_gain --seed 7``).
"""

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from nibble_drake.analysis.gap.checks.plan_check import suggestion_check  # noqa: E402
from nibble_drake.analysis.gap.checks.synth import synth_runs  # noqa: E402
from nibble_drake.analysis.gap.fit.diagnose import diagnosis_of  # noqa: E402
from nibble_drake.analysis.gap.plan.suggest import suggest_runs  # noqa: E402
from nibble_drake.vehicle import load_vehicle  # noqa: E402


def timing(vehicle):
    """Seconds (wall and CPU of this process) of the 12-run thesis diagnosis and of
    ``suggest_runs(.., 3)`` after it."""
    runs, _ = synth_runs(effect="steering_dissipation+strain_gauge_gain", seed=7, runs="12",
                         vehicle=vehicle)
    t0, c0 = time.perf_counter(), time.process_time()
    diagnosis = diagnosis_of(runs, vehicle=vehicle)
    res = diagnosis.result
    t1, c1 = time.perf_counter(), time.process_time()
    suggested, basis = suggest_runs(diagnosis, 3)
    t2, c2 = time.perf_counter(), time.process_time()
    return {"diagnose_s": round(t1 - t0, 1), "suggest_s": round(t2 - t1, 1),
            "diagnose_cpu_s": round(c1 - c0, 1), "suggest_cpu_s": round(c2 - c1, 1),
            "effects": res["effects"], "suggested": [s["spec"] for s in suggested],
            "candidates": [c["name"] for c in basis["candidates"]]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=24)
    ap.add_argument("--seed", type=int, default=18)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--timing-only", action="store_true")
    ap.add_argument("--out", default=None, help="write the full result as JSON here")
    args = ap.parse_args()
    vehicle = load_vehicle()
    out = {"timing_12_runs": timing(vehicle)}
    print(json.dumps(out["timing_12_runs"]), flush=True)
    if not args.timing_only:
        res = suggestion_check(cases=args.cases, seed=args.seed, vehicle=vehicle,
                               workers=args.workers,
                               progress=lambda m: sys.stderr.write(m + "\n"))
        out["acceptance"] = res
        summary = {k: v for k, v in res.items() if k not in ("records", "skipped")}
        print(json.dumps(summary), flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=1, default=float) + "\n")


if __name__ == "__main__":
    main()
