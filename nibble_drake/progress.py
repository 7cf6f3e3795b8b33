"""Progress lines with an ETA on stderr, for the long commands.

::

    with Progress(len(speeds), "speed sweep") as progress:
        for v in speeds:
            ...
            progress.update()

writes lines such as ``speed sweep: 3/20 (15%), 4.1 s elapsed, ETA 23 s`` to
stderr: the first update, then at most one line per ``min_interval_s``, and a
final line when the context closes. It never writes to stdout (so ``--json``
output stays one object), and it is silent when the environment variable
``NIBBLE_DRAKE_QUIET`` is ``1`` (or ``quiet=True``).
"""

import os
import sys
import time

__all__ = ["Progress", "SimulatedTimeProgress", "format_seconds"]


def format_seconds(seconds):
    """A short human duration: ``'4.1 s'``, ``'3 min 20 s'``, ``'2 h 05 min'``."""
    if seconds != seconds or seconds == float("inf"):
        return "?"
    s = max(0.0, float(seconds))
    if s < 10:
        return f"{s:.1f} s"
    if s < 60:
        return f"{s:.0f} s"
    if s < 3600:
        return f"{int(s // 60)} min {int(s % 60):02d} s"
    return f"{int(s // 3600)} h {int(s % 3600 // 60):02d} min"


class Progress:
    """Count finished work items and report progress with an ETA on stderr.

    Args:
        total: number of items expected (>= 0; 0 or None: unknown, no ETA).
        label: what is being done, first word of every line.
        min_interval_s: least time between two lines (rate limit), s.
        stream: where to write (default: ``sys.stderr`` at the time of writing;
            never stdout).
        quiet: suppress all output (default: ``NIBBLE_DRAKE_QUIET=1``).
        clock: time source (seconds), for tests.
    """

    def __init__(self, total, label="progress", *, min_interval_s=1.0, stream=None,
                 quiet=None, clock=time.monotonic):
        self.total = int(total) if total else 0
        self.label = str(label)
        self.min_interval_s = float(min_interval_s)
        self._stream = stream
        if quiet is None:
            quiet = os.environ.get("NIBBLE_DRAKE_QUIET", "") == "1"
        self.quiet = bool(quiet)
        self._clock = clock
        self.start = clock()
        self.done = 0
        self._last_write = None
        self._last_done = None
        self.lines_written = 0

    # -------------------------------------------------------------- reporting
    def _out(self):
        stream = self._stream if self._stream is not None else sys.stderr
        if stream is sys.stdout or stream is sys.__stdout__:  # progress never goes to stdout
            stream = sys.stderr if sys.stderr is not sys.stdout else sys.__stderr__
        return stream

    def line(self):
        """The current progress line (without newline)."""
        elapsed = self._clock() - self.start
        text = f"{self.label}: {self.done}"
        if self.total:
            text += f"/{self.total} ({100.0 * self.done / self.total:.0f}%)"
        text += f", {format_seconds(elapsed)} elapsed"
        if self.total and self.done:
            remaining = elapsed / self.done * max(self.total - self.done, 0)
            text += f", ETA {format_seconds(remaining)}"
        return text

    def _write(self, force=False):
        if self.quiet:
            return
        now = self._clock()
        if not force and self._last_write is not None \
                and now - self._last_write < self.min_interval_s:
            return
        self._last_write = now
        self._last_done = self.done
        stream = self._out()
        stream.write(self.line() + "\n")
        stream.flush()
        self.lines_written += 1

    def update(self, n=1):
        """Record ``n`` more finished items; maybe write a line (rate-limited)."""
        self.done += int(n)
        self._write(force=self._last_write is None)

    def close(self):
        """Write the final line (unless quiet, or the last line already said it)."""
        if self._last_done != self.done:
            self._write(force=True)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        return False


class SimulatedTimeProgress:
    """A ``progress(t)`` callback for a time-domain run: lines such as
    ``simulate: 1.50 / 4 s simulated, 6.2 s elapsed, ~10 s left`` on stderr.

    The time left is the wall time per simulated second so far times the simulated time
    still to go (``?`` before any time is simulated). Silent like :class:`Progress` with
    ``NIBBLE_DRAKE_QUIET=1`` (or ``quiet=True``); never writes to stdout.

    Args:
        duration_s: simulated time of the whole run, s.
        label: first word of every line.
        stream, quiet, clock: as :class:`Progress`.
    """

    def __init__(self, duration_s, label="simulate", *, stream=None, quiet=None,
                 clock=time.monotonic):
        self.duration_s = float(duration_s)
        self._progress = Progress(0, label, min_interval_s=0.0, stream=stream, quiet=quiet,
                                  clock=clock)
        self.simulated_s = 0.0

    @property
    def lines_written(self):
        return self._progress.lines_written

    def line(self):
        """The current line (without newline)."""
        p = self._progress
        elapsed = p._clock() - p.start
        t = self.simulated_s
        left = elapsed / t * max(self.duration_s - t, 0.0) if t > 0 else float("nan")
        return (f"{p.label}: {t:.2f} / {self.duration_s:g} s simulated, "
                f"{format_seconds(elapsed)} elapsed, ~{format_seconds(left)} left")

    def __call__(self, t_s):
        """Record that ``t_s`` seconds are simulated and write a line."""
        self.simulated_s = float(t_s)
        p = self._progress
        if p.quiet:
            return
        stream = p._out()
        stream.write(self.line() + "\n")
        stream.flush()
        p.lines_written += 1
