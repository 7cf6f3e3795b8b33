"""``nibble-drake calibrate-check``: the calibration's blind check on truth vehicles the
fit is not told (issue 26; :mod:`nibble_drake.analysis.calibration.check`)."""

import json
import sys

from nibble_drake.commands.calibrate import _jsonable
from nibble_drake.commands.common import add_json, add_out, integer_type, out_dir
from nibble_drake.files import atomic_write_bytes


def _progress(text):
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


def _run(args):
    from nibble_drake.analysis.calibration.check import calibrate_check
    from nibble_drake.analysis.calibration.facts import load_facts

    load_facts(args.facts)  # a bad facts file is refused before any work
    out = out_dir(args)

    def on_case(case):
        # each case as it finishes: a stopped run keeps what it did
        if out is not None:
            text = json.dumps(_jsonable(case), indent=1, allow_nan=False)
            atomic_write_bytes(out / f"case_{case['case']:03d}.json",
                               lambda fh: fh.write(text.encode()))

    result = calibrate_check(args.cases, args.seed, facts_name=args.facts, jobs=args.jobs,
                             progress=_progress, on_case=on_case)
    if out is not None:
        text = json.dumps(_jsonable(result), indent=1, allow_nan=False)
        atomic_write_bytes(out / "calibrate_check.json", lambda fh: fh.write(text.encode()))
        result["out"] = str(out)
    return result, summary(result)


def _rate(v):
    return "n/a (no such case)" if v is None else f"{v:.3f}"


def summary(result):
    """Plain-text report: the rates, then a line per case."""
    lines = [f"calibrate-check: {result['cases']} cases (seed {result['seed']}, facts "
             f"{result['facts']}), {result['seconds']:.0f} s; even cases' pool (partly "
             f"identifiable on the published vehicle): {', '.join(result['pool'])}",
             f"  recovered_rate {_rate(result['recovered_rate'])} over "
             f"{result['identifiable_cases']} identifiable cases (within "
             f"{result['tolerance']:.0%} of the truth)",
             f"  unidentifiable_reported_rate {_rate(result['unidentifiable_reported_rate'])}"
             f" over {result['unidentifiable_cases']} others"]
    for c in result["results"]:
        if "skipped" in c:
            lines.append(f"  case {c['case']}: skipped ({c['skipped']})")
            continue
        truth = ", ".join(f"{p['name']} {p['truth']:.4g} -> "
                          + ("not named" if p["fitted"] is None else f"{p['fitted']:.4g}")
                          + f" (oracle {p['oracle_score']:.2f})" for p in c["parameters"])
        verdict = (("recovered" if c["recovered"] else "NOT recovered") if c["identifiable"]
                   else ("unidentifiable, reported" if c["unidentifiable_reported"]
                         else "unidentifiable, NOT reported"))
        lines.append(f"  case {c['case']}: {verdict}: {truth}")
    return "\n".join(lines)


def register(sub):
    """Add ``calibrate-check``."""
    from nibble_drake.commands.calibrate import facts_arg

    p = sub.add_parser(
        "calibrate-check", help="blind check of calibrate on hidden truth vehicles",
        description="Truth vehicles with 1-3 prior parameters changed (not told to the "
                    "fit), their facts computed on the fast paths, calibrate run blind "
                    "(screen + fit); scored as recovered_rate (every changed parameter "
                    "named within 10 %%) among the cases the facts identify, and "
                    "unidentifiable_reported_rate among the others (docs/calibration.md). "
                    "--out DIR: case_NNN.json as each case finishes, calibrate_check.json "
                    "at the end.")
    p.add_argument("--cases", type=integer_type("--cases", minimum=1, maximum=200),
                   default=12, help="number of truth vehicles (default 12)")
    p.add_argument("--seed", type=integer_type("--seed", minimum=0), default=0,
                   help="random seed (integer >= 0, default 0)")
    p.add_argument("--facts", default="thesis", metavar="F", type=facts_arg,
                   help="the facts whose kinds, conditions and uncertainties the truths "
                        "fill in: 'thesis' (default) or a nibble-facts/1 YAML file")
    p.add_argument("--jobs", type=integer_type("--jobs", minimum=1, maximum=64), default=2,
                   help="worker processes (default 2; 1 = in this process)")
    add_out(p)
    add_json(p)
    p.set_defaults(handler=_run)
