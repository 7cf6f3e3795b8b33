"""Every option of every subcommand refuses bad values before any work (issue 20).

The test walks the argparse tree of ``nibble-drake`` and, for each option of each leaf
command, tries a wrong type, a negative, nan, inf and an empty value. Each must give exit
code 2 with one line on stderr that names the option (a file option may name the file
instead), no traceback, nothing on stdout, within 5 s: errors come before any work. It
runs in-process (``nibble_drake.cli.main``) so the walk stays fast; a watchdog stops a
case that starts working instead of refusing.

Values a user may legitimately give are skipped per option, with the reason, in ``LEGAL``;
flags (no value) are skipped as a whole (``FLAG_REASON``). A new subcommand needs its
minimal valid command line in ``BASE``, a new option with legal odd values an entry in
``LEGAL``: the first test fails until they are added.
"""

import argparse
import signal
import time

import pytest
from cli_helpers import leaf_parsers

from nibble_drake.cli import build_parser, main

LIMIT_S = 5.0

VALUES = {"wrong_type": "abc", "negative": "-1", "nan": "nan", "inf": "inf", "empty": ""}

# Minimal valid command line of each leaf command: (positionals, {option: value}).
BASE = {
    ("vehicle", "show"): ([], {}),
    ("vehicle", "check"): (["vehicle.yaml"], {}),
    ("tire-hsu",): ([], {"--speed-mph": "75"}),
    ("suspension-static",): ([], {}),
    ("suspension-rig",): ([], {"--direction": "vertical"}),
    ("runs", "check"): (["runs"], {}),
    ("runs", "orders"): (["runs"], {}),
    ("runs", "convert"): (["runs"], {"--out": "out"}),
    ("simulate",): ([], {}),
    ("sweep",): ([], {"--speeds-mph": "75"}),
    ("population",): ([], {"--imbalance-mean-g": "10", "--imbalance-sd-g": "5", "--n": "2"}),
    ("steering-rig",): ([], {}),
    ("backbone",): ([], {}),
    ("steering-identify",): ([], {}),
    ("modes",): ([], {}),
    ("frf",): ([], {"--input": "tie_rod_force", "--output": "sw_accel"}),
    ("campbell",): ([], {}),
    ("synth-measured",): ([], {"--effect": "none", "--seed": "0", "--out": "synth"}),
    ("diagnose",): (["runs"], {}),
    ("diagnose-check",): ([], {"--cases": "2", "--seed": "0"}),
    ("plan",): ([], {}),
    ("sensitivity",): ([], {}),
    ("tolerance",): ([], {}),
    ("calibrate",): ([], {"--facts": "thesis"}),
    ("calibrate-check",): ([], {}),
}

ANGLE = "an angle in deg: any finite value, negative included"
DIRECTORY = "any text but the empty one is a directory name"

# (command, option) -> {value kind: why that value is legal}.
LEGAL = {}
for _cmd in (("simulate",), ("sweep",), ("population",)):
    LEGAL[(_cmd, "--imbalance-angle-deg")] = {"negative": ANGLE}
    LEGAL[(_cmd, "--right-imbalance-angle-deg")] = {"negative": ANGLE}
for _opt in ("--imbalance-angle-deg", "--tread-imbalance-angle-deg", "--runout-angle-deg"):
    LEGAL[(("tire-hsu",), _opt)] = {"negative": ANGLE}
for _cmd in (("simulate",), ("sweep",), ("population",), ("tire-hsu",), ("suspension-rig",),
             ("steering-rig",), ("backbone",), ("modes",), ("frf",), ("campbell",),
             ("synth-measured",), ("diagnose",), ("sensitivity",), ("tolerance",),
             ("runs", "convert"), ("calibrate",), ("calibrate-check",)):
    LEGAL[(_cmd, "--out")] = {k: DIRECTORY for k in ("wrong_type", "negative", "nan", "inf")}

# Options that name a file or directory to read: the error line may name the file instead.
PATH_OPTIONS = {"--vehicle", "--hsu", "--resume"}

FLAG_REASON = "a flag: takes no value"


LEAVES = dict(leaf_parsers(build_parser()))


def _options(parser):
    for action in parser._actions:
        if not action.option_strings or isinstance(action, argparse._HelpAction):
            continue
        yield action


CASES = []
SKIPPED = []
for _cmd, _parser in LEAVES.items():
    for _action in _options(_parser):
        _opt = max(_action.option_strings, key=len)
        if _action.nargs == 0:
            SKIPPED.append((_cmd, _opt, "all", FLAG_REASON))
            continue
        legal = LEGAL.get((_cmd, _opt), {})
        for _kind, _value in VALUES.items():
            if _kind in legal:
                SKIPPED.append((_cmd, _opt, _kind, legal[_kind]))
            else:
                CASES.append((_cmd, _opt, tuple(_action.option_strings), _kind, _value))


class _TooSlow(BaseException):
    """Raised by the watchdog: the command started working instead of refusing."""


def _alarm(signum, frame):
    raise _TooSlow()


def _main_within_limit(argv):
    """``main(argv)``'s exit code; the test fails if it is still working after LIMIT_S."""
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, LIMIT_S)
    try:
        return main(argv)
    except _TooSlow:
        pytest.fail(f"{' '.join(argv)!r}: still working after {LIMIT_S:g} s (no refusal)")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def test_every_leaf_command_has_a_base_command_line():
    assert set(LEAVES) == set(BASE), "add the new command's minimal valid argv to BASE"
    for (cmd, opt), legal in LEGAL.items():
        assert cmd in LEAVES, cmd
        opts = {s for a in _options(LEAVES[cmd]) for s in a.option_strings}
        assert opt in opts, f"LEGAL names {opt}, which {' '.join(cmd)} does not have"
        assert set(legal) <= set(VALUES)


def test_the_walk_covers_every_option():
    assert len(CASES) > 400
    # Every skip has a reason; the skipped values are listed for the reader of the report.
    assert all(reason for *_, reason in SKIPPED)


@pytest.mark.parametrize("cmd,opt,strings,kind,value", CASES,
                         ids=[f"{' '.join(c)} {o} {k}" for c, o, _, k, _ in CASES])
def test_bad_value_exits_2_before_any_work(cmd, opt, strings, kind, value, tmp_path,
                                           monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # relative names ("abc", "runs") exist nowhere
    monkeypatch.delenv("NIBBLE_DRAKE_DEBUG", raising=False)
    positionals, base = BASE[cmd]
    argv = [*cmd, *positionals]
    for k, v in base.items():
        if k not in strings:
            argv += [k, v]
    argv.append(f"{opt}={value}")
    start = time.monotonic()
    rc = _main_within_limit(argv)
    elapsed = time.monotonic() - start
    captured = capsys.readouterr()
    assert rc == 2, f"{argv!r}: exit {rc}; stderr {captured.err[-500:]!r}"
    assert elapsed < LIMIT_S
    assert captured.out == ""
    assert "Traceback" not in captured.err
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert len(lines) == 1, f"{argv!r}: {captured.err!r}"
    named = any(s in lines[0] for s in strings)
    if opt in PATH_OPTIONS and value:
        named = named or value in lines[0]
    assert named, f"{argv!r}: the error does not name {opt}: {lines[0]!r}"


# Positional paths: every leaf command that reads files named on its command line.
def _write(tmp, name, data):
    (tmp / name).write_bytes(data)
    return name


PATH_KINDS = {
    "missing": lambda tmp: "nowhere/such.json",
    "empty": lambda tmp: "",
    "empty_directory": lambda tmp: (tmp / "empty").mkdir() or "empty",
    "empty_file": lambda tmp: _write(tmp, "blank.json", b""),
    "not_text": lambda tmp: _write(tmp, "noise.json", bytes(range(256)) * 4),
    "wrong_content": lambda tmp: _write(tmp, "list.json", b"[1, 2, 3]\n"),
}
PATH_CASES = [(cmd, kind) for cmd, (positionals, _) in BASE.items() if positionals
              for kind in PATH_KINDS]


def test_the_path_walk_covers_every_command_with_positionals():
    commands = {cmd for cmd, parser in LEAVES.items()
                if any(not a.option_strings and a.dest not in ("help",)
                       for a in parser._actions)}
    assert commands == {cmd for cmd, _ in PATH_CASES}, "add the command's paths to BASE"


@pytest.mark.parametrize("cmd,kind", PATH_CASES,
                         ids=[f"{' '.join(c)} {k}" for c, k in PATH_CASES])
def test_bad_path_exits_2_naming_it(cmd, kind, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("NIBBLE_DRAKE_DEBUG", raising=False)
    path = PATH_KINDS[kind](tmp_path)
    _, base = BASE[cmd]
    argv = [*cmd, path]
    for k, v in base.items():
        argv += [k, v]
    rc = _main_within_limit(argv)
    captured = capsys.readouterr()
    assert rc == 2, f"{argv!r}: exit {rc}; stderr {captured.err[-500:]!r}"
    assert captured.out == ""
    assert "Traceback" not in captured.err
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert len(lines) == 1, f"{argv!r}: {captured.err!r}"
    if path:
        assert path in lines[0], f"{argv!r}: the error does not name {path!r}: {lines[0]!r}"
    else:
        assert "empty" in lines[0], lines[0]
