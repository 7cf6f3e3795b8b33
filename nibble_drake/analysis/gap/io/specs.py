"""The ``--runs`` grammar: one planned or synthetic run as a :class:`RunSpec`.

A run spec names a test (``road``/``shop`` at a speed with wheel weights, or ``modal`` at a
shaker frequency and force on a rig), nothing measured. :func:`parse_runs` reads the
grammar of ``synth-measured --runs``, ``diagnose-check --runs`` and the test plan
(:data:`RUNS_SPEC_HELP`, docs/gap.md); :func:`spec_run` turns a spec into the metadata-only
:class:`~nibble_drake.analysis.gap.io.runs.Run` the forward model predicts. Speeds in mph,
masses in g and angles in deg at this edge (the grammar's units); frequencies in Hz, forces
in N, tire pressures in kPa (``kpa=LEFT/RIGHT``; Pa in :class:`RunSpec`).
"""

import dataclasses as dc
import math

import numpy as np

from nibble_drake.analysis.gap.io.metadata_values import PRESSURE_KPA_RANGE, SHAKER_SIDES
from nibble_drake.analysis.gap.io.runs import RIGS, Imbalance, Run, Shaker
from nibble_drake.errors import InputError
from nibble_drake.units import kpa_to_pa, pa_to_kpa

__all__ = ["DEFAULT_RUNS", "RUNS_SPEC_HELP", "RunSpec", "parse_runs", "spec_run"]

DEFAULT_RUNS = "12"
"""The default ``--runs``: 12 road runs 50-80 mph (docs/gap.md)."""


RUNS_SPEC_HELP = (
    "N (N road runs 50-80 mph, left-wheel weights 28 g at 0 deg and 20 g at 120 deg) or a "
    "comma list of items: road|shop:SPEED_MPH:MASS_G:ANGLE_DEG (left wheel), "
    "road|shop:SPEED_MPH:WEIGHTS with WEIGHTS = L28@0, R28@180 or L28@0+R28@180 "
    "(wheel L/R, grams @ degrees), either with :kpa=LEFT/RIGHT at the end (each front tire's "
    "cold pressure, kPa, e.g. road:75:L28@0+R28@0:kpa=241.3/168.9; unequal pressures roll "
    "the wheels at different rates on the road), modal:FREQ_HZ:FORCE_N[:RIG][:SIDE] (shaker "
    "at the outer tie-rod end; RIG steering (default), vehicle_one_knuckle or axle; SIDE the "
    "shaker's tie rod, right (default) or left)")
"""The ``--runs`` grammar (docs/gap.md)."""


@dc.dataclass(frozen=True)
class RunSpec:
    """One synthetic run: ``test``, ``speed_mph`` (None for modal), ``weights``
    ((wheel, mass_g, angle_deg), ...), ``shaker`` ((frequency_hz, force_N) or None),
    ``rig`` (modal: the test setup, runs.RIGS; None = the default, not written), ``side``
    (modal: the shaker's tie rod, ``"left"`` or ``"right"``; None = the default, right),
    ``pressure`` (road/shop: ``(left, right)`` cold tire pressures, Pa; None = the vehicle's
    own)."""

    test: str
    speed_mph: float | None
    weights: tuple = ()
    shaker: tuple | None = None
    rig: str | None = None
    side: str | None = None
    pressure: tuple | None = None

    def rotated(self, deg):
        """The same run with every weight angle turned by ``deg``."""
        return dc.replace(self, weights=tuple((w, m, (a + deg) % 360) for w, m, a in
                                              self.weights))

    def spec(self):
        """This run as a ``--runs`` item."""
        if self.test == "modal":
            extra = "".join(f":{x}" for x in (self.rig, self.side) if x)
            return f"modal:{self.shaker[0]:g}:{self.shaker[1]:g}{extra}"
        w = "+".join(f"{'L' if wh == 'left' else 'R'}{m:g}@{a:g}" for wh, m, a in self.weights)
        kpa = "" if self.pressure is None else \
            ":kpa=" + "/".join(f"{pa_to_kpa(p):g}" for p in self.pressure)
        return f"{self.test}:{self.speed_mph:g}:{w}{kpa}"


def _num(text, item):
    try:
        x = float(text)
    except ValueError:
        raise InputError(f"--runs: expected a number, got {text!r} in {item!r}") from None
    if not math.isfinite(x):
        raise InputError(f"--runs: expected a finite number, got {text!r} in {item!r}")
    return x


def parse_runs(spec):
    """``--runs`` -> list of :class:`RunSpec` (grammar: :data:`RUNS_SPEC_HELP`)."""
    spec = str(spec).strip()
    if spec.isdigit():
        n = int(spec)
        if n < 2:
            raise InputError(f"--runs: expected at least 2 runs, got {n}")
        first = (n + 1) // 2
        out = [RunSpec("road", float(s), (("left", 28.0, 0.0),))
               for s in np.linspace(50, 80, first)]
        out += [RunSpec("road", float(s), (("left", 20.0, 120.0),))
                for s in np.linspace(52.5, 77.5, n - first)]
        return out
    out = []
    for item in spec.split(","):
        item = item.strip()
        parts = item.split(":")
        if parts[0] == "modal":
            out.append(_modal_spec(parts, item))
            continue
        pressure = None
        if parts[0] in ("road", "shop") and len(parts) > 3 and \
                parts[-1].strip().lower().startswith("kpa="):
            pressure = _pressure(parts.pop().strip(), item)
        if parts[0] not in ("road", "shop") or len(parts) not in (3, 4):
            raise InputError(f"--runs: expected N or items {RUNS_SPEC_HELP.split(' or a ')[1]}"
                             f", got {item!r}")
        speed = _num(parts[1], item)
        if len(parts) == 4:
            weights = [("left", _num(parts[2], item), _num(parts[3], item))]
        else:
            weights = []
            for w in parts[2].split("+"):
                w = w.strip()
                if len(w) < 2 or w[0].upper() not in "LR" or "@" not in w:
                    raise InputError(f"--runs: expected weights like L28@0+R28@180, got "
                                     f"{parts[2]!r} in {item!r}")
                mass, angle = w[1:].split("@", 1)
                weights.append(("left" if w[0].upper() == "L" else "right",
                                _num(mass, item), _num(angle, item)))
            if len({wh for wh, _, _ in weights}) != len(weights):
                raise InputError(f"--runs: one weight per wheel in {item!r}")
        if not 5 <= speed <= 120 or any(m <= 0 for _, m, _ in weights):
            raise InputError(f"--runs: expected speed 5-120 mph and mass > 0 g in {item!r}")
        out.append(RunSpec(parts[0], speed, tuple(weights), pressure=pressure))
    return out


def _pressure(text, item):
    """``kpa=LEFT/RIGHT`` (kPa) -> ``(left, right)`` in Pa."""
    values = text.split("=", 1)[1].split("/")
    lo, hi = PRESSURE_KPA_RANGE
    if len(values) != 2:
        raise InputError(f"--runs: expected kpa=LEFT/RIGHT (each front tire's pressure, kPa), "
                         f"got {text!r} in {item!r}")
    kpa = [_num(v, item) for v in values]
    if not all(lo <= p <= hi for p in kpa):
        raise InputError(f"--runs: expected tire pressures {lo:g}-{hi:g} kPa, got {text!r} in "
                         f"{item!r}")
    return tuple(kpa_to_pa(p) for p in kpa)




def _modal_spec(parts, item):
    """The :class:`RunSpec` of a ``modal:FREQ_HZ:FORCE_N[:RIG][:SIDE]`` item (split)."""
    if len(parts) not in (3, 4, 5):
        raise InputError(f"--runs: expected modal:FREQ_HZ:FORCE_N[:RIG][:SIDE], got {item!r}")
    f, force = _num(parts[1], item), _num(parts[2], item)
    if not 1 <= f <= 100 or force <= 0:
        raise InputError(f"--runs: expected a shaker frequency 1-100 Hz and a force "
                         f"> 0 N in {item!r}")
    rig = side = None
    for text in parts[3:]:
        word = text.strip().lower()
        if word in RIGS and rig is None:
            rig = word
        elif word in SHAKER_SIDES and side is None:
            side = word
        else:
            raise InputError(f"--runs: expected a rig ({', '.join(RIGS)}) or a shaker side "
                             f"(left, right), each once, got {text!r} in {item!r}")
    return RunSpec("modal", None, (), (f, force), rig, side)


def spec_run(spec, name="planned", sample_rate_hz=1000.0):
    """The metadata-only :class:`Run` of a :class:`RunSpec` (what the forward model needs
    to predict it: test, speed, weights or shaker, rig; no channels)."""
    if spec.test == "modal":
        f, force = spec.shaker
        return Run(name=name, test="modal", sample_rate_hz=sample_rate_hz,
                   time=np.arange(2.0), channels={}, shaker=Shaker(force, f, spec.side or "right"),
                   rig=spec.rig)
    pressure = None if spec.pressure is None else dict(zip(("left", "right"), spec.pressure,
                                                           strict=True))
    return Run(name=name, test=spec.test, sample_rate_hz=sample_rate_hz, time=np.arange(2.0),
               channels={}, speed_mph=spec.speed_mph,
               imbalance=[Imbalance(w, m, a) for w, m, a in spec.weights],
               tire_pressure=pressure)
