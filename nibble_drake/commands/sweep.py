"""``nibble-drake sweep``: the speed x imbalance sweep as a resumable study."""

import argparse
import sys

from nibble_drake.analysis.studies.study_models import MODELS, resolve_model
from nibble_drake.analysis.studies.sweep import (
    Study,
    add_study_options,
    product_cases,
    run_study_from_args,
    vehicle_hash,
)
from nibble_drake.analysis.studies.vehicle_case import METHODS, check_method
from nibble_drake.commands.common import (
    GIVEN,
    add_json,
    add_vehicle,
    given,
    grid_type,
    number_type,
    parse_grid,
    parse_number,
    vehicle_from_args,
)
from nibble_drake.commands.simulate import (
    PRESSURE_OPTIONS,
    add_run_condition_options,
    check_right_wheel,
    check_time_domain_options,
    leaf_of,
    right_wheel,
    run_options,
    with_pressures,
)
from nibble_drake.errors import InputError, WorkFailed
from nibble_drake.systems.tire.pressure import pressures_differ


def add_model_option(parser, *, method_default="time"):
    """``--model``, ``--method`` and the vehicle-run options; the stand-in's delay option."""
    parser.add_argument("--model", choices=list(MODELS), default="axle",
                        help="; ".join(f"{m.name}: {m.description}" for m in MODELS.values())
                        + " (default axle)")
    parser.add_argument("--method", choices=list(METHODS), default=method_default,
                        help="time: time-domain runs (the reference); periodic: periodic "
                             "steady state with describing functions for the friction; "
                             f"linear: linearised model (default {method_default})")
    add_run_condition_options(parser)
    # Makes stand-in cases slow, for kill-and-resume tests and timing the machinery.
    parser.add_argument("--standin-delay-s", default=0.0,
                        type=number_type("--standin-delay-s", value=True, minimum=0.0,
                                         maximum=60.0),
                        help=argparse.SUPPRESS)


def model_fixed(args, model):
    """Fixed keyword arguments of the model's speed case (the vehicle as YAML text)."""
    from nibble_drake.vehicle import dump_vehicle

    check_right_wheel(args, model.name)
    if model.name not in ("corner", "axle"):
        check_time_domain_options(args, f"not with --model {model.name} (no time-domain run)")
        for option, dest, _ in PRESSURE_OPTIONS:
            if getattr(args, dest, None) is not None:
                raise InputError(f"{option}: not with --model {model.name} (the stand-in "
                                 "model has no tires)")
        for option, dest in (("--method", "method"), ("--condition", "condition"),
                             ("--imbalance-angle-deg", "imbalance_angle_deg")):
            if given(args, dest):  # at any value: the stand-in has none of them
                raise InputError(f"{option}: not with --model {model.name} (the stand-in "
                                 "model has no such option)")
        if args.friction is not None:
            raise InputError(f"--friction: not with --model {model.name} (it has no friction "
                             "model)")
    elif args.method != "time":
        check_time_domain_options(args, f"only with --method time (--method {args.method} "
                                        "has no time-domain run)")
    vehicle = vehicle_from_args(args)
    if model.name in ("corner", "axle"):
        vehicle = with_pressures(args, vehicle, model.name)
        if model.name == "axle" and args.method != "time" and pressures_differ(
                vehicle, args.condition):
            raise InputError(
                f"--method {args.method}: the tires' pressures differ, so the wheels roll at "
                "different rates and the axle has no periodic steady state; use --method "
                "time (the beat in the time domain) or the drifting axle's fast path "
                "(nibble_drake.analysis.linear.vehicle.drifting, docs/analysis.md)")
    fixed = {"vehicle_yaml": dump_vehicle(vehicle), **dict(model.fixed)}
    is_vehicle = model.name in ("corner", "axle")
    if args.standin_delay_s:
        if is_vehicle:
            raise InputError("--standin-delay-s: only with --model standin-2dof")
        fixed["sleep_s"] = float(args.standin_delay_s)
    if is_vehicle:
        check_method(args.method)
        duration, accuracy = run_options(args)
        fixed.update({
            "method": args.method, "condition": args.condition, "friction": args.friction,
            "imbalance_angle_deg": parse_number(args.imbalance_angle_deg,
                                                "--imbalance-angle-deg"),
            "right_imbalance_g": right_wheel(args)[0],
            "right_imbalance_angle_deg": right_wheel(args)[1],
            "duration_s": duration, "accuracy": accuracy,
        })
        if args.method == "time":
            fixed["leaf"] = leaf_of(args)
    return fixed, vehicle_hash(vehicle)


def write_options(study, args):
    """Write ``OPTIONS_FILE`` into a new study's directory (refused first if D holds one)."""
    import json
    from pathlib import Path

    from nibble_drake.analysis.studies.store import ResultStore
    from nibble_drake.files import atomic_write_bytes

    ResultStore(args.out, option="--out").check(study, resume=False)
    directory = Path(args.out)
    text = json.dumps(_given_options(args), indent=2) + "\n"
    try:
        directory.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(directory / OPTIONS_FILE, lambda fh: fh.write(text.encode()))
    except OSError as e:
        raise InputError(f"--out {args.out}: cannot write {OPTIONS_FILE} ({e.strerror})") \
            from None


def _grid_end_caveats(peaks, speeds):
    """A maximum on the first or last speed of the grid is not a peak: say so."""
    if len(speeds) < 2:
        return []
    ends = {speeds[0], speeds[-1]}
    return [f"{p['imbalance_g']:g} g: the critical speed {p['speed_of_peak_mph']:g} mph is at "
            f"the grid end ({speeds[0]:g}-{speeds[-1]:g} mph), not a peak; widen --speeds-mph"
            for p in peaks if p["speed_of_peak_mph"] in ends]


def _peaks(records, speeds, imbalances, key):
    table = {}
    for r in records:
        if r["status"] == "done":
            table[(r["params"]["imbalance_g"], r["params"]["speed_mph"])] = r["result"][key]
    peaks = []
    for g in imbalances:
        row = [(table.get((g, s)), s) for s in speeds]
        row = [(v, s) for v, s in row if v is not None]
        if row:
            value, speed = max(row)
            peaks.append({"imbalance_g": g, "peak": value, "speed_of_peak_mph": speed})
    return peaks


def _plot(records, speeds, imbalances, key, path, *, title):
    """``sweep.png``: the model's order-1 SW angular acceleration (deg/s^2) against speed
    (mph), one line per wheel weight (a model: lines, no markers), the 400 deg/s^2 line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from nibble_drake.plotting import save_figure, threshold_line

    table = {(r["params"]["imbalance_g"], r["params"]["speed_mph"]): r["result"][key]
             for r in records if r["status"] == "done"}
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for g in imbalances:
        pts = [(s, table[(g, s)]) for s in speeds if (g, s) in table]
        if pts:
            ax.plot(*zip(*pts, strict=True), "-", lw=1.6, label=f"model, {g:g} g")
    threshold_line(ax)
    ax.set_xlabel("speed (mph)")
    ax.set_ylabel("order-1 SW angular acceleration (deg/s^2)")
    ax.set_ylim(bottom=0)
    ax.legend(title="wheel weight on the left rim", fontsize=8, title_fontsize=8)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    return save_figure(fig, path, dpi=120)


OPTIONS_FILE = "options.json"
"""The sweep's study-defining options as given, beside ``study.json`` in a new study's
directory, so that ``--resume D`` alone resumes and a mismatch names the option."""

# command -> {dest: (option, default)} of the options that define its study (set by
# register_study_options).
_STUDY_OPTIONS = {}
_NOT_STUDY = {"json", "jobs", "executor", "scheduler", "out", "resume", "rerun_failed",
              "case_timeout_s", "handler", "command", "help"}


def register_study_options(parser, command):
    """Record ``parser``'s study-defining options (all but the executor/store ones)."""
    _STUDY_OPTIONS[command] = {a.dest: (max(a.option_strings, key=len), a.default)
                               for a in parser._actions
                               if a.option_strings and a.dest not in _NOT_STUDY}


def _given_options(args):
    """{dest: value} of the study-defining options."""
    return {dest: getattr(args, dest) for dest in _STUDY_OPTIONS[args.command]}


_MANIFEST_GRID = {"sweep": (("speeds_mph", "speeds_mph"), ("imbalance_g", "imbalances_g"),
                            ("model", "model"))}
"""command -> (dest, ``study.json`` meta key) that a study made before ``options.json``
still holds in its manifest: ``--resume D`` fills them from there when not given."""


def _fill_from_manifest(args):
    """A study without ``options.json`` (an older version's): the grid and the model from
    its manifest; the other options stay as given (the manifest's hash of the fixed
    options then checks them, naming what to give again)."""
    import json
    from pathlib import Path

    try:
        meta = json.loads((Path(args.resume) / "study.json").read_text()).get("meta", {})
    except (OSError, ValueError, AttributeError):
        return
    for dest, key in _MANIFEST_GRID.get(args.command, ()):
        value = meta.get(key)
        if value is None or given(args, dest):
            continue
        if isinstance(value, list):
            value = ",".join(f"{float(v):g}" for v in value)
        setattr(args, dest, value)


def resume_from_stored(args, required):
    """``--resume D``: the stored options of D fill every study option not given; an
    option given with another value than the stored one is an error naming it.
    ``required``: the dests a new study must be given (None until filled)."""
    import json
    from pathlib import Path

    path = Path(args.resume) / OPTIONS_FILE
    try:
        stored = json.loads(path.read_text())
    except FileNotFoundError:
        _fill_from_manifest(args)
        missing = [_STUDY_OPTIONS[args.command][d][0] for d in required
                   if getattr(args, d) is None]
        if missing:
            if not (Path(args.resume) / "study.json").exists():
                raise InputError(f"--resume {args.resume}: no study.json, nothing to "
                                 "resume") from None
            raise InputError(f"--resume {args.resume}: the study has no {OPTIONS_FILE} (made "
                             f"by an older version); give its options again ({missing[0]} ...)"
                             ) from None
        return None
    except (OSError, ValueError) as e:
        raise InputError(f"--resume {path}: unreadable ({e})") from None
    for dest, (option, default) in _STUDY_OPTIONS[args.command].items():
        now = getattr(args, dest)
        if dest not in stored:
            continue
        # Given on the command line (its default value restated included) or not: an
        # option not given takes the stored value; a given one must equal it.
        explicit = given(args, dest) if hasattr(args, GIVEN) else now != default
        if not explicit:
            setattr(args, dest, stored[dest])
        elif now != stored[dest]:
            raise InputError(f"--resume {args.resume}: {option} differs from the stored "
                             f"study's (stored {stored[dest]!r}, now {now!r}); resume with "
                             f"the stored value or start a new study with --out")
    return stored


def _run(args):
    from pathlib import Path

    if args.resume is not None:
        resume_from_stored(args, ("speeds_mph",))
    if args.speeds_mph is None:
        raise InputError("--speeds-mph: required (or --resume D alone, which reads the "
                         "study's options from D)")
    speeds = [float(v) for v in parse_grid(args.speeds_mph, "--speeds-mph", positive=True,
                                           maximum=200.0)]
    imbalances = [float(v) for v in parse_grid(args.imbalance_g, "--imbalance-g", minimum=0.0,
                                               maximum=5000.0)]
    model = resolve_model(args.model)
    fixed, vhash = model_fixed(args, model)
    study = Study("speed_sweep", model.speed_case,
                  product_cases({"imbalance_g": imbalances, "speed_mph": speeds}), fixed=fixed,
                  meta={"model": model.name, "speeds_mph": speeds, "imbalances_g": imbalances,
                        "vehicle_hash": vhash})
    if args.out is not None and args.resume is None:
        write_options(study, args)
    outcome = run_study_from_args(study, args, label="sweep")
    records = outcome.records
    directory = args.resume or args.out
    threshold = 400.0
    table = {(r["params"]["imbalance_g"], r["params"]["speed_mph"]): r["result"]
             for r in records if r["status"] == "done"}

    def series(key):
        rows = [[(table.get((g, v)) or {}).get(key) for v in speeds] for g in imbalances]
        return rows[0] if len(imbalances) == 1 else rows

    def critical(row):
        pts = [(val, v) for val, v in zip(row, speeds, strict=True) if val is not None]
        return max(pts)[1] if pts else None

    sw = series(model.response)
    sw_rows = [sw] if len(imbalances) == 1 else sw
    crit = [critical(row) for row in sw_rows]
    above = [[v for val, v in zip(row, speeds, strict=True) if val is not None and
              val > threshold] for row in sw_rows]
    contract = {
        "speeds_mph": speeds,
        "sw_accel_order1_dps2": sw,
        "tie_rod_force_order1_N": series("tie_rod_force_order1_N")
        if model.name != "standin-2dof" else None,
        "critical_speed_mph": crit[0] if len(imbalances) == 1 else crit,
        "threshold_dps2": threshold,
        "speeds_above_threshold_mph": above[0] if len(imbalances) == 1 else above,
        "method": getattr(args, "method", "time"),
    }
    unstable = sorted({r["params"]["speed_mph"] for r in records if r["status"] == "done"
                       and (r["result"] or {}).get("stable") is False})
    payload = {"model": model.name, **contract, **outcome.summary(),
               "response": model.response,
               "speeds_mph": speeds, "imbalances_g": imbalances,
               "peaks": _peaks(records, speeds, imbalances, model.response),
               "results": [{**r["params"], "status": r["status"], **(r["result"] or {})}
                           for r in records],
               "unstable_speeds_mph": unstable,
               "out": directory, "plots": []}
    if directory is not None:
        payload["plots"].append(_plot(records, speeds, imbalances, model.response,
                                      Path(directory) / "sweep.png",
                                      title=f"model: {model.name}, method "
                                            f"{getattr(args, 'method', 'time')}"))
    lines = [f"{model.name}: {payload['n_done']}/{payload['n_cases']} cases done "
             f"({payload['n_computed']} computed now, {payload['n_failed']} failed)"]
    lines += [f"  {p['imbalance_g']:g} g: peak {p['peak']:.1f} deg/s^2 at "
              f"{p['speed_of_peak_mph']:g} mph" for p in payload["peaks"]]
    payload["caveats"] = _grid_end_caveats(payload["peaks"], speeds)
    lines += [f"  caveat: {c}" for c in payload["caveats"]]
    for c in payload["caveats"]:
        sys.stderr.write(f"sweep: caveat: {c}\n")
    lines += [f"  failed {f['params']}: {f['error']}" for f in payload["failures"]]
    if unstable:
        lines += [f"  unstable (self-excited; the steady state is not reached) at "
                  f"{', '.join(f'{v:g}' for v in unstable)} mph"]
    if payload["n_cases"] and not payload["n_done"]:
        first = payload["failures"][0]
        raise WorkFailed(f"every case failed (first: {first['status']}: {first['error']})",
                         payload, "\n".join(lines))
    return payload, "\n".join(lines)


def register(sub):
    """Add ``sweep``."""
    p = sub.add_parser(
        "sweep", help="speed x imbalance sweep (resumable; processes or Dask)",
        description="Order-1 steering-wheel acceleration over a grid of speeds and "
                    "imbalances, each case a separate simulation run serially, on a local "
                    "process pool (--jobs N) or on Dask (--executor dask). Every finished "
                    "case is stored in --out DIR; --resume DIR runs only what is missing. "
                    "See docs/studies.md.")
    p.add_argument("--speeds-mph", default=None, metavar="GRID",
                   type=grid_type("--speeds-mph", positive=True, maximum=200.0),
                   help="speeds, start:stop:step (stop included) or a,b,c (required for a "
                        "new study; --resume D alone reads it from D)")
    p.add_argument("--imbalance-g", default="28", metavar="GRID",
                   type=grid_type("--imbalance-g", minimum=0.0, maximum=5000.0),
                   help="left wheel weight(s) at the rim radius (g), start:stop:step or a,b,c "
                        "(default 28)")
    add_model_option(p)
    add_vehicle(p)
    add_study_options(p)
    add_json(p)
    p.set_defaults(handler=_run)
    register_study_options(p, "sweep")
