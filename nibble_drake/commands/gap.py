"""``nibble-drake synth-measured | diagnose | diagnose-check``: the sim-to-real gap.

``synth-measured`` writes synthetic measured runs (docs/measured-data.md) from a
withheld truth (the key goes to ``DIR/truth.json`` only); ``diagnose`` locates
the gap between the nominal model and measured runs, names the effect(s) that
explain it on held-out conditions and says how far the gap shrinks;
``diagnose-check`` runs the diagnosis blind on synthetic cases and scores it.
"""

from pathlib import Path

from nibble_drake.analysis.gap.effects import EFFECTS
from nibble_drake.commands.common import (
    add_json,
    add_out,
    add_vehicle,
    integer_type,
    number_type,
    out_dir,
    parse_number,
    spec_type,
    vehicle_from_args,
)
from nibble_drake.errors import InputError


def _check_effect(text):
    """``--effect``: none, a library effect, one outside it, or names joined by ``+``."""
    from nibble_drake.analysis.gap.synth import _truth_effects

    _truth_effects(text)


def _synth(args):
    from nibble_drake.analysis.gap.synth import synth_runs, write_synth

    magnitude = parse_number(args.magnitude, "--magnitude", minimum=0.0)
    seed = int(parse_number(args.seed, "--seed", minimum=0))
    if args.out is None:
        raise InputError("--out: expected a directory for the runs")
    previous = _previous_data_set(Path(args.out), force=args.force)
    vehicle = vehicle_from_args(args)
    runs, truth = synth_runs(effect=args.effect, magnitude=magnitude, seed=seed,
                             runs=args.runs, vehicle=vehicle)
    for old in previous:  # --force: the old data set goes whole, just before the new one
        old.unlink(missing_ok=True)
    out = out_dir(args)
    paths = write_synth(runs, truth, out)
    _same_mode(out)
    result = {"runs": paths, "count": len(paths), "key": str(out / "truth.json")}
    return result, f"wrote {len(paths)} runs to {out} (truth in {out / 'truth.json'})"


def _previous_data_set(directory, *, force):
    """The files of the data set already in ``directory`` (to delete with ``--force``).

    A directory that holds a data set (``truth.json`` or runs) is refused without
    ``--force``: writing into it would mix two truths. Files that are not part of a data
    set are never deleted: a directory holding any is refused even with ``--force``.
    """
    import json

    from nibble_drake.analysis.gap.runs import FORMAT

    if not directory.is_dir():
        if directory.exists():
            raise InputError(f"--out {directory}: not a directory")
        return []
    entries = [e for e in directory.iterdir() if not e.name.startswith(".")]
    if not entries:
        return []
    owned = set()
    for e in entries:
        if e.name == "truth.json":
            owned.add(e)
        elif e.suffix == ".json":
            try:
                is_run = json.loads(e.read_text()).get("format") == FORMAT
            except (OSError, ValueError, AttributeError):
                is_run = False
            if is_run:
                owned |= {e, e.with_suffix(".csv"), e.with_suffix(".mat")}
    other = sorted(e.name for e in entries if e not in owned)
    if other:
        raise InputError(f"--out {directory}: holds files that are not a synthetic data set "
                         f"({', '.join(other[:3])}); choose an empty or new directory")
    if not force:
        raise InputError(f"--out {directory}: already holds a data set "
                         f"({len([e for e in entries if e.suffix == '.json'])} files); "
                         "--force replaces it whole, or choose another directory")
    return sorted(e for e in owned if e.exists())


def _same_mode(directory):
    """Give the data set's files the mode of a plainly written file (the runs are written
    through ``mkstemp``, 0600, ``truth.json`` plainly): all files of one data set alike.
    (The root of it is ``analysis.gap.runs``'s atomic write; this keeps the command's
    output consistent until that changes.)"""
    import os

    from nibble_drake.analysis.studies.store import default_file_mode

    mode = default_file_mode()
    for path in directory.iterdir():
        if path.is_file() and not path.name.startswith("."):
            os.chmod(path, mode)


def _diagnose(args):
    import os
    import sys

    from nibble_drake.analysis.gap.diagnose import diagnose
    from nibble_drake.analysis.gap.runs import load_runs

    vehicle = vehicle_from_args(args)
    for name in args.effects or ():
        if name not in EFFECTS:
            raise InputError(f"--effects: unknown effect {name!r} (expected one of "
                             f"{', '.join(EFFECTS)})")
    out = out_dir(args)
    runs = load_runs(args.paths)
    quiet = os.environ.get("NIBBLE_DRAKE_QUIET") == "1"
    result = diagnose(runs, vehicle=vehicle, effects=args.effects,
                      progress=None if quiet else lambda m: sys.stderr.write(m + "\n"))
    internal = result.pop("_internal")
    if out is not None:
        from nibble_drake.analysis.gap.report import write_report

        result["report"] = write_report(out, result, internal)
    text = [location_text(result["location"]),
            f"gap before (overall): {result['gap_before']['overall']:.3f}",
            f"effects: {', '.join(result['effects'])}",
            f"gap after (held-out, overall): {result['gap_after']['overall']:.3f}, "
            f"shrink {result['shrink_fraction']:.2f}"]
    for r in result["ranking"][:5]:
        text.append(f"  {r['effect']:26s} held-out gap {r['heldout_gap_after']:.3f} "
                    f"shrink {r['shrink_fraction']:.2f}")
    return result, "\n".join(text)


def _check(args):
    import sys

    from nibble_drake.analysis.gap.check import diagnose_check

    n = int(parse_number(args.cases, "--cases", minimum=1))
    seed = int(parse_number(args.seed, "--seed", minimum=0))
    workers = int(parse_number(args.workers, "--workers", minimum=1))
    vehicle = vehicle_from_args(args)

    def say(msg):
        sys.stderr.write(msg + "\n")

    result = diagnose_check(cases=n, seed=seed, vehicle=vehicle, workers=workers,
                            runs_spec=args.runs, progress=say)
    return result, check_text(result)


def location_text(loc):
    """One line for ``diagnose``'s location: subsystem, channels and speeds when any."""
    details = []
    if loc.get("channels"):
        details.append("channels " + ", ".join(loc["channels"][:4]))
    if loc.get("speeds_mph"):
        details.append("speeds " + ", ".join(f"{v:g}" for v in loc["speeds_mph"]) + " mph")
    return f"location: {loc['subsystem']}" + (f" ({'; '.join(details)})" if details else "")


_ABSENT = {"accuracy": "no cases", "location_accuracy": "no case with an effect",
           "false_alarm_rate": "no control case (effect none)",
           "unexplained_recall": "no case outside the library",
           "median_shrink_fraction": "no library case"}


def check_text(result):
    """``diagnose-check``'s summary: the scores (n/a with the reason when a score has no
    cases) and the confusion matrix (truth -> named: count)."""
    lines = []
    for k, v in result.items():
        if k in ("cases", "confusion", "skipped_effects"):
            continue
        if v is None:
            lines.append(f"{k}: n/a ({_ABSENT.get(k, 'no cases')})")
        else:
            lines.append(f"{k}: {v:.3f}" if isinstance(v, float) else f"{k}: {v}")
    if result.get("skipped_effects"):
        lines.append("skipped (cannot act on these runs): "
                     + ", ".join(e["effect"] for e in result["skipped_effects"]))
    lines.append("confusion (truth -> named: cases):")
    for truth, row in result.get("confusion", {}).items():
        lines += [f"  {truth} -> {named}: {count}" for named, count in row.items()]
    return "\n".join(lines)


def register(sub):
    """Add ``synth-measured``, ``diagnose`` and ``diagnose-check``."""
    from nibble_drake.analysis.gap.synth import (
        DEFAULT_RUNS,
        OUTSIDE,
        RUNS_SPEC_HELP,
        parse_runs,
    )

    p = sub.add_parser("synth-measured", help="synthetic measured runs from a withheld truth",
                       description="Write runs in the nibble-run/1 format from the nominal "
                                   "vehicle with one effect plus nuisance; the truth goes "
                                   "only to DIR/truth.json.")
    p.add_argument("--effect", required=True, type=spec_type(_check_effect, "--effect"),
                   help=f"none, {', '.join(EFFECTS)} (library) or {', '.join(OUTSIDE)}")
    p.add_argument("--magnitude", default="1",
                   type=number_type("--magnitude", minimum=0.0, maximum=100.0),
                   help="0 nominal .. 1 typical size (default 1)")
    p.add_argument("--seed", required=True, type=integer_type("--seed", minimum=0),
                   help="random seed (integer >= 0)")
    p.add_argument("--runs", default=DEFAULT_RUNS, type=spec_type(parse_runs, "--runs"),
                   help=RUNS_SPEC_HELP)
    p.add_argument("--force", action="store_true",
                   help="replace a data set already in --out DIR (its runs and truth.json) "
                        "whole; without it such a directory is refused")
    add_vehicle(p)
    add_out(p)
    add_json(p)
    p.set_defaults(handler=_synth)

    d = sub.add_parser("diagnose", help="where/which/how far: the sim-to-real gap",
                       description="Compare measured runs (files or directories) with the "
                                   "nominal model, locate the gap, fit candidate effects on "
                                   "calibration conditions and score them on held-out ones.")
    d.add_argument("paths", metavar="RUN_OR_DIR", nargs="+")
    d.add_argument("--effects", nargs="+", metavar="NAME", default=None,
                   choices=list(EFFECTS),
                   help=f"effects to consider (default all: {', '.join(EFFECTS)})")
    add_vehicle(d)
    add_out(d)
    add_json(d)
    d.set_defaults(handler=_diagnose)

    c = sub.add_parser("diagnose-check", help="blind check of diagnose on synthetic cases",
                       description="Generate cases (each library effect, none controls, "
                                   "effects outside the library), diagnose them blind, score.")
    c.add_argument("--cases", required=True, type=integer_type("--cases", minimum=1,
                                                                maximum=10000),
                   help="number of cases (an integer >= 1)")
    c.add_argument("--seed", required=True, type=integer_type("--seed", minimum=0),
                   help="random seed (an integer >= 0)")
    c.add_argument("--workers", default="2", type=integer_type("--workers", minimum=1,
                                                                maximum=64),
                   help="processes (default 2)")
    c.add_argument("--runs", default=DEFAULT_RUNS, type=spec_type(parse_runs, "--runs"),
                   help="runs per case (as synth-measured)")
    add_vehicle(c)
    add_json(c)
    c.set_defaults(handler=_check)


