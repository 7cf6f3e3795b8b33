"""``nibble-drake sweep``: the speed x imbalance sweep as a resumable study."""

import argparse

from nibble_drake.analysis.study_models import MODELS, resolve_model
from nibble_drake.analysis.sweep import (
    Study,
    add_study_options,
    product_cases,
    run_study_from_args,
    vehicle_hash,
)
from nibble_drake.commands.common import add_json, add_vehicle, parse_grid, vehicle_from_args
from nibble_drake.errors import InputError


def add_model_option(parser):
    """``--model`` (vehicle, or the stand-in) and the stand-in's hidden delay option."""
    parser.add_argument("--model", choices=list(MODELS), default="vehicle",
                        help="; ".join(f"{m.name}: {m.description}" for m in MODELS.values()))
    # Makes stand-in cases slow, for kill-and-resume tests and timing the machinery.
    parser.add_argument("--standin-delay-s", type=float, default=0.0,
                        help=argparse.SUPPRESS)


def model_fixed(args, model):
    """Fixed keyword arguments of the model's speed case (the vehicle as YAML text)."""
    from nibble_drake.vehicle import dump_vehicle

    vehicle = vehicle_from_args(args)
    fixed = {"vehicle_yaml": dump_vehicle(vehicle)}
    if args.standin_delay_s:
        if model.name == "vehicle":
            raise InputError("--standin-delay-s: only with --model standin-2dof")
        fixed["sleep_s"] = float(args.standin_delay_s)
    return fixed, vehicle_hash(vehicle)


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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = {(r["params"]["imbalance_g"], r["params"]["speed_mph"]): r["result"][key]
             for r in records if r["status"] == "done"}
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for g in imbalances:
        pts = [(s, table[(g, s)]) for s in speeds if (g, s) in table]
        if pts:
            ax.plot(*zip(*pts, strict=True), marker=".", label=f"{g:g} g")
    ax.set_xlabel("speed (mph)")
    ax.set_ylabel("order-1 steering-wheel acceleration (deg/s^2)")
    ax.legend(title="imbalance")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return str(path)


def _run(args):
    from pathlib import Path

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
    outcome = run_study_from_args(study, args, label="sweep")
    records = outcome.records
    directory = args.resume or args.out
    payload = {"model": model.name, **outcome.summary(), "response": model.response,
               "speeds_mph": speeds, "imbalances_g": imbalances,
               "peaks": _peaks(records, speeds, imbalances, model.response),
               "results": [{**r["params"], "status": r["status"], **(r["result"] or {})}
                           for r in records],
               "out": directory, "plots": []}
    if directory is not None:
        payload["plots"].append(_plot(records, speeds, imbalances, model.response,
                                      Path(directory) / "sweep.png",
                                      title=f"model: {model.name}"))
    lines = [f"{model.name}: {payload['n_done']}/{payload['n_cases']} cases done "
             f"({payload['n_computed']} computed now, {payload['n_failed']} failed)"]
    lines += [f"  {p['imbalance_g']:g} g: peak {p['peak']:.1f} deg/s^2 at "
              f"{p['speed_of_peak_mph']:g} mph" for p in payload["peaks"]]
    lines += [f"  failed {f['params']}: {f['error']}" for f in payload["failures"]]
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
    p.add_argument("--speeds-mph", required=True, metavar="GRID",
                   help="speeds, start:stop:step (stop included) or a,b,c")
    p.add_argument("--imbalance-g", required=True, metavar="GRID",
                   help="tire imbalance masses (g), start:stop:step or a,b,c")
    add_model_option(p)
    add_vehicle(p)
    add_study_options(p)
    add_json(p)
    p.set_defaults(handler=_run)
