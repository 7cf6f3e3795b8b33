"""The ``nibble-drake`` command line.

Each command lives in a module of :mod:`nibble_drake.commands` that adds its
sub-parser and a handler returning a result dict. This module owns what every
command shares: ``--json`` (exactly one JSON object on stdout, nothing else),
progress and messages on stderr, one-line errors, and the exit codes of docs/cli.md:
0 success, 1 internal error (a bug), 2 bad input (never a traceback), 3 the work ran and
failed (a simulation that failed, every case of a study failed, a tire that fails its
tolerance), 130 interrupted. Bare ``nibble-drake`` (or a bare command group) prints its
help and exits 0.
"""

import argparse
import contextlib
import importlib
import json
import math
import os
import sys

import numpy as np

from nibble_drake import __version__
from nibble_drake.commands.common import GIVEN, given_dests
from nibble_drake.errors import InputError, SimulationError, WorkFailed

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
    "calibrate",
    "calibrate_check",
]

EXIT_OK = 0
EXIT_FAILURE = 1  # internal error: a bug, reported with its type (NIBBLE_DRAKE_DEBUG=1)
EXIT_BAD_INPUT = 2
EXIT_FAILED = 3  # the work ran and its result is a failure
EXIT_INTERRUPTED = 130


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
    parser.add_argument("--version", action="version", version=f"nibble-drake {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMAND_MODULES:
        module = importlib.import_module(f"nibble_drake.commands.{name}")
        module.register(sub)
    return parser


def _walk(parser, argv):
    """Follow ``argv``'s leading command names down the parser tree: the parser reached,
    the number of words used, and whether it is a command group (has subcommands)."""
    node, k = parser, 0
    while True:
        subs = [a for a in node._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs or k == len(argv) or argv[k] not in subs[0].choices:
            return node, k, bool(subs)
        node, k = subs[0].choices[argv[k]], k + 1


def _bare_group(parser, argv):
    """The parser whose help a bare ``nibble-drake [GROUP]`` asks for, or None."""
    node, used, group = _walk(parser, argv)
    return node if group and used == len(argv) else None


def _leaf(parser, argv):
    """The leaf command's parser and the words after its name."""
    node, used, _ = _walk(parser, argv)
    return node, argv[used:]


def _write(payload, human, want_json):
    if want_json:
        sys.stdout.write(json.dumps(_jsonable(payload), allow_nan=False) + "\n")
    else:
        sys.stdout.write((human if human is not None else
                          json.dumps(_jsonable(payload), indent=2)) + "\n")


def _say_where_written(command, payload):
    """One line on stderr naming the files a command wrote (its ``files`` and ``plots``)."""
    if not isinstance(payload, dict):
        return
    files = []
    for key in ("files", "plots"):
        value = payload.get(key)
        if isinstance(value, list):
            files += [str(f) for f in value if str(f) not in files]
    if files:
        folders = sorted({os.path.dirname(f) or "." for f in files})
        sys.stderr.write(f"nibble-drake {command}: wrote {len(files)} file(s) in "
                         f"{', '.join(folders)}: {', '.join(os.path.basename(f) for f in files)}"
                         "\n")


def main(argv=None):
    """Entry point of the ``nibble-drake`` console script; returns the exit code."""
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    bare = _bare_group(parser, argv)
    if bare is not None:  # bare nibble-drake, or a command group without its action
        bare.print_help(sys.stdout)
        return EXIT_OK
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # usage errors (exit 2, one line) and --help (exit 0)
        return e.code if isinstance(e.code, int) else EXIT_BAD_INPUT
    leaf, words = _leaf(parser, argv)
    setattr(args, GIVEN, given_dests(leaf, words))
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
        return EXIT_FAILED
    except WorkFailed as e:
        if e.payload is not None:
            _write(e.payload, e.human, want_json)
        sys.stderr.write(f"nibble-drake {args.command}: failed: {e}\n")
        return EXIT_FAILED
    except KeyboardInterrupt:
        sys.stderr.write(f"nibble-drake {args.command}: interrupted\n")
        return EXIT_INTERRUPTED
    except Exception as e:  # noqa: BLE001 - never a traceback for the user
        if os.environ.get("NIBBLE_DRAKE_DEBUG"):
            raise
        first = str(e).splitlines()[0] if str(e) else ""
        sys.stderr.write(f"nibble-drake {args.command}: internal error: "
                         f"{type(e).__name__}: {first} (set NIBBLE_DRAKE_DEBUG=1 for "
                         "the traceback)\n")
        return EXIT_FAILURE
    if result is None:
        return EXIT_OK
    payload, human = result if isinstance(result, tuple) else (result, None)
    _write(payload, human, want_json)
    _say_where_written(args.command, payload)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
