"""The result store: ``study.json`` manifest, ``cases/<id>.json`` per case, ``results.csv``.

Every write is atomic (temporary file in the same directory, fsync, ``os.replace``), so a
run killed at any moment leaves only complete files. Format and resume rules:
``docs/studies.md``.
"""

import contextlib
import csv
import io
import json
import math
import time
from pathlib import Path

from nibble_drake.analysis.studies.cases import _to_json
from nibble_drake.errors import InputError
from nibble_drake.files import atomic_write_bytes


def _atomic_write_text(path, text, *, fsync=True):
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`nibble_drake.files.atomic_write_bytes`:
    complete or absent after any process death, the mode of a plainly written file)."""
    atomic_write_bytes(path, lambda fh: fh.write(text.encode("utf-8")), fsync=fsync)


def _short(value, n=60):
    text = repr(value)
    return text if len(text) <= n else text[:n - 3] + "..."


class ResultStore:
    """A directory of results: ``study.json``, ``cases/<id>.json``, ``results.csv``.

    Open it with :meth:`open` (new study) or ``open(study, resume=True)``. Each finished
    case is written at once and atomically, so a killed run leaves only complete files.
    """

    def __init__(self, directory, *, option="--out", fsync_cases=False):
        """``fsync_cases``: also fsync each case file (about 4 ms each here). Off by default:
        a case file garbled by a host crash (not a process kill) is unreadable JSON and is
        simply run again on resume; the manifest is always fsynced."""
        self.dir = Path(directory)
        self.fsync_cases = fsync_cases
        self.option = option
        self.cases_dir = self.dir / "cases"
        self._lock_file = None

    @property
    def manifest_path(self):
        return self.dir / "study.json"

    def read_manifest(self):
        """The stored manifest dict, or None when there is none."""
        if not self.manifest_path.exists():
            return None
        try:
            return json.loads(self.manifest_path.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise InputError(f"{self.option} {self.dir}: unreadable study.json ({e})") from None

    def check(self, study, *, resume=False):
        """Raise :class:`InputError` unless ``study`` may be started (new) or resumed here.

        New: the directory must not already hold a study. Resume: it must hold this
        study's manifest (same name, case function, fixed arguments, cases, meta and code
        hash); the error names the entries that differ. Returns the manifest to write.
        """
        stored = self.read_manifest()
        wanted = study.manifest()
        if resume:
            if stored is None:
                raise InputError(f"{self.option} {self.dir}: no study.json, nothing to resume")
            diff = [k for k in sorted(set(wanted) | set(stored))
                    if k != "created_utc" and stored.get(k) != wanted.get(k)]
            if diff:
                details = "; ".join(f"{k}: stored {_short(stored.get(k))}, now "
                                    f"{_short(wanted.get(k))}" for k in diff[:3])
                raise InputError(f"{self.option} {self.dir}: holds a different study "
                                 f"({details})")
        elif stored is not None:
            raise InputError(f"{self.option} {self.dir}: already holds a study "
                             f"({stored.get('name')!r}); use --resume {self.dir} to "
                             "finish it or choose another directory")
        return wanted

    def open(self, study, *, resume=False):
        """Prepare the directory for ``study`` (see :meth:`check`) and lock it."""
        self.check(study, resume=resume)
        try:
            self.cases_dir.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise InputError(f"{self.option} {self.dir}: cannot create ({e.strerror})") \
                from None
        self._lock()
        try:
            wanted = self.check(study, resume=resume)  # again, now that we hold the lock
        except InputError:
            self.close()
            raise
        if not resume:
            wanted["created_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
            _atomic_write_text(self.manifest_path, json.dumps(wanted, indent=2) + "\n")
        for leftover in self.cases_dir.glob(".*.tmp"):
            with contextlib.suppress(OSError):
                leftover.unlink()
        return self

    def _lock(self):
        """Hold an exclusive ``flock`` on ``DIR/.lock`` (released on close or process death),
        so two runs never write the same directory."""
        if self._lock_file is not None:
            return
        f = open(self.dir / ".lock", "a+")  # noqa: SIM115 - held until close()
        try:
            import fcntl

            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # no fcntl (Windows): no lock
            pass
        except OSError:
            f.close()
            raise InputError(f"{self.option} {self.dir}: in use by another running study") \
                from None
        self._lock_file = f

    def close(self):
        """Release the directory lock."""
        if self._lock_file is not None:
            self._lock_file.close()
            self._lock_file = None

    def path(self, case):
        return self.cases_dir / f"{case.id}.json"

    def write(self, case, record):
        """Write one case's record atomically; returns the stored dict."""
        stored = {"id": case.id, "params": case.to_json(), **record,
                  "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
        if not math.isfinite(stored.get("wall_time_s", 0.0)):
            stored["wall_time_s"] = None
        _atomic_write_text(self.path(case), json.dumps(stored, allow_nan=False) + "\n",
                           fsync=self.fsync_cases)
        return stored

    def read(self, case):
        """The stored record of ``case``, or None if it has none (or it is unreadable)."""
        p = self.path(case)
        try:
            record = json.loads(p.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            return None
        ok = isinstance(record, dict) and record.get("id") == case.id and "status" in record
        return record if ok else None

    def records(self, cases):
        """Stored records for ``cases`` (None where missing), in order."""
        return [self.read(c) for c in cases]

    def write_csv(self, cases, path=None):
        """Write ``results.csv`` (one row per case: id, status, parameters, outputs, error).

        Floats are written with ``repr`` so they read back exactly; list-valued outputs are
        left out of the CSV (they are in the JSON files). Returns the path.
        """
        path = Path(path) if path is not None else self.dir / "results.csv"
        records = self.records(cases)
        pnames, rnames = [], []
        for c in cases:
            pnames += [k for k in c.params if k not in pnames]
        for r in records:
            for k, v in ((r or {}).get("result") or {}).items():
                if k not in rnames and not isinstance(v, list):
                    rnames.append(k)

        def cell(v):
            if isinstance(v, list | tuple):
                return json.dumps(_to_json(v))
            return repr(v) if isinstance(v, float) else ("" if v is None else v)

        rows = []
        for c, r in zip(cases, records, strict=True):
            r = r or {"status": "missing"}
            res = r.get("result") or {}
            rows.append([c.id, r.get("status"), *(cell(c.params.get(k)) for k in pnames),
                         *(cell(res.get(k)) for k in rnames), cell(r.get("wall_time_s")),
                         r.get("error") or ""])
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(["case_id", "status", *pnames, *rnames, "wall_time_s", "error"])
        writer.writerows(rows)
        _atomic_write_text(path, buf.getvalue())
        return path
