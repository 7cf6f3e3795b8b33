"""``nibble-drake population``: a production population of tires through the vehicle."""

from pathlib import Path

from nibble_drake.analysis.studies.population import (
    draw_tires,
    plot_distribution,
    population_cases,
    summarize,
)
from nibble_drake.analysis.studies.study_models import resolve_model
from nibble_drake.analysis.studies.sweep import Study, add_study_options, run_study_from_args
from nibble_drake.analysis.studies.tolerance import DEFAULT_THRESHOLD_DEG_S2
from nibble_drake.commands.common import (
    add_json,
    add_vehicle,
    deprecated_store_action,
    grid_type,
    integer_type,
    number_type,
    parse_grid,
    parse_number,
)
from nibble_drake.commands.sweep import (
    add_model_option,
    model_fixed,
    register_study_options,
    resume_from_stored,
    write_options,
)
from nibble_drake.errors import InputError, WorkFailed

MAX_TIRES = 1_000_000


REQUIRED = {"imbalance_mean_g": "--imbalance-mean-g", "imbalance_sd_g": "--imbalance-sd-g",
            "n": "--n"}


def _run(args):
    if args.resume is not None:
        resume_from_stored(args, tuple(REQUIRED))
    for dest, option in REQUIRED.items():
        if getattr(args, dest) is None:
            raise InputError(f"{option}: required (or --resume D alone, which reads the "
                             "study's options from D)")
    if not 1 <= args.n <= MAX_TIRES:
        raise InputError(f"--n: expected an integer from 1 to {MAX_TIRES}, got {args.n}")
    mean = parse_number(args.imbalance_mean_g, "--imbalance-mean-g", minimum=0.0, maximum=5000.0)
    sd = parse_number(args.imbalance_sd_g, "--imbalance-sd-g", minimum=0.0, maximum=5000.0)
    speeds = [float(v) for v in parse_grid(args.speeds_mph, "--speeds-mph", positive=True,
                                           maximum=200.0)]
    threshold = parse_number(args.threshold_dps2, "--threshold-dps2", positive=True)
    runout_mean = runout_sd = None
    if args.runout_mean_mm is not None:
        runout_mean = 1e-3 * parse_number(args.runout_mean_mm, "--runout-mean-mm", minimum=0.0)
        runout_sd = 1e-3 * parse_number(args.runout_sd_mm or "0", "--runout-sd-mm",
                                        minimum=0.0)
    elif args.runout_sd_mm is not None:
        raise InputError("--runout-sd-mm: only with --runout-mean-mm")
    model = resolve_model(args.model)
    fixed, vhash = model_fixed(args, model)
    tires = draw_tires(args.n, imbalance_mean_g=mean, imbalance_sd_g=sd,
                       runout_mean_m=runout_mean, runout_sd_m=runout_sd or 0.0,
                       random_phase=not args.no_random_phase, seed=args.seed)
    study = Study("population", "nibble_drake.analysis.studies.population:peak_over_speeds",
                  population_cases(tires),
                  fixed={"speed_case": model.speed_case, "response": model.response,
                         "speeds_mph": speeds, "fixed": fixed},
                  meta={"model": model.name, "vehicle_hash": vhash, "seed": args.seed,
                        "imbalance_mean_g": mean, "imbalance_sd_g": sd,
                        "runout_mean_m": runout_mean, "runout_sd_m": runout_sd})
    if args.out is not None and args.resume is None:
        write_options(study, args)
    outcome = run_study_from_args(study, args, label="population")
    done = [r for r in outcome.records if r["status"] == "done"]
    if not done:
        first = outcome.failed[0]["error"] if outcome.failed else "no tires"
        raise WorkFailed(f"every tire failed (first: {first})", outcome.summary())
    peaks = [r["result"]["peak"] for r in done]
    summary = summarize(peaks, threshold)
    payload = {**summary, "model": model.name, "threshold_dps2": threshold,
               "threshold_deg_s2": threshold,  # the old key, kept for one release
               "speeds_mph": speeds, "seed": args.seed, **outcome.summary(), "plots": []}
    payload["n"] = summary["n"]  # tires summarised (failed ones are listed, not counted)
    directory = args.resume or args.out
    if directory is not None:
        payload["plots"].append(str(plot_distribution(
            peaks, threshold, Path(directory) / "population.png",
            label="peak order-1 steering-wheel acceleration (deg/s^2)",
            title=f"model: {model.name}")))
    pct = ", ".join(f"{k} {v:.0f}" for k, v in summary["percentiles"].items())
    human = (f"{model.name}: {summary['n']} tires, "
             f"{100 * summary['fraction_above_threshold']:.1f} % above {threshold:g} deg/s^2; "
             f"peak percentiles (deg/s^2): {pct}")
    if outcome.failed:
        human += f"\n  {len(outcome.failed)} tires failed (first: {outcome.failed[0]['error']})"
    return payload, human


def register(sub):
    """Add ``population``."""
    p = sub.add_parser(
        "population", help="a production population of tires: fraction above threshold",
        description="Draw a population of tires (imbalance, optionally run-out, random "
                    "phases; seeded), run each tire's speed sweep as one case of a "
                    "resumable study, and report the fraction whose peak order-1 "
                    "steering-wheel acceleration exceeds the threshold, with percentiles "
                    "and a distribution plot (--out DIR).")
    p.add_argument("--imbalance-mean-g", default=None, metavar="G",
                   type=number_type("--imbalance-mean-g", minimum=0.0, maximum=5000.0),
                   help="mean tire imbalance (g)")
    p.add_argument("--imbalance-sd-g", default=None, metavar="G",
                   type=number_type("--imbalance-sd-g", minimum=0.0, maximum=5000.0),
                   help="standard deviation of the imbalance (g); normal, truncated at 0")
    p.add_argument("--n", type=integer_type("--n", minimum=1, maximum=MAX_TIRES), default=None,
                   help="number of tires (required, as --imbalance-mean-g and --imbalance-sd-g, "
                        "for a new study)")
    p.add_argument("--speeds-mph", default="60:85:1", metavar="GRID",
                   type=grid_type("--speeds-mph", positive=True, maximum=200.0),
                   help="speeds of each tire's sweep (default 60:85:1)")
    p.add_argument("--runout-mean-mm", default=None, metavar="MM",
                   type=number_type("--runout-mean-mm", minimum=0.0, maximum=20.0),
                   help="mean radial run-out (mm); none when omitted")
    p.add_argument("--runout-sd-mm", default=None, metavar="MM",
                   type=number_type("--runout-sd-mm", minimum=0.0, maximum=20.0),
                   help="standard deviation of the run-out (mm; default 0)")
    p.add_argument("--no-random-phase", action="store_true",
                   help="put every imbalance and run-out at phase 0 (worst case in phase)")
    p.add_argument("--threshold-dps2", "--threshold-deg-s2", dest="threshold_dps2",
                   default=str(DEFAULT_THRESHOLD_DEG_S2), metavar="A",
                   type=number_type("--threshold-dps2", positive=True),
                   action=deprecated_store_action(), deprecated=["--threshold-deg-s2"],
                   help="acceptance threshold (deg/s^2; default 400, 'barely acceptable'; "
                        "--threshold-deg-s2: the old spelling, deprecated)")
    p.add_argument("--seed", type=integer_type("--seed", minimum=0), default=0,
                   help="random seed of the draw (an integer >= 0)")
    add_model_option(p, method_default="periodic")
    add_vehicle(p)
    add_study_options(p)
    add_json(p)
    p.set_defaults(handler=_run)
    register_study_options(p, "population")
