"""Numeric option text: grids (``start:stop:step``, ``a,b,c``, ``a``) and single numbers.

Shared by the commands (:mod:`nibble_drake.commands.common` re-exports both) and the generic
study driver (``python -m nibble_drake.analysis.studies.sweep``), so it sits below both;
it imports nothing of the package but :mod:`nibble_drake.errors`.
"""

import math

import numpy as np

from nibble_drake.errors import InputError


def parse_grid(spec, option, *, minimum=None, maximum=None, positive=False):
    """Parse a grid option: ``start:stop:step`` (stop included), ``a,b,c`` or ``a``.

    Args:
        spec: the option's text.
        option: the option's name, for error messages (e.g. ``--speeds-mph``).
        minimum, maximum: allowed range (inclusive) of every value.
        positive: require every value > 0.

    Returns:
        A numpy array of floats.

    Raises:
        InputError: naming the option and what was expected.
    """
    text = str(spec).strip()
    expected = f"{option}: expected start:stop:step, a comma list or a number, got {spec!r}"
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise InputError(expected)
            start, stop, step = parts
            if not all(math.isfinite(p) for p in parts):
                raise InputError(f"{option}: values must be finite, got {spec!r}")
            if step <= 0:
                raise InputError(f"{option}: step must be > 0, got {step:g}")
            if stop < start:
                raise InputError(f"{option}: stop {stop:g} is below start {start:g}")
            count = (stop - start) / step
            if not count < 100000:  # also an overflowing (inf) count
                raise InputError(f"{option}: {spec!r} gives too many points (at most 100000)")
            n = int(math.floor(count + 1e-9)) + 1
            values = start + step * np.arange(n)
        else:
            values = np.array([float(p) for p in text.split(",") if p.strip() != ""])
            if values.size == 0:
                raise InputError(expected)
    except InputError:
        raise  # a specific message (InputError is a ValueError too)
    except ValueError:
        raise InputError(expected) from None
    if not np.all(np.isfinite(values)):
        raise InputError(f"{option}: values must be finite, got {spec!r}")
    if positive and np.any(values <= 0):
        raise InputError(f"{option}: values must be > 0, got {spec!r}")
    if minimum is not None and np.any(values < minimum):
        raise InputError(f"{option}: values must be >= {minimum:g}, got {spec!r}")
    if maximum is not None and np.any(values > maximum):
        raise InputError(f"{option}: values must be <= {maximum:g}, got {spec!r}")
    with np.errstate(over="ignore", invalid="ignore"):  # rounding huge values overflows
        rounded = np.round(values, 12)
    return np.where(np.isfinite(rounded), rounded, values)


def parse_number(spec, option, *, minimum=None, maximum=None, positive=False):
    """Parse one finite number with the same rules as :func:`parse_grid`."""
    values = parse_grid(spec, option, minimum=minimum, maximum=maximum, positive=positive)
    if values.size != 1:
        raise InputError(f"{option}: expected one number, got {spec!r}")
    return float(values[0])


# ----------------------------------------------------------------------------------------
# argparse types: every option checked while the command line is parsed, before any work


def _type_error(error, option):
    import argparse

    message = str(error)
    prefix = f"{option}: "
    return argparse.ArgumentTypeError(message[len(prefix):] if message.startswith(prefix)
                                      else message)


def number_type(option, *, value=False, **limits):
    """An argparse ``type`` checking one number as :func:`parse_number` does.

    Returns the option's text (the handler parses it again, cheaply) or, with
    ``value=True``, the float. The error names the option (argparse adds it).
    """
    def check(text):
        try:
            number = parse_number(text, option, **limits)
        except InputError as e:
            raise _type_error(e, option) from None
        return number if value else text

    check.__name__ = "number"
    return check


def grid_type(option, **limits):
    """An argparse ``type`` checking a grid as :func:`parse_grid` does; returns the text."""
    def check(text):
        try:
            parse_grid(text, option, **limits)
        except InputError as e:
            raise _type_error(e, option) from None
        return text

    check.__name__ = "grid"
    return check


def integer_type(option, *, minimum=None, maximum=None, power_of_two=False):
    """An argparse ``type`` for an integer (``2.5``, ``nan`` or ``1e3`` are refused)."""
    def check(text):
        import argparse

        try:
            n = int(str(text).strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if minimum is not None and n < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {n}")
        if maximum is not None and n > maximum:
            raise argparse.ArgumentTypeError(f"expected an integer <= {maximum}, got {n}")
        if power_of_two and n and (n < 4 or n & (n - 1)):
            raise argparse.ArgumentTypeError(f"expected 0 or a power of two >= 4, got {n}")
        return n

    check.__name__ = "integer"
    return check


def path_type(option):
    """An argparse ``type`` for a file or directory name: anything but the empty text."""
    def check(text):
        import argparse

        if not str(text).strip():
            raise argparse.ArgumentTypeError("expected a path, got an empty value")
        return text

    check.__name__ = "path"
    return check


def spec_type(parse, option):
    """An argparse ``type`` running ``parse(text)`` (raising InputError) as a check."""
    def check(text):
        try:
            parse(text)
        except InputError as e:
            raise _type_error(e, option) from None
        return text

    check.__name__ = "spec"
    return check


def deprecated_store_action():
    """An argparse ``action`` for an option with old spellings kept for one release.

    ``add_argument("--new", "--Old", action=deprecated_store_action(), deprecated=["--Old"])``:
    the old spelling still works and prints one warning line on stderr naming the new one.
    """
    import argparse
    import sys

    class StoreDeprecated(argparse._StoreAction):
        def __init__(self, option_strings, dest, deprecated=(), **kwargs):
            super().__init__(option_strings, dest, **kwargs)
            self.deprecated = tuple(deprecated)

        def __call__(self, parser, namespace, values, option_string=None):
            if option_string in self.deprecated:
                new = next(s for s in self.option_strings if s not in self.deprecated)
                sys.stderr.write(f"{parser.prog}: warning: {option_string} is deprecated, use "
                                 f"{new} (the old spelling is kept for one release)\n")
            super().__call__(parser, namespace, values, option_string)

    return StoreDeprecated
