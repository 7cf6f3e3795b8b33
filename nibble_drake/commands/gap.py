"""``nibble-drake synth-measured | diagnose | diagnose-check``: the sim-to-real gap.

``synth-measured`` writes synthetic measured runs (docs/measured-data.md) from a
withheld truth (the key goes to ``DIR/truth.json`` only); ``diagnose`` locates
the gap between the nominal model and measured runs, names the effect(s) that
explain it on held-out conditions and says how far the gap shrinks;
``diagnose-check`` runs the diagnosis blind on synthetic cases and scores it; ``plan``
chooses the first runs of a test (``diagnose --suggest`` the next ones).
"""

from pathlib import Path

from nibble_drake.analysis.gap.model.effects import EFFECTS
from nibble_drake.commands.common import (
    add_json,
    add_out,
    add_vehicle,
    integer_type,
    number_type,
    out_dir,
    parse_number,
    path_type,
    spec_type,
    vehicle_from_args,
)
from nibble_drake.errors import InputError, SimulationError, WorkFailed


def _effect_names(token):
    """One ``--effects`` token -> effect names: a library effect, or ``param:NAME[,NAME...]``
    (dotted vehicle-file keys; checked against the vehicle's dataclasses)."""
    from nibble_drake.analysis.gap.model.param_effects import is_param, parse_param_effects

    if is_param(token):
        return parse_param_effects(token)
    if token not in EFFECTS:
        raise InputError(f"--effects: unknown effect {token!r} (expected one of "
                         f"{', '.join(EFFECTS)} or param:NAME[,NAME...])")
    return [token]


def _check_effect(text):
    """``--effect``: none, a library effect, one outside it, or names joined by ``+``."""
    from nibble_drake.analysis.gap.checks.synth import truth_effects

    truth_effects(text)


def _synth(args):
    from nibble_drake.analysis.gap.checks.synth import synth_runs, write_synth

    magnitude = parse_number(args.magnitude, "--magnitude", minimum=0.0)
    seed = int(parse_number(args.seed, "--seed", minimum=0))
    if args.out is None:
        raise InputError("--out: expected a directory for the runs")
    previous = _previous_data_set(Path(args.out), force=args.force)
    vehicle = vehicle_from_args(args)
    runs, truth = synth_runs(effect=args.effect, magnitude=magnitude, seed=seed,
                             runs=args.runs, vehicle=vehicle, faults=args.fault)
    for old in previous:  # --force: the old data set goes whole, just before the new one
        old.unlink(missing_ok=True)
    out = out_dir(args)
    paths = write_synth(runs, truth, out)
    result = {"runs": paths, "count": len(paths), "key": str(out / "truth.json")}
    return result, f"wrote {len(paths)} runs to {out} (truth in {out / 'truth.json'})"


def _previous_data_set(directory, *, force):
    """The files of the data set already in ``directory`` (to delete with ``--force``).

    A directory that holds a data set (``truth.json`` or runs) is refused without
    ``--force``: writing into it would mix two truths. Files that are not part of a data
    set are never deleted: a directory holding any is refused even with ``--force``.
    """
    import json

    from nibble_drake.analysis.gap.io.runs import FORMAT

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


def _diagnose(args):
    import os
    import sys

    import numpy as np

    from nibble_drake.analysis.gap.fit.diagnose import diagnosis_of
    from nibble_drake.analysis.gap.io.runs import load_runs
    from nibble_drake.analysis.gap.model.param_effects import is_param, valid_parameter
    from nibble_drake.commands.runs import map_from_args

    vehicle = vehicle_from_args(args)
    effects = None
    if args.effects:
        effects = [n for token in args.effects for n in _effect_names(token)]
        effects = list(dict.fromkeys(effects))
        for name in effects:  # numeric and nonzero in this vehicle file too
            if is_param(name):
                valid_parameter(name.split(":", 1)[1], vehicle)
    channel_map = map_from_args(args)  # logger files (--map), before any file is read
    out = out_dir(args)
    runs = load_runs(args.paths, channel_map)
    quiet = os.environ.get("NIBBLE_DRAKE_QUIET") == "1"
    say = None if quiet else lambda m: sys.stderr.write(m + "\n")
    try:
        diagnosis = diagnosis_of(runs, vehicle=vehicle, effects=effects,
                                 screen_params=args.screen_params, progress=say)
        result = diagnosis.result
        if args.suggest:
            from nibble_drake.analysis.gap.plan.suggest import suggest_runs

            result["suggested_runs"], result["suggestion_basis"] = suggest_runs(
                diagnosis, args.suggest, progress=say)
    except (InputError, SimulationError):
        raise
    except (ArithmeticError, ValueError, RuntimeError, np.linalg.LinAlgError) as e:
        # The runs were read and checked; the numerics failed on them (a singular
        # linearisation, a fit that cannot start, ...): the work ran and failed, exit 3.
        first = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise WorkFailed(f"the diagnosis could not run on these {len(runs)} runs: "
                         f"{type(e).__name__}: {first}") from e
    if out is not None:
        from nibble_drake.analysis.gap.report.figures import write_report

        result["report"] = write_report(out, diagnosis)
    text = diagnose_text(result)
    for r in result["ranking"][:5]:
        text.append(f"  {r['effect']:26s} held-out gap {r['heldout_gap_after']:.3f} "
                    f"shrink {r['shrink_fraction']:.2f}")
    if result.get("parameter_screen"):
        text.append("parameter screen (best 3): " + ", ".join(
            f"{r['name']} x{r['scale']:g} (score {r['score']:.2f})"
            for r in result["parameter_screen"][:3]))
    if result.get("suggested_runs") is not None:
        text += suggestion_text(result["suggested_runs"], "suggested runs")
        for g in (result.get("suggestion_basis") or {}).get("suggested_channels", [])[:3]:
            text.append(f"  also log {g['channel']} on them: {' vs '.join(g['separates'])} "
                        f"(confusion {g['confusion_without']:.2f} -> "
                        f"{g['confusion_with']:.2f})")
    return result, "\n".join(text)


def suggestion_text(runs, title):
    """Lines for suggested runs: spec, the candidates it separates, the separation."""
    lines = [f"{title}:"]
    for r in runs:
        sep = "" if r["expected_separation"] is None else \
            f" ({r['expected_separation']:.1f} x noise)"
        pairs = "; ".join(" vs ".join(p) for p in r["separates"])
        lines.append(f"  {r['spec']:28s} separates {pairs or '-'}{sep}")
    return lines


def _plan(args):
    import os
    import sys

    from nibble_drake.analysis.gap.plan.suggest import first_plan

    vehicle = vehicle_from_args(args)
    quiet = os.environ.get("NIBBLE_DRAKE_QUIET") == "1"
    result = first_plan(vehicle, args.runs_count, effects=args.effects,
                        progress=None if quiet else lambda m: sys.stderr.write(m + "\n"))
    text = suggestion_text(result["suggested_runs"], "first plan")
    least = result["least_separated"]
    if least:
        text.append(f"least separated after the plan: {' vs '.join(least['candidates'])} "
                    f"({least['expected_separation_fit']:.1f}, fit-weighted)")
    return result, "\n".join(text)


def _check(args):
    import sys

    from nibble_drake.analysis.gap.checks.check import diagnose_check
    from nibble_drake.analysis.gap.io.specs import DEFAULT_RUNS

    n = int(parse_number(args.cases, "--cases", minimum=1))
    seed = int(parse_number(args.seed, "--seed", minimum=0))
    workers = int(parse_number(args.workers, "--workers", minimum=1))
    faults = getattr(args, "faults", False)
    pairs = getattr(args, "pairs", False)
    if faults and args.truth == "params":  # before any work
        raise InputError("--faults: only with --truth model or time, got --truth params")
    if pairs and (args.truth != "model" or faults):
        raise InputError("--pairs: only with --truth model and without --faults")
    runs_spec = args.runs
    if args.truth == "time":  # before any work: modal runs refused, naming --runs
        from nibble_drake.analysis.gap.checks.truth_time import TIME_RUNS, check_time_runs
        from nibble_drake.analysis.gap.io.specs import parse_runs

        runs_spec = TIME_RUNS if runs_spec is None else runs_spec
        check_time_runs(parse_runs(runs_spec))
    vehicle = vehicle_from_args(args)

    def say(msg):
        sys.stderr.write(msg + "\n")

    if args.truth == "time":
        from nibble_drake.analysis.gap.checks.truth_time import diagnose_check_time

        result = diagnose_check_time(cases=n, seed=seed, vehicle=vehicle, workers=workers,
                                     runs_spec=runs_spec, progress=say, faults=faults)
        return result, check_text(result)
    if pairs:
        from nibble_drake.analysis.gap.checks.check import PAIR_RUNS

        result = diagnose_check(cases=n, seed=seed, vehicle=vehicle, workers=workers,
                                runs_spec=PAIR_RUNS if runs_spec is None else runs_spec,
                                progress=say, pairs=True)
        return result, check_text(result)
    result = diagnose_check(cases=n, seed=seed, vehicle=vehicle, workers=workers,
                            runs_spec=DEFAULT_RUNS if runs_spec is None else runs_spec,
                            progress=say,
                            truths="params" if args.truth == "params" else "library",
                            faults=faults)
    return result, check_text(result)


def diagnose_text(result):
    """``diagnose``'s summary: the verdict (where; each effect with its parameters, their
    90 % intervals, the channels and speeds where it acts; how far the gap shrinks), the
    gap's location when no effect is named, then the ranking's head."""
    from nibble_drake.analysis.gap.report.verdict import fault_lines, verdict_lines

    text = verdict_lines(result)
    if not result.get("location", {}).get("gaps"):  # after the faults and the where line
        text.insert(len(fault_lines(result)) + 1, location_text(result["location"]))
    text.append("ranking:")
    return text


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
           "median_shrink_fraction": "no library case",
           "fault_named_rate": "no case with a fault",
           "fault_channel_rate": "no case with a fault",
           "cause_beside_fault_rate": "no case with a fault beside an effect",
           "false_fault_rate": "no clean case (no fault)"}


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
    """Add ``synth-measured``, ``diagnose``, ``plan`` and ``diagnose-check``."""
    from nibble_drake.analysis.gap.checks.faults import FAULT_SPEC_HELP, parse_faults
    from nibble_drake.analysis.gap.checks.synth import OUTSIDE
    from nibble_drake.analysis.gap.io.specs import DEFAULT_RUNS, RUNS_SPEC_HELP, parse_runs
    from nibble_drake.commands.runs import add_map

    p = sub.add_parser("synth-measured", help="synthetic measured runs from a withheld truth",
                       description="Write runs in the nibble-run/1 format from the nominal "
                                   "vehicle with one effect plus nuisance; the truth goes "
                                   "only to DIR/truth.json.")
    p.add_argument("--effect", required=True, type=spec_type(_check_effect, "--effect"),
                   help=f"none, {', '.join(EFFECTS)} (library), {', '.join(OUTSIDE)} or "
                        "param:NAME=SCALE (a vehicle parameter x SCALE, 0.25-4); names "
                        "joined by +")
    p.add_argument("--magnitude", default="1",
                   type=number_type("--magnitude", minimum=0.0, maximum=100.0),
                   help="0 nominal .. 1 typical size (default 1)")
    p.add_argument("--seed", required=True, type=integer_type("--seed", minimum=0),
                   help="random seed (integer >= 0)")
    p.add_argument("--runs", default=DEFAULT_RUNS, type=spec_type(parse_runs, "--runs"),
                   help=RUNS_SPEC_HELP)
    p.add_argument("--fault", default=None, metavar="KIND[:ARG][,...]",
                   type=spec_type(parse_faults, "--fault"),
                   help=FAULT_SPEC_HELP + " (default none; the faults go to truth.json)")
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
    d.add_argument("paths", metavar="RUN_OR_DIR", nargs="+", type=path_type("RUN_OR_DIR"))
    d.add_argument("--effects", nargs="+", metavar="NAME", default=None,
                   type=spec_type(_effect_names, "--effects"),
                   help=f"effects to consider (default all: {', '.join(EFFECTS)}); "
                        "param:NAME[,NAME...] adds vehicle-parameter changes (dotted "
                        "vehicle-file keys, e.g. param:suspension.tie_rod_stiffness: a "
                        "scale 0.25-4x)")
    d.add_argument("--screen-params", action="store_true",
                   help="rank every vehicle parameter by how much of the gap a change of "
                        "it explains (JSON parameter_screen) and fit the best 3 as "
                        "param:NAME candidates (docs/gap.md)")
    d.add_argument("--suggest", metavar="N", default=None,
                   type=integer_type("--suggest", minimum=1, maximum=50),
                   help="also suggest the N runs of the test plan that best separate the "
                        "candidates left open and narrow the selected effects' parameters "
                        "(suggested_runs; docs/gap.md)")
    add_map(d)
    add_vehicle(d)
    add_out(d)
    add_json(d)
    d.set_defaults(handler=_diagnose)

    pl = sub.add_parser("plan", help="a first test plan: the runs that best separate the "
                                     "library's effects",
                        description="Before any run: choose the runs of the test plan "
                                    "(road speeds and wheel weights, modal shaker frequency "
                                    "and force) that best separate the nominal and the "
                                    "library's effects at their typical size on this vehicle.")
    pl.add_argument("--runs-count", metavar="N", default=6,
                    type=integer_type("--runs-count", minimum=1, maximum=50),
                    help="number of runs to plan (default 6)")
    pl.add_argument("--effects", nargs="+", metavar="NAME", default=None,
                    choices=list(EFFECTS),
                    help=f"effects to separate (default all: {', '.join(EFFECTS)})")
    add_vehicle(pl)
    add_json(pl)
    pl.set_defaults(handler=_plan)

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
    c.add_argument("--runs", default=None, type=spec_type(parse_runs, "--runs"),
                   help=f"runs per case (as synth-measured; default {DEFAULT_RUNS}; --truth "
                        "time: road/shop only, default 8)")
    c.add_argument("--truth", default="model", choices=("model", "time", "params"),
                   help="what the cases' truths are and where their runs come from: model "
                        "(default: library effects, none controls and effects outside the "
                        "library, through the fast forward model); time (slow: the Drake "
                        "time domain of the axle with the vehicle's friction, the effect as "
                        "a change of the vehicle; effects steering_dissipation, "
                        "driver_hands, strain_gauge_gain, tire_lateral_force, sensor_filter "
                        "and none); params (vehicle-parameter changes param:NAME=SCALE "
                        "through the forward model, diagnosed with --screen-params; scores "
                        "parameter_named_rate, sensor_blame_rate); docs/gap.md")
    c.add_argument("--faults", action="store_true",
                   help="truths with measurement faults (--truth model or time): cycled a "
                        "fault alone on the nominal, a fault beside a library effect "
                        "(twice), a clean case; faults polarity of either tie rod, both tie "
                        "rods in lbf labelled N, SW acceleration in deg/s^2 labelled "
                        "rad/s^2, the tie rods swapped, an 8 ms DAQ delay (--truth time: "
                        "its own shorter cycle beside the extra damping); scores "
                        "fault_named_rate, fault_channel_rate, cause_beside_fault_rate, "
                        "false_fault_rate (docs/gap.md \"Measurement faults\")")
    c.add_argument("--pairs", action="store_true",
                   help="truths of two library effects together (--truth model): extra "
                        "damping beside a second-order tire source and beside the gauge "
                        "gain, the driver's hands and the gauge gain beside the second-order "
                        "source, on 12 road runs with weights on both rims (default --runs); "
                        "scores both_named_rate, one_named_rate (docs/gap.md)")
    add_vehicle(c)
    add_json(c)
    c.set_defaults(handler=_check)


