"""Blind check of the diagnosis on synthetic cases whose truth it never sees.

Cases cycle through the library's effects, a ``"none"`` control and effects
outside the library (:data:`~nibble_drake.analysis.gap.checks.synth.OUTSIDE`), with
a random magnitude (0.7-1.3 x the typical visible size), weight angle and
nuisance per case. Each case's runs are written to disk in the documented
format, read back with the format's loader, and diagnosed; only then is the
truth compared.

Scores: ``accuracy`` (the named effects equal the truth's effect, or
``["unexplained"]`` for none/outside cases), ``location_accuracy`` (subsystem
right, over cases with an effect), ``false_alarm_rate`` (none controls given an
effect), ``unexplained_recall`` (outside cases called unexplained),
``median_shrink_fraction`` (library cases), ``confusion`` (truth -> named).

Parameter truths (``truths="params"``, issue 17): each case is one vehicle parameter of
:data:`PARAM_TRUTHS` (cycled) scaled by a factor 1.7-2.3 (log-uniform) up or down
(alternating where both are visible), ``param:NAME=SCALE``, diagnosed with the parameter
screen on (``diagnose(screen_params=True)``). Scores: ``parameter_named_rate`` (the
truth's parameter among the named effects with its fitted scale within
:data:`SCALE_TOLERANCE` of the truth's), ``sensor_blame_rate`` (a sensor effect named),
``accuracy`` (exactly the truth's parameter named), ``median_scale_error``.

Effects that cannot act on the check's run set are skipped (:func:`acting_effects`): a
library effect at its typical visible size (magnitude 1) that moves no usable channel of
the run set by more than ``GAP_FLOOR`` (rms over runs, the significance floor) cannot be
seen there (e.g. ``tire_lateral_force`` and ``second_order_excitation`` act on rolling
runs only, ``kingpin_friction`` needs the knuckles on the rack), so a case planted with
it would score the run set, not the diagnosis. The cycle then runs over the effects that
can act; the skipped ones are listed with the reason in ``skipped_effects``.

Measurement-fault truths (``faults=True``, ``diagnose-check --faults``, issue 28): the cases
of :func:`fault_case_list` (a fault alone on the nominal, a fault beside a library effect
twice, a clean case, cycled; :data:`FAULT_ALONE`, :data:`FAULT_BESIDE`,
:data:`FAULT_CLEAN`), the faults applied to the logged channels by the synthesis; each
record gains ``truth_faults`` and ``named_faults`` (:func:`fault_record`). Scores
(:func:`fault_score`): ``fault_named_rate``, ``fault_channel_rate``,
``cause_beside_fault_rate``, ``false_fault_rate``, then the usual ones over all cases.
Without ``faults`` the cases, records and scores are those before.
"""

import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from nibble_drake.analysis.gap.checks.synth import OUTSIDE
from nibble_drake.analysis.gap.fit.weights import usable
from nibble_drake.analysis.gap.io.specs import parse_runs, spec_run
from nibble_drake.analysis.gap.model.effects import EFFECTS
from nibble_drake.analysis.gap.model.param_effects import effect_named
from nibble_drake.progress import format_seconds

__all__ = ["FAULT_ALONE", "FAULT_BESIDE", "FAULT_CLEAN", "FAULT_SLOTS", "PARAM_TRUTHS",
           "acting_effects", "case_list", "case_record", "diagnose_blind", "diagnose_check",
           "fault_case_list", "fault_items", "fault_record", "fault_score", "param_case_list",
           "run_case", "score"]

_STATE = {}

PARAM_TRUTHS = (
    ("suspension.tie_rod_stiffness", (-1, 1)),
    ("steering.torsion_bar_stiffness", (-1, 1)),
    ("suspension.kingpin_inertia", (-1, 1)),
    ("suspension.knuckle_mass", (1,)),
    ("suspension.uca_bushing_axial_stiffness", (-1, 1)),
)
"""Parameter truths of the check: (dotted name, directions: -1 = down, 1 = up). The
thesis's suspects whose factor-2 change shows in the default runs (nominal gap, no
scatter, at x0.5 / x2: tie rod 1.38 / 0.62, torsion bar 0.43 / 0.28, kingpin inertia
1.06 / 1.89, knuckle mass 0.10 / 0.18, upper-arm bushing 0.15 / 0.22; rack mass, column
mount and housing stiffness stay below the 0.08 floor and are left out)."""
SCALE_TOLERANCE = 0.25
"""Largest relative error of a fitted parameter scale for the parameter to count as named."""


def param_case_list(n, seed):
    """The ``n`` parameter-truth cases (effect ``param:NAME=SCALE``, seed, angle)."""
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(n):
        name, directions = PARAM_TRUTHS[i % len(PARAM_TRUTHS)]
        direction = directions[(i // len(PARAM_TRUTHS)) % len(directions)]
        factor = float(np.exp(rng.uniform(np.log(1.7), np.log(2.3))))
        scale = factor if direction > 0 else 1.0 / factor
        cases.append({"effect": f"param:{name}={scale:.4f}", "magnitude": 1.0,
                      "seed": int(rng.integers(0, 2**31 - 1)),
                      "angle_deg": float(rng.uniform(0, 360)), "screen_params": True})
    return cases


def case_list(n, seed, *, skip=()):
    """The ``n`` case descriptions (effect, magnitude, seed) for a check seed; library
    effects in ``skip`` are left out of the cycle (none skipped: the cases as before)."""
    cycle = [e for e in EFFECTS if e not in skip] + ["none", "outside"]
    rng = np.random.default_rng(seed)
    outside = list(OUTSIDE)
    cases = []
    k_out = 0
    for i in range(n):
        name = cycle[i % len(cycle)]
        if name == "outside":
            name = outside[k_out % len(outside)]
            k_out += 1
        cases.append({"effect": name, "magnitude": float(rng.uniform(0.7, 1.3)),
                      "seed": int(rng.integers(0, 2**31 - 1)),
                      "angle_deg": float(rng.uniform(0, 360))})
    return cases


FAULT_ALONE = ("polarity:tie_rod_force_right", "unit", "swap", "delay",
               "polarity:tie_rod_force_left", "unit:sw_angular_acceleration")
"""The faults of the fault-alone cases (on the nominal, effect ``"none"``), cycled
(``--fault`` items, :mod:`~.faults`): each tie-rod gauge reversed, both tie rods exported
in lbf labelled N (``unit``), the SW acceleration in deg/s^2 labelled rad/s^2, the tie
rods swapped, an 8 ms DAQ delay on every channel."""
FAULT_BESIDE = {
    "polarity:tie_rod_force_right": ("steering_dissipation", "driver_hands"),
    "polarity:tie_rod_force_left": ("steering_dissipation", "driver_hands"),
    "unit": ("steering_dissipation", "driver_hands"),
    "unit:sw_angular_acceleration": ("steering_dissipation", "strain_gauge_gain"),
    "swap": ("steering_dissipation", "driver_hands"),
}
"""The faults of the fault+effect cases (cycled) and, for each, the library effects set
beside it (cycled, in this order): those found beside it on the default 12 runs at 1.0
and 1.3 x the typical size. A fault is judged relative to the run's other channels
(docs/gap.md "Measurement faults"), so an effect goes beside a fault only where it leaves
the faulted channel moving with the others: the extra damping moves every steering
channel together (beside every fault); the driver's hands move the SW channels alone
(beside the tie-rod faults, not the SW-acceleration unit); the gauge gain scales the tie
rods alone by 2, off every tie-rod signature by ln 2 > 0.25 (beside the SW-acceleration
unit only). Left out: ``sensor_filter`` (it turns the strain gauges' phase against the
gyros': the tie-rod faults were missed beside it at 1.3, the lbf unit already at 1.0) and
``misalignment`` (it moves the rack, pinion and SW channels against the tie rods: a
reversed tie rod missed beside it, the SW unit at 1.3). No delay: a delay beside a
physical effect is never named by design (a delay is named only where no effect explains
the gap), so delays are cased alone."""
FAULT_CLEAN = ("none", "steering_dissipation", "driver_hands", "strain_gauge_gain",
               "sensor_filter")
"""The effects of the clean cases (no fault; cycled): the nominal, the effects set beside
faults, and the sensor filter (a phase lag like a delay's: no delay may be named on it)."""
FAULT_SLOTS = ("alone", "beside", "beside", "clean")
"""The cycle of the fault check's cases: a fault alone, a fault beside an effect (twice), a
clean case."""


def fault_case_list(n, seed, *, skip=()):
    """The ``n`` cases of the fault check (``diagnose-check --faults``): :data:`FAULT_SLOTS`
    cycled; a fault-alone case takes the next fault of :data:`FAULT_ALONE` (effect
    ``"none"``), a fault+effect case the next of :data:`FAULT_BESIDE` with its next effect
    (those in ``skip`` left out; none left: ``"none"``), a clean case (``faults`` None) the
    next of :data:`FAULT_CLEAN` (those in ``skip`` left out). Magnitude, seed and angle are
    drawn per case as in :func:`case_list` (the same draws for the same seed)."""
    rng = np.random.default_rng(seed)
    beside = list(FAULT_BESIDE)
    clean = [e for e in FAULT_CLEAN if e not in skip]
    count = dict.fromkeys(FAULT_SLOTS, 0)
    cases = []
    for i in range(n):
        slot = FAULT_SLOTS[i % len(FAULT_SLOTS)]
        k = count[slot]
        count[slot] += 1
        if slot == "alone":
            effect, faults = "none", FAULT_ALONE[k % len(FAULT_ALONE)]
        elif slot == "beside":
            faults = beside[k % len(beside)]
            effects = [e for e in FAULT_BESIDE[faults] if e not in skip] or ["none"]
            effect = effects[(k // len(beside)) % len(effects)]
        else:
            effect, faults = clean[k % len(clean)], None
        cases.append({"effect": effect, "magnitude": float(rng.uniform(0.7, 1.3)),
                      "seed": int(rng.integers(0, 2**31 - 1)),
                      "angle_deg": float(rng.uniform(0, 360)), "faults": faults})
    return cases


PAIR_CASES = ("steering_dissipation+second_order_excitation",
              "steering_dissipation+strain_gauge_gain",
              "driver_hands+second_order_excitation",
              "second_order_excitation+strain_gauge_gain")
"""The truths of ``diagnose-check --pairs`` (cycled): two effects together, each at the
case's magnitude: the extra hydraulic damping beside a second-order tire source (issue 28's
time-domain trial) and beside both gauges reading high (the thesis's own hypothesis), the
driver's hands beside the second-order source, and the gauge gain beside it."""
PAIR_RUNS = ",".join([f"road:{v:g}:L28@0+R20@120" for v in (50, 56, 62, 68, 74, 80)]
                     + [f"road:{v:g}:L20@240+R28@0" for v in (53, 59, 65, 71, 77)]
                     + ["road:65:L28@0"])
"""The default ``--runs`` of ``--pairs``: 12 road runs 50-80 mph, 11 with weights on both
rims (two phasings, both wheel angles logged) and one on the left rim alone."""


def pair_case_list(n, seed):
    """The ``n`` cases of the pair check (:data:`PAIR_CASES` cycled; magnitude, seed and
    angle drawn per case as in :func:`case_list`)."""
    rng = np.random.default_rng(seed)
    return [{"effect": PAIR_CASES[i % len(PAIR_CASES)],
             "magnitude": float(rng.uniform(0.7, 1.3)),
             "seed": int(rng.integers(0, 2**31 - 1)),
             "angle_deg": float(rng.uniform(0, 360))} for i in range(n)]


def pair_score(records):
    """The pair check's scores: ``both_named_rate`` (cases whose named effects are exactly
    the two of the truth), ``one_named_rate`` (at least one of the two named, nothing
    else), then :func:`score`'s."""
    def both(r):
        return sorted(r["named"]) == sorted(r["truth"].split("+"))

    def one(r):
        want = set(r["truth"].split("+"))
        return bool(set(r["named"]) & want) and set(r["named"]) <= want

    return {"both_named_rate": _frac(records, both), "one_named_rate": _frac(records, one),
            **score(records)}


def fault_items(record):
    """A synthesis fault record (``truth["faults"]``) as ``{"fault", "channel"}`` items in the
    diagnosis's convention (``measurement_faults``): one per channel for a polarity, unit,
    dropout or clipping; one with the channels joined by ``+`` for a swap or a delay."""
    chans = [record["channel"]] if "channel" in record else list(record["channels"])
    if record["fault"] in ("swap", "delay"):
        return [{"fault": record["fault"], "channel": "+".join(chans)}]
    return [{"fault": record["fault"], "channel": c} for c in chans]


def fault_record(truth, result):
    """The fault keys of a case's record: ``truth_faults`` (:func:`fault_items` of the
    truth's faults) and ``named_faults`` (``fault`` and ``channel`` of the diagnosis's
    ``measurement_faults``)."""
    return {"truth_faults": [x for f in truth.get("faults", []) for x in fault_items(f)],
            "named_faults": [{"fault": f["fault"], "channel": f["channel"]}
                             for f in result.get("measurement_faults", [])]}


def _forward(vehicle, refit_friction=None, friction=None):
    """The process's forward model (one for the synthesis and the diagnosis of a case, so
    truth and diagnosis have the same friction treatment); ``refit_friction`` and
    ``friction`` (``"operating"``, ``"stuck"``) None: the ForwardModel defaults."""
    from nibble_drake.analysis.gap.model.forward import ForwardModel

    key = (repr(vehicle), refit_friction, friction)
    if _STATE.get("key") != key:
        _STATE["key"] = key
        kw = {} if refit_friction is None else {"refit_friction": bool(refit_friction)}
        if friction is not None:
            kw["friction"] = friction
        _STATE["forward"] = ForwardModel(vehicle, **kw)
    return _STATE["forward"]


def acting_effects(vehicle, runs_spec="12", *, forward=None, duration_s=3.0,
                   settle_s=0.5, sample_rate_hz=1000.0):
    """Which library effects can act on a run set.

    A channel of a run counts when its nominal order-1 amplitude is above the diagnosis's
    use threshold (10 x the phasor noise ``rms sqrt(2 / N)`` of the sensor model's noise
    over the synthesis's settled record); an effect acts when, at its typical visible size
    (``truth_values(effect, 1)``), some counted channel's gap (rms over runs of
    ``|log(effected / nominal)|`` at order 1 and the order-2 change relative to order 1)
    exceeds ``GAP_FLOOR``.

    Returns:
        (list of acting effect names, {skipped name: reason}).
    """
    from nibble_drake.analysis.gap.checks.synth import truth_values
    from nibble_drake.analysis.gap.fit.locate import GAP_FLOOR
    from nibble_drake.analysis.gap.io.specs import parse_runs
    from nibble_drake.analysis.gap.model.forward import ForwardModel
    from nibble_drake.params import SensorParams
    from nibble_drake.systems.sensors import CHANNEL_SENSORS, sensor_model

    forward = forward or ForwardModel(vehicle)
    sensors = getattr(vehicle, "sensors", None) or SensorParams()
    n = max(int((duration_s - settle_s) * sample_rate_hz), 1)
    runs = [spec_run(s, f"run{k:02d}") for k, s in enumerate(parse_runs(runs_spec))]
    nominal = [forward.predict(r) for r in runs]
    acting, skipped = [], {}
    for name, eff in EFFECTS.items():
        values = truth_values(eff, 1.0)
        sq = {}
        for r, p0 in zip(runs, nominal, strict=True):
            p1 = forward.predict(r, effects=[(eff, values)])
            for c, v in p0.items():
                noise = sensor_model(CHANNEL_SENSORS[c], sensors)[3] * (2.0 / n) ** 0.5
                if not usable(v[1], noise) or abs(p1[c][1]) == 0:
                    continue
                g = abs(np.log(p1[c][1] / v[1])) ** 2 + (abs(p1[c][2] - v[2]) / abs(v[1])) ** 2
                sq.setdefault(c, []).append(g)
        worst = max((float(np.sqrt(np.max(v))) for v in sq.values()), default=0.0)
        if worst > GAP_FLOOR:
            acting.append(name)
        else:
            skipped[name] = (f"at its typical size it moves no usable channel of these runs "
                             f"by more than the gap floor {GAP_FLOOR} (largest {worst:.3f})")
    return acting, skipped


def diagnose_blind(runs, truth, *, vehicle, forward, seed, screen_params=False):
    """Write a case's runs and its key, delete the key, read the runs back with the
    format's loader and diagnose them: the diagnosis never sees the truth (not even on
    disk). Returns ``(result, wall seconds of the write-read-diagnose)``."""
    from nibble_drake.analysis.gap.checks.synth import write_synth
    from nibble_drake.analysis.gap.fit.diagnose import diagnose
    from nibble_drake.analysis.gap.io.runs import load_runs

    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="nibble-check-") as tmp:
        write_synth(runs, truth, tmp)
        os.remove(os.path.join(tmp, "truth.json"))  # blind: the key is not even on disk
        result = diagnose(load_runs(tmp), vehicle=vehicle, forward=forward, seed=seed,
                          screen_params=screen_params)
    return result, time.perf_counter() - start


def case_record(case, truth, result):
    """The scored record of a case (:func:`score`'s input): the truth and what the
    diagnosis named, where, and how far the gap shrank."""
    return {"truth": case["effect"], "truth_subsystem": truth["subsystem"],
            "in_library": truth["in_library"], "magnitude": case["magnitude"],
            "named": result["effects"], "subsystem": result["location"]["subsystem"],
            "shrink_fraction": result["shrink_fraction"],
            "gap_before": result["gap_before"]["overall"],
            "gap_after": result["gap_after"]["overall"]}


def run_case(case, vehicle, runs_spec="12", refit_friction=None, friction=None):
    """Synthesise, write, reload and diagnose one case (one forward model for both:
    ``refit_friction`` and ``friction`` as :func:`_forward`); return the scored record.
    A case with a ``"faults"`` key (:func:`fault_case_list`; None: clean) has them applied
    to its runs, and its record gains ``truth_faults`` and ``named_faults``
    (:func:`fault_record`)."""
    from nibble_drake.analysis.gap.checks.synth import synth_runs

    forward = _forward(vehicle, refit_friction, friction)
    specs = [r.rotated(case["angle_deg"]) for r in parse_runs(runs_spec)]
    runs, truth = synth_runs(effect=case["effect"], magnitude=case["magnitude"],
                             seed=case["seed"], runs=specs, vehicle=vehicle, forward=forward,
                             faults=case.get("faults"))
    result, _ = diagnose_blind(runs, truth, vehicle=vehicle, forward=forward, seed=case["seed"],
                               screen_params=case.get("screen_params", False))
    extra = {}
    if truth.get("parameter_truth"):
        name = truth["effects"][0]
        fitted = result["parameters"].get(name, {}).get("scale")
        extra = {"truth_parameter": name, "truth_scale": truth["parameters"][name]["scale"],
                 "fitted_scale": fitted,
                 "named_subsystems": [effect_named(e).subsystem for e in result["effects"]
                                      if e != "unexplained"],
                 "screen_top": [r["name"] for r in result.get("parameter_screen", [])[:3]]}
    record = {**extra, **case_record(case, truth, result)}
    if "faults" in case:
        record.update(fault_record(truth, result))
    return record


def _worker(args):
    case, vehicle, spec, refit, friction = args
    return run_case(case, vehicle, spec, refit, friction)


def _case_line(rec):
    """The progress text of a record: ``truth -> named`` (with the faults when it has any)."""
    if not (rec.get("truth_faults") or rec.get("named_faults")):
        return f"{rec['truth']} -> {','.join(rec['named'])}"

    def faults(items):
        return ",".join(f["fault"] if f["fault"] == "delay" else f"{f['fault']}:{f['channel']}"
                        for f in items) or "no fault"

    return (f"{rec['truth']} [{faults(rec['truth_faults'])}] -> {','.join(rec['named'])} "
            f"[{faults(rec['named_faults'])}]")


def _run_cases(todo, vehicle, runs_spec, refit_friction, friction, workers, say):
    """The records of the cases ``todo`` (in their order), a progress line per case."""
    records = []
    t0 = time.monotonic()

    def eta(k):  # wall time left after k of the cases, from the rate so far
        elapsed = time.monotonic() - t0
        return (f", {format_seconds(elapsed)} elapsed, ETA "
                f"{format_seconds(elapsed / k * (len(todo) - k))}")

    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for k, rec in enumerate(pool.map(_worker, [(c, vehicle, runs_spec, refit_friction,
                                                        friction) for c in todo])):
                records.append(rec)
                say(f"diagnose-check: case {k + 1}/{len(todo)} {_case_line(rec)}{eta(k + 1)}")
    else:
        for k, c in enumerate(todo):
            rec = run_case(c, vehicle, runs_spec, refit_friction, friction)
            records.append(rec)
            say(f"diagnose-check: case {k + 1}/{len(todo)} {_case_line(rec)}{eta(k + 1)}")
    return records


def diagnose_check(*, cases, seed, vehicle, workers=None, runs_spec="12", progress=None,
                   truths="library", refit_friction=None, faults=False, friction=None,
                   pairs=False):
    """Run the blind check; return the score dict (and ``"cases"``: the per-case records).
    ``truths``: ``"library"`` (:func:`case_list`) or ``"params"`` (:func:`param_case_list`);
    ``refit_friction``, ``friction``: the friction treatment of truths and diagnoses alike
    (None: the ForwardModel defaults). ``faults`` (library truths only): the cases of
    :func:`fault_case_list`, scored by :func:`fault_score` (without: as before). ``pairs``
    (library truths, no faults): the cases of :func:`pair_case_list` on ``runs_spec``,
    scored by :func:`pair_score`."""
    from nibble_drake.errors import InputError

    say = progress or (lambda _m: None)
    if truths not in ("library", "params"):
        raise InputError(f"--truth: expected model or params here, got {truths!r}")
    if faults and truths != "library":
        raise InputError(f"--faults: only with library truths (--truth model) for now, "
                         f"got {truths!r}")
    skipped = {}
    if pairs:
        if faults or truths != "library":
            raise InputError("--pairs: only with library truths (--truth model), no --faults")
        todo = pair_case_list(cases, seed)
        workers = workers or min(2, os.cpu_count() or 1)
        records = _run_cases(todo, vehicle, runs_spec, refit_friction, friction, workers, say)
        return pair_score(records)
    if truths == "library":
        _, skipped = acting_effects(vehicle, runs_spec,
                                    forward=_forward(vehicle, refit_friction, friction))
        for name, why in skipped.items():
            say(f"diagnose-check: skipping {name}: {why}")
        todo = (fault_case_list if faults else case_list)(cases, seed, skip=skipped)
    else:
        todo = param_case_list(cases, seed)
    workers = workers or min(2, os.cpu_count() or 1)
    records = _run_cases(todo, vehicle, runs_spec, refit_friction, friction, workers, say)
    if truths == "params":
        return param_score(records)
    out = fault_score(records) if faults else score(records)
    out["skipped_effects"] = [{"effect": k, "reason": v} for k, v in skipped.items()]
    return out


def param_score(records):
    """The scores of parameter-truth cases (see the module docstring)."""
    def named(r):
        f = r["fitted_scale"]
        return (r["truth_parameter"] in r["named"] and f is not None
                and abs(f / r["truth_scale"] - 1.0) <= SCALE_TOLERANCE)

    errors = [abs(r["fitted_scale"] / r["truth_scale"] - 1.0) for r in records
              if r["fitted_scale"] is not None]
    confusion = {}
    for r in records:
        row = confusion.setdefault(r["truth_parameter"], {})
        key = "+".join(r["named"])
        row[key] = row.get(key, 0) + 1

    def frac(pred):
        return float(np.mean([pred(r) for r in records])) if records else None

    return {
        "parameter_named_rate": frac(named),
        "sensor_blame_rate": frac(lambda r: "sensor" in r["named_subsystems"]),
        "accuracy": frac(lambda r: r["named"] == [r["truth_parameter"]]),
        "location_accuracy": frac(lambda r: r["subsystem"] == r["truth_subsystem"]),
        "median_scale_error": float(np.median(errors)) if errors else None,
        "median_shrink_fraction": float(np.median([r["shrink_fraction"] for r in records]))
        if records else None,
        "n_parameters": len({r["truth_parameter"] for r in records}),
        "confusion": confusion,
        "n_cases": len(records),
        "cases": records,
    }


def score(records):
    """The check's scores from per-case records."""
    def correct(r):
        if r["in_library"]:
            return sorted(r["named"]) == sorted(r["truth"].split("+"))
        return r["named"] == ["unexplained"]

    with_effect = [r for r in records if r["truth"] != "none"]
    none = [r for r in records if r["truth"] == "none"]
    outside = [r for r in records if r["truth"] != "none" and not r["in_library"]]
    library = [r for r in records if r["in_library"]]
    confusion = {}
    for r in records:
        row = confusion.setdefault(r["truth"], {})
        key = "+".join(r["named"])
        row[key] = row.get(key, 0) + 1

    def frac(items, pred):
        return float(np.mean([pred(r) for r in items])) if items else None

    return {
        "accuracy": frac(records, correct),
        "location_accuracy": frac(with_effect, lambda r: r["subsystem"] == r["truth_subsystem"]),
        "false_alarm_rate": frac(none, lambda r: r["named"] != ["unexplained"]),
        "unexplained_recall": frac(outside, lambda r: r["named"] == ["unexplained"]),
        "median_shrink_fraction": float(np.median([r["shrink_fraction"] for r in library]))
        if library else None,
        "confusion": confusion,
        "n_cases": len(records),
        "cases": records,
    }


def _fault_match(truth, named, channels):
    """Whether a named fault is a truth fault item: the same kind and (``channels``) the
    same channel(s); a named delay's channels (those the diagnosis used) among the truth's."""
    if truth["fault"] != named["fault"]:
        return False
    if not channels:
        return True
    want, got = set(truth["channel"].split("+")), set(named["channel"].split("+"))
    return got <= want if truth["fault"] == "delay" else got == want


def _faults_named(record, channels):
    """Whether every truth fault of a record is named (the right kind; ``channels``: and the
    right channel(s))."""
    return all(any(_fault_match(t, n, channels) for n in record["named_faults"])
               for t in record["truth_faults"])


def _frac(items, pred):
    return float(np.mean([pred(r) for r in items])) if items else None


def fault_score(records):
    """The fault check's scores: ``fault_named_rate`` (fault cases whose every truth fault
    is named with the right kind), ``fault_channel_rate`` (... and the right channel(s)),
    ``cause_beside_fault_rate`` (fault+effect cases whose named effects equal the truth's
    effect), ``false_fault_rate`` (clean cases with a fault named), then :func:`score`'s
    over all cases (a fault-alone case is correct when ``["unexplained"]``)."""
    fault = [r for r in records if r["truth_faults"]]
    beside = [r for r in fault if r["truth"] != "none"]
    clean = [r for r in records if not r["truth_faults"]]
    return {
        "fault_named_rate": _frac(fault, lambda r: _faults_named(r, False)),
        "fault_channel_rate": _frac(fault, lambda r: _faults_named(r, True)),
        "cause_beside_fault_rate": _frac(
            beside, lambda r: sorted(r["named"]) == sorted(r["truth"].split("+"))),
        "false_fault_rate": _frac(clean, lambda r: bool(r["named_faults"])),
        "n_fault_cases": len(fault),
        "n_clean_cases": len(clean),
        **score(records),
    }
