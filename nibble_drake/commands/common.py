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
    """Add ``--vehicle PATH``: a vehicle file merged over the built-in F-150, or a
    built-in vehicle's name (``f150``, ``f150-calibrated``)."""
    parser.add_argument("--vehicle", metavar="PATH", default=None, type=path_type("--vehicle"),
                        help="vehicle YAML merged over the built-in 2004 F-150 (published "
                             "values), or a built-in: f150 (the same), f150-calibrated "
                             "(calibrated to the thesis's measured facts, "
                             "docs/calibration.md)")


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
    import io

    from nibble_drake.files import atomic_write_bytes

    names = list(columns)
    rows = zip(*(list(columns[n]) for n in names), strict=True)
    text = io.StringIO(newline="")
    w = csv.writer(text)
    w.writerow(names)
    w.writerows([repr(float(v)) if isinstance(v, float) else v for v in row] for row in rows)
    atomic_write_bytes(path, lambda fh: fh.write(text.getvalue().encode()))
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


GIVEN = "_given_options"
"""Attribute of the parsed arguments: the dests of the options the command line gave
(set by :func:`nibble_drake.cli.main`), so an option restated at its default value still
counts as given (and is refused where the chosen model ignores it)."""


def given(args, dest):
    """True when the command line gave the option of ``dest`` (at any value, its default
    included). Without the record (a handler called directly), an option counts as given
    when its value is not None."""
    record = getattr(args, GIVEN, None)
    if record is None:
        return getattr(args, dest, None) is not None
    return dest in record


def given_dests(parser, words):
    """The dests of the options among ``words`` (the leaf command's arguments), with
    argparse's unique-prefix abbreviations and ``--opt=value`` resolved."""
    strings = parser._option_string_actions
    longs = [s for s in strings if s.startswith("--")]
    dests = set()
    for word in words:
        if word == "--":
            break
        if not word.startswith("-") or word == "-" or _is_number(word):
            continue
        name = word.split("=", 1)[0]
        action = strings.get(name)
        if action is None and name.startswith("--"):
            matches = [s for s in longs if s.startswith(name)]
            action = strings[matches[0]] if len(matches) == 1 else None
        if action is not None:
            dests.add(action.dest)
    return frozenset(dests)


def _is_number(word):
    try:
        float(word)
    except ValueError:
        return False
    return True
