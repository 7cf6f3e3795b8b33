"""Errors that mean "bad input", reported by the CLI in one line with exit code 2."""


class InputError(ValueError):
    """Bad user input (a file, key, channel or option): the message names it."""


class SimulationError(RuntimeError):
    """A simulation that failed or diverged; the message says where and why."""
