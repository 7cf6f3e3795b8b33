"""The ``nibble-drake`` command line.

Each command lives in a module of :mod:`nibble_drake.commands` that adds its
sub-parser and a handler returning a result dict. This module owns what every
command shares: ``--json`` (exactly one JSON object on stdout, nothing else),
progress and messages on stderr, and one-line errors with exit code 2 for bad
input (never a traceback).
"""

import argparse
import contextlib
import importlib
import json
import math
import os
import sys

import numpy as np

from nibble_drake.errors import InputError, SimulationError

# Modules under nibble_drake.commands; each has register(subparsers).
COMMAND_MODULES = [
    "vehicle",
    "tire_hsu",
    "suspension",
    "runs",
    "simulate",
    "sweep",
    "population",
    "steering",
    "linear",
    "gap",
    "studies",
]

EXIT_BAD_INPUT = 2
EXIT_FAILURE = 1


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are a single line on stderr, exit 2."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(EXIT_BAD_INPUT)


def _jsonable(obj):
    """Convert numpy scalars/arrays and non-finite floats to JSON-safe values."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        value = float(obj)
        return value if math.isfinite(value) else None
    return obj


def build_parser():
    """The argument parser with every registered command."""
    parser = _Parser(
        prog="nibble-drake",
        description="Predict and explain steering nibble: tire nonuniformity through "
                    "suspension, tie rods and rack to the steering wheel. SI inside; "
                    "options carry their unit in the name (--speed-mph, --imbalance-g).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMAND_MODULES:
        module = importlib.import_module(f"nibble_drake.commands.{name}")
        module.register(sub)
    return parser


def main(argv=None):
    """Entry point of the ``nibble-drake`` console script; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # usage errors (exit 2, one line) and --help (exit 0)
        return e.code if isinstance(e.code, int) else EXIT_BAD_INPUT
    want_json = getattr(args, "json", False)
    try:
        # Anything a handler (or a library it calls) prints goes to stderr, so
        # stdout carries only the final result.
        with contextlib.redirect_stdout(sys.stderr):
            result = args.handler(args)
    except InputError as e:
        sys.stderr.write(f"nibble-drake {args.command}: error: {e}\n")
        return EXIT_BAD_INPUT
    except SimulationError as e:
        sys.stderr.write(f"nibble-drake {args.command}: simulation failed: {e}\n")
        return EXIT_FAILURE
    except KeyboardInterrupt:
        sys.stderr.write(f"nibble-drake {args.command}: interrupted\n")
        return 130
    except Exception as e:  # noqa: BLE001 - never a traceback for the user
        if os.environ.get("NIBBLE_DRAKE_DEBUG"):
            raise
        first = str(e).splitlines()[0] if str(e) else ""
        sys.stderr.write(f"nibble-drake {args.command}: internal error: "
                         f"{type(e).__name__}: {first} (set NIBBLE_DRAKE_DEBUG=1 for "
                         "the traceback)\n")
        return EXIT_FAILURE
    if result is None:
        return 0
    payload, human = result if isinstance(result, tuple) else (result, None)
    if want_json:
        sys.stdout.write(json.dumps(_jsonable(payload), allow_nan=False) + "\n")
    else:
        sys.stdout.write((human if human is not None else
                          json.dumps(_jsonable(payload), indent=2)) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
