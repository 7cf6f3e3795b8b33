"""Options and parsing shared by the commands (grids, vehicle, --json, --out)."""

from pathlib import Path

from nibble_drake.errors import InputError
from nibble_drake.parsing import (  # noqa: F401 - re-exported
    deprecated_store_action,
    grid_type,
    integer_type,
    number_type,
    parse_grid,
    parse_number,
    path_type,
    spec_type,
)
from nibble_drake.vehicle import load_vehicle


def add_json(parser):
    """Add ``--json``: print exactly one JSON object on stdout."""
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object on stdout and nothing else")


def add_vehicle(parser):
    """Add ``--vehicle PATH``: a vehicle file merged over the built-in F-150."""
    parser.add_argument("--vehicle", metavar="PATH", default=None, type=path_type("--vehicle"),
                        help="vehicle YAML merged over the built-in 2004 F-150")


def add_out(parser):
    """Add ``--out DIR``: where plots and data files are written."""
    parser.add_argument("--out", metavar="DIR", default=None, type=path_type("--out"),
                        help="directory for plots and data files (created if missing)")


def vehicle_from_args(args):
    """The vehicle named by ``--vehicle`` (or the built-in F-150)."""
    return load_vehicle(getattr(args, "vehicle", None))


def out_dir(args):
    """The ``--out`` directory as a Path (created), or None."""
    if getattr(args, "out", None) is None:
        return None
    path = Path(args.out)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"--out {args.out}: cannot create directory ({e.strerror})") from None
    return path


def write_csv(path, columns):
    """Write ``columns`` (``{name with its unit: values}``, equal lengths) as a CSV file,
    atomically; returns the path as a string. The data behind a plot, beside it."""
    import csv
    import os

    names = list(columns)
    rows = zip(*(list(columns[n]) for n in names), strict=True)
    tmp = Path(path).with_name(f".{Path(path).name}.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        w.writerows([repr(float(v)) if isinstance(v, float) else v for v in row]
                    for row in rows)
    os.replace(tmp, path)
    return str(path)


def load_hsu(path):
    """``--hsu FILE``: the documented HSU mapping (``nibble_drake/systems/force_variation.py``)
    or the JSON output of ``tire-hsu`` (its ``hsu_results``: the last speed of its grid)."""
    import json

    from nibble_drake.systems.force_variation import hsu_results_from_dict, load_hsu_results

    try:
        with open(path) as fh:
            data = json.load(fh)
    except (OSError, UnicodeDecodeError, ValueError):
        data = None  # YAML, or unreadable: the documented loader says why
    if isinstance(data, dict) and "hsu_results" in data:
        return hsu_results_from_dict(data["hsu_results"], f"{path}: hsu_results")
    return load_hsu_results(path)
