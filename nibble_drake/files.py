"""Writing files: the mode a plainly written file gets, and atomic writes.

Every file the package writes appears complete or not at all (temporary file in the same
directory, fsync, ``os.replace``) and with the mode ``open(path, "w")`` would give it
(0666 less the umask), whichever module writes it: the files of one output alike.
"""

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write_bytes", "default_file_mode"]


def default_file_mode():
    """The mode ``open(path, "w")`` gives a new file (0666 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_bytes(path, write, *, fsync=True):
    """Write ``path`` atomically: ``write(fh)`` fills a temporary file (binary) in the same
    directory, which then replaces ``path``; its mode is :func:`default_file_mode`'s
    (``mkstemp`` alone makes 0600). ``fsync`` also makes it survive a host crash."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, default_file_mode())
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            if fsync:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
