"""Run the benchmarks: ``python -m benchmarks.run [--quick] [--json] [--cases a,b]``.

Each case runs in its own Python process, so its peak resident memory
(``resource.getrusage``, ru_maxrss) is its own; the ``baseline`` case (imports
and one corner built) is the memory baseline. Prints one JSON object (``--json``)
or a summary, and writes the markdown table (``--markdown``, default
``benchmarks/results.md``).
"""

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

from benchmarks.cases import CASES, OPT_IN
from benchmarks.report import markdown

ROOT = Path(__file__).resolve().parents[1]


def _worker(name, quick):
    start = time.perf_counter()
    result = CASES[name](quick)
    result["case_wall_s"] = time.perf_counter() - start
    result["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return result


def _spawn(name, quick):
    cmd = [sys.executable, "-m", "benchmarks.run", "--worker", name]
    if quick:
        cmd.append("--quick")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = proc.stderr.strip().splitlines()[-1:] or ["(no stderr)"]
        return {"status": "failed", "error": tail[0]}
    return json.loads(proc.stdout)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.run", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="short runs (smoke test)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--cases", default=",".join(n for n in CASES if n not in OPT_IN),
                    help=f"comma-separated subset of {','.join(CASES)} (default all but "
                         f"{', '.join(f'{k}: {v}' for k, v in OPT_IN.items())})")
    ap.add_argument("--markdown", default=str(ROOT / "benchmarks" / "results.md"),
                    help="where to write the markdown table")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        print(json.dumps(_worker(args.worker, args.quick)))
        return 0
    names = [n.strip() for n in args.cases.split(",") if n.strip()]
    bad = [n for n in names if n not in CASES]
    if bad:
        print(f"--cases: unknown case {bad[0]!r}; expected some of {', '.join(CASES)}",
              file=sys.stderr)
        return 2
    if "baseline" not in names:
        names.insert(0, "baseline")
    load = [round(x, 2) for x in os.getloadavg()]
    results = {}
    for name in names:
        print(f"benchmark {name} ...", file=sys.stderr, flush=True)
        results[name] = _spawn(name, args.quick)
        print(f"benchmark {name}: {results[name].get('case_wall_s', 0):.1f} s",
              file=sys.stderr, flush=True)
    base = results["baseline"].get("peak_rss_mb")
    for r in results.values():
        if base and "peak_rss_mb" in r:
            r["peak_rss_over_baseline"] = r["peak_rss_mb"] / base
    doc = {"quick": args.quick,
           "machine": {"python": platform.python_version(), "platform": platform.platform(),
                       "cpus": os.cpu_count(), "load_average": load},
           "command": "python -m benchmarks.run" + (" --quick" if args.quick else ""),
           "cases": results}
    Path(args.markdown).write_text(markdown(doc))
    if args.json:
        print(json.dumps(doc))
    else:
        print(markdown(doc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
