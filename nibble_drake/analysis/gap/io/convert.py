"""``runs convert``: measured runs (logger files through a channel map, or any run) written
as ``nibble-run/1`` (NAME.json + NAME.csv), all of them or none.

A converted campaign is archived and diagnosed without the optional ``mdf`` extra: each
run is read by :func:`~nibble_drake.analysis.gap.io.runs.load_run` (mapped, units
resolved, resampled onto one time base, angles unwrapped) and written by
:func:`~nibble_drake.analysis.gap.io.runs.write_run` in the units it was logged in (the
map's sign applied). The runs are written into a temporary directory beside ``out``,
which is renamed to ``out`` only when every run is written: an error leaves nothing.
"""

import os
import shutil
import tempfile
from pathlib import Path

from nibble_drake.analysis.gap.io.runs import load_runs, write_run
from nibble_drake.errors import InputError

__all__ = ["convert_runs"]


def _check_out(out, option):
    if out.exists() and not out.is_dir():
        raise InputError(f"{option} {out}: not a directory")
    if out.is_dir() and any(out.iterdir()):
        raise InputError(f"{option} {out}: not empty; choose an empty or new directory "
                         "(converted runs never replace files)")


def convert_runs(paths_or_dirs, out, channel_map=None, *, option="--out"):
    """Read runs (files or directories, any format) and write them as ``nibble-run/1``.

    Args:
        paths_or_dirs: run files or directories (as :func:`~.runs.load_runs` takes them).
        out: the directory to write (new, or empty).
        channel_map: a :class:`~.mapping.ChannelMap` for logger files, or None.
        option: the option naming ``out``, for messages.

    Returns:
        One dict per run: ``name``, ``source`` (the file read), ``json`` and ``data`` (the
        files written), ``unmapped_channels`` (logger channels the map left out).

    Raises:
        InputError: on a bad run, map or ``out`` (nothing is written then).
    """
    out = Path(out)
    _check_out(out, option)
    runs = load_runs(paths_or_dirs, channel_map)
    by_name = {}
    for run in runs:
        if run.name in by_name:
            raise InputError(f"{run.source}: a run named {run.name!r} is also read from "
                             f"{by_name[run.name].source}; convert them into separate "
                             "directories")
        by_name[run.name] = run
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial",
                                    dir=out.parent))
    except OSError as e:
        raise InputError(f"{option} {out}: cannot create directory ({e.strerror})") from None
    try:
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o777 & ~mask)  # mkdtemp makes 0700; a plain mkdir would not
        for run in runs:
            write_run(run, tmp / run.name, data_format="csv")
        _check_out(out, option)  # still new or empty
        if out.is_dir():
            out.rmdir()
        os.rename(tmp, out)
    except OSError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        raise InputError(f"{option} {out}: cannot write ({e.strerror or e})") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return [{"name": r.name, "source": str(r.source), "json": str(out / f"{r.name}.json"),
             "data": str(out / f"{r.name}.csv"),
             "unmapped_channels": list((r.logger or {}).get("unmapped", []))} for r in runs]
