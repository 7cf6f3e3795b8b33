"""Readers of a run's data file: CSV (``time_s,<channel>,...``) and MATLAB ``.mat``.

:func:`run_files` finds a run's two files (NAME.json and its data file: CSV, MAT, or a
logger's MDF / TDMS file, read by :mod:`~nibble_drake.analysis.gap.io.loggers`). The
CSV and MAT readers each return ``(time, {column name: values}, line numbers or None)`` in the
file's units, raising :class:`RunFileError` naming the file, the line or the
variable. Channel-name, unit and consistency rules are applied by
:func:`nibble_drake.analysis.gap.io.runs.load_run`.
"""

import csv
import io
import re
from pathlib import Path

import numpy as np

from nibble_drake.analysis.gap.io.channels import CHANNELS, RunFileError, unknown_channel

__all__ = ["DATA_SUFFIXES", "TIME_NAMES_MAT", "read_csv_columns", "read_mat_columns",
           "run_files"]

DATA_SUFFIXES = (".csv", ".mat", ".mf4", ".mdf", ".dat", ".tdms")
"""A run's data file beside NAME.json (lower or upper case), in the order of preference
when several exist: CSV, MAT, then the loggers' MDF 4, MDF 3 (.mdf, .dat) and TDMS."""

TIME_NAMES_MAT = ("time_s", "time", "t")
"""Accepted names (case-insensitive) of the time variable in a .mat file (seconds)."""


# -------------------------------------------------------------------- files
def run_files(path):
    """(NAME.json, the data file, warnings) for NAME.json, NAME.<data suffix> or NAME."""
    p = Path(path)
    if p.is_dir():
        raise RunFileError(f"{p}: is a directory (give NAME.json, or use load_runs)")
    suffix = p.suffix.lower()
    if suffix in DATA_SUFFIXES:
        js = p.with_suffix(".json")
        if not p.exists():
            raise RunFileError(f"{p}: no such file")
        if not js.exists():
            raise RunFileError(f"{p}: no metadata file {js.name} beside it")
        return js, p, []
    js = p if suffix == ".json" else Path(str(p) + ".json")
    if not js.exists():
        raise RunFileError(f"{p}: no such file")
    stem = str(js.with_suffix(""))
    found = [Path(stem + s) for s in DATA_SUFFIXES if Path(stem + s).exists()]
    found += [Path(stem + s.upper()) for s in DATA_SUFFIXES
              if Path(stem + s.upper()).exists() and Path(stem + s.upper()) not in found]
    if not found:
        name = Path(stem).name
        raise RunFileError(f"{js}: no data file {name}.csv or {name}.mat beside it (nor a "
                           f"logger file {name}.mf4, .mdf, .dat or .tdms)")
    warnings = [] if len(found) == 1 else [
        f"both {found[0].name} and {', '.join(q.name for q in found[1:])} exist; read "
        f"{found[0].name}"]
    return js, found[0], warnings


# ---------------------------------------------------------------------- CSV
def _read_csv(path):
    """Return (header names, 2-D float array rows x columns, line numbers)."""
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as e:
        raise RunFileError(f"{path}: cannot read ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise RunFileError(f"{path}: not UTF-8 text") from None
    if "\x00" in text:
        raise RunFileError(f"{path}: not a text CSV file (NUL bytes)")
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines())
             if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise RunFileError(f"{path}: empty file (expected a header time_s,<channel>,...)")
    try:
        header = next(csv.reader([lines[0][1]]))
    except csv.Error as e:
        raise RunFileError(f"{path}: line {lines[0][0]}: bad CSV header ({e})") from None
    header = [h.strip().strip('"').strip() for h in header]
    if len(header) > 1 and header[-1] == "":  # a trailing comma (spreadsheet exports)
        header = header[:-1]
    width = len(header)
    body = lines[1:]
    if not body:
        raise RunFileError(f"{path}: no data rows after the header")
    try:
        values = np.loadtxt(io.StringIO("\n".join(ln for _, ln in body)), delimiter=",",
                            dtype=float, ndmin=2, comments=None)
        if values.shape[1] != width:
            raise ValueError("width")
    except ValueError:
        values = _slow_rows(path, header, body)
    return header, values, [n for n, _ in body]


def _slow_rows(path, header, body):
    """Row-by-row parse that names the first bad line and column."""
    rows = []
    for lineno, line in body:
        try:
            cells = next(csv.reader([line]))
        except csv.Error as e:
            raise RunFileError(f"{path}: line {lineno}: bad CSV ({e})") from None
        if len(cells) == len(header) + 1 and cells[-1].strip() == "":
            cells = cells[:-1]  # a trailing comma
        if len(cells) != len(header):
            raise RunFileError(f"{path}: line {lineno}: expected {len(header)} values (as in "
                               f"the header), got {len(cells)}")
        row = []
        for name, cell in zip(header, cells, strict=True):
            c = cell.strip().strip('"').strip()
            if c == "":
                raise RunFileError(f"{path}: line {lineno}, column '{name}': empty value")
            try:
                row.append(float(c))
            except ValueError:
                raise RunFileError(f"{path}: line {lineno}, column '{name}': not a number "
                                   f"{c[:30]!r}") from None
        rows.append(row)
    return np.array(rows, dtype=float)


def read_csv_columns(path):
    """(time, columns, line numbers) of a CSV data file."""
    header, values, linenos = _read_csv(path)
    seen = set()
    for h in header:
        if h in seen:
            raise RunFileError(f"{path}: column '{h[:60]}' appears twice in the header")
        seen.add(h)
    time_cols = [i for i, h in enumerate(header) if h.lower() == "time_s"]
    if not time_cols:
        raise RunFileError(f"{path}: no time column (expected a header column 'time_s', "
                           f"got {', '.join(repr(h[:30]) for h in header[:4])})")
    it = time_cols[0]
    cols = {h: values[:, i] for i, h in enumerate(header) if i != it}
    return values[:, it], cols, linenos


# ---------------------------------------------------------------------- MAT
def read_mat_columns(path):
    """(time, variables, None) of a .mat data file (flat or ControlDesk struct)."""
    from scipy import io as sio

    try:
        data = sio.loadmat(str(path), squeeze_me=True, struct_as_record=False,
                           mat_dtype=False)
    except NotImplementedError:
        raise RunFileError(f"{path}: MATLAB v7.3 (HDF5) files are not supported; export "
                           "as MATLAB v7 or earlier (or CSV)") from None
    except OSError as e:
        raise RunFileError(f"{path}: cannot read ({e.strerror or e})") from None
    except Exception as e:  # noqa: BLE001 - scipy raises many kinds on corrupt files
        raise RunFileError(f"{path}: not a readable MATLAB .mat file "
                           f"({type(e).__name__})") from None
    variables = {k: v for k, v in data.items() if not k.startswith("__")}
    if len(variables) == 1:
        only = next(iter(variables.values()))
        if hasattr(only, "_fieldnames") and {"X", "Y"} <= set(only._fieldnames):
            variables = _controldesk_struct(path, only)
    time_keys = [k for k in variables if k.lower() in TIME_NAMES_MAT]
    if not time_keys:
        raise RunFileError(f"{path}: no time variable (expected one of "
                           f"{', '.join(TIME_NAMES_MAT)}, in seconds)")
    if len(time_keys) > 1:
        raise RunFileError(f"{path}: more than one time variable ({', '.join(time_keys)})")
    for key in variables:
        if key not in time_keys and key not in CHANNELS:
            raise RunFileError(f"{path}: variable: {unknown_channel(key)}")
    arrays = {key: _mat_vector(path, key, value) for key, value in variables.items()}
    time = arrays.pop(time_keys[0])
    for key, arr in arrays.items():
        if arr.size != time.size:
            raise RunFileError(f"{path}: variable '{key}' has {arr.size} samples, the time "
                               f"variable has {time.size}")
    return time, arrays, None


def _mat_vector(path, key, value):
    arr = np.asarray(value)
    if arr.dtype.kind not in "biuf" or arr.dtype.kind == "b":
        raise RunFileError(f"{path}: variable '{key[:60]}' is not a real numeric vector")
    arr = np.atleast_1d(np.squeeze(arr)).astype(float)
    if arr.ndim != 1:
        raise RunFileError(f"{path}: variable '{key[:60]}' is not a vector "
                           f"(shape {arr.shape})")
    return arr


def _controldesk_struct(path, rec):
    """Variables from a ControlDesk recorder struct: X.Data = time, Y(k).Name / .Data."""
    out = {}
    x = rec.X
    x = x[0] if isinstance(x, np.ndarray) and x.size else x
    if not hasattr(x, "Data"):
        raise RunFileError(f"{path}: ControlDesk struct without X.Data (the time axis)")
    out["time"] = x.Data
    ys = np.atleast_1d(rec.Y)
    for y in ys:
        if not (hasattr(y, "Name") and hasattr(y, "Data")):
            raise RunFileError(f"{path}: ControlDesk struct entry Y without Name and Data")
        name = re.split(r"[/\\]", str(y.Name).strip().strip('"'))[-1].strip().strip('"')
        if name in out:
            raise RunFileError(f"{path}: channel '{name[:60]}' appears twice")
        out[name] = y.Data
    return out
