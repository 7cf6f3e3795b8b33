"""Errors the CLI reports in one line: bad input (exit code 2), failed work (exit code 3).

docs/cli.md lists the exit codes.
"""


class InputError(ValueError):
    """Bad user input (a file, key, channel or option): the message names it."""


class SimulationError(RuntimeError):
    """A simulation that failed or diverged; the message says where and why."""


class WorkFailed(RuntimeError):
    """The work ran but its result is a failure (every case of a study failed, a tire that
    fails its tolerance, ...): the CLI prints ``payload`` as usual, the message on stderr,
    and exits with code 3.

    Args:
        message: one line for stderr.
        payload: the command's result dict (printed like a success), or None.
        human: its text form without ``--json``, or None.
    """

    def __init__(self, message, payload=None, human=None):
        super().__init__(message)
        self.payload = payload
        self.human = human
