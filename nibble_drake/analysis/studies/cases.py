"""Cases and studies: hashable parameter sets with stable ids, the study description.

A :class:`Case` is a flat dict of parameters with an id from the SHA-256 of its canonical
JSON; a :class:`Study` names the cases and the importable ``"module:function"`` that
evaluates each (see :mod:`nibble_drake.analysis.studies.sweep`).
"""

import dataclasses
import hashlib
import importlib
import inspect
import json
import math
import sys
from collections.abc import Mapping

import numpy as np

from nibble_drake.errors import InputError

STORE_FORMAT = "nibble_drake.study/1"


def _plain(value, where):
    """``value`` as a plain JSON type (numpy scalars converted); lists become tuples."""
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        value = float(value)
        if not math.isfinite(value):
            raise InputError(f"{where}: must be finite, got {value!r}")
        return value
    if isinstance(value, str) or value is None:
        return value
    if isinstance(value, list | tuple | np.ndarray):
        return tuple(_plain(v, f"{where}[{i}]") for i, v in enumerate(value))
    raise InputError(f"{where}: expected a number, string, bool or list, "
                     f"got {type(value).__name__}")


def _to_json(value):
    """Tuples back to lists for JSON."""
    if isinstance(value, tuple):
        return [_to_json(v) for v in value]
    if isinstance(value, dict):
        return {k: _to_json(v) for k, v in value.items()}
    return value


def canonical_json(obj):
    """Canonical JSON text of ``obj``: sorted keys, no spaces, exact float repr, no NaN."""
    return json.dumps(_to_json(obj), sort_keys=True, separators=(",", ":"), allow_nan=False)


def _digest(obj, n=16):
    return hashlib.sha256(canonical_json(obj).encode()).hexdigest()[:n]


@dataclasses.dataclass(frozen=True)
class Case:
    """One independent evaluation: a flat, hashable set of named parameters.

    Built with :meth:`Case.of` from a dict. Values are finite floats, ints, bools, strings
    or tuples of those, in the units their names say. ``1`` and ``1.0`` are different
    cases (JSON keeps the distinction).
    """

    items: tuple

    @classmethod
    def of(cls, params: Mapping):
        """A case from a dict of parameters (keys are strings)."""
        if not isinstance(params, Mapping):
            raise InputError(f"case: expected a dict of parameters, got {type(params).__name__}")
        items = []
        for key in sorted(params):
            if not isinstance(key, str):
                raise InputError(f"case: parameter names must be strings, got {key!r}")
            items.append((key, _plain(params[key], f"case parameter {key!r}")))
        return cls(tuple(items))

    @property
    def params(self):
        """The parameters as a new dict."""
        return dict(self.items)

    @property
    def id(self):
        """Stable id: the first 16 hex digits of the SHA-256 of the canonical JSON."""
        return _digest(self.params)

    def to_json(self):
        """The parameters as a JSON-ready dict (tuples as lists)."""
        return _to_json(self.params)


def product_cases(grid: Mapping):
    """Cases for the Cartesian product of ``{name: values}``; the first name varies slowest."""
    names = list(grid)
    arrays = [list(np.atleast_1d(np.asarray(grid[n], dtype=object))) for n in names]
    cases = []
    for combo in _product(arrays):
        cases.append(Case.of(dict(zip(names, combo, strict=True))))
    return cases


def _product(arrays):
    if not arrays:
        yield ()
        return
    for head in arrays[0]:
        for tail in _product(arrays[1:]):
            yield (head, *tail)


def import_function(path):
    """The function named ``"package.module:function"``."""
    if not isinstance(path, str) or path.count(":") != 1:
        raise InputError(f"case function: expected 'module:function', got {path!r}")
    module_name, attr = path.split(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise InputError(f"case function {path!r}: cannot import {module_name!r} ({e})") from None
    fn = getattr(module, attr, None)
    if not callable(fn):
        raise InputError(f"case function {path!r}: {module_name!r} has no function {attr!r}")
    return fn


def source_hash(path):
    """SHA-256 (16 hex) of the source file of the case function's module ('' if unknown)."""
    fn = import_function(path)
    try:
        text = inspect.getsource(sys.modules[fn.__module__])
    except (OSError, TypeError):
        return ""
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclasses.dataclass(frozen=True)
class Study:
    """A named set of independent cases and the function that evaluates each.

    Attributes:
        name: what the study is (``"speed_sweep"``, ``"population"``).
        case_function: importable ``"module:function"``; called ``fn(**params, **fixed)``.
        cases: the cases, in the order results are reported.
        fixed: keyword arguments shared by every case (JSON-serialisable; e.g. the vehicle
            as a dict, the settling time).
        meta: extra manifest entries that must match on resume (e.g. the parameter grid,
            a vehicle hash); JSON-serialisable.
        check_code: include the case function's source hash in the manifest, so a study is
            not resumed with changed code.
    """

    name: str
    case_function: str
    cases: tuple
    fixed: Mapping = dataclasses.field(default_factory=dict)
    meta: Mapping = dataclasses.field(default_factory=dict)
    check_code: bool = True

    def __post_init__(self):
        object.__setattr__(self, "cases", tuple(self.cases))
        ids = [c.id for c in self.cases]
        if len(set(ids)) != len(ids):
            raise InputError(f"study {self.name!r}: duplicate cases")
        overlap = {k for c in self.cases for k in c.params} & set(self.fixed)
        if overlap:
            raise InputError(f"study {self.name!r}: {sorted(overlap)} given both per case "
                             "and as fixed arguments")

    def manifest(self):
        """The ``study.json`` content that identifies this study (see docs/studies.md)."""
        import nibble_drake

        return {
            "format": STORE_FORMAT,
            "name": self.name,
            "case_function": self.case_function,
            "fixed_hash": _digest(dict(self.fixed)),
            "meta": _to_json(dict(self.meta)),
            "n_cases": len(self.cases),
            "cases_hash": _digest(sorted(c.id for c in self.cases)),
            "package_version": nibble_drake.__version__,
            "code_hash": source_hash(self.case_function) if self.check_code else "",
        }


def vehicle_hash(vehicle):
    """A 16-hex-digit hash of a vehicle's resolved parameters (for a study's ``meta``)."""
    from nibble_drake.vehicle import vehicle_to_dict

    return _digest(vehicle_to_dict(vehicle))
