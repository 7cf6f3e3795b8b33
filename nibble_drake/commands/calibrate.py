"""``nibble-drake calibrate``: vehicle parameters fitted to measured facts with a prior
(issue 26; :mod:`nibble_drake.analysis.calibration.fit`), on the fast paths only."""

import json
import sys
from pathlib import Path

from nibble_drake.commands.common import add_json, add_out
from nibble_drake.errors import InputError

RESULT_FILE = "calibration.json"
OVERLAY_FILE = "vehicle_overlay.yaml"
SCREEN_TOP = 6
"""How many of the screen's most influential parameters are fitted."""


def _progress(text):
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


def _load_inputs(args):
    """Facts, priors, vehicle and the checked names, before any work."""
    from nibble_drake.analysis.calibration.facts import load_facts
    from nibble_drake.analysis.calibration.priors import load_priors
    from nibble_drake.vehicle import load_vehicle

    facts = load_facts(args.facts)
    vehicle = load_vehicle()
    priors = load_priors("f150", vehicle=vehicle)
    names = facts.names()
    for n in args.hold_out or ():
        if n not in names:
            raise InputError(f"--hold-out {n}: no such fact in {facts.source} (facts: "
                             f"{', '.join(names)})")
    for n in args.params or ():
        if n not in priors.names():
            raise InputError(f"--params {n}: no prior for it (parameters: "
                             f"{', '.join(priors.names())})")
    return facts, priors, vehicle


def _run(args):
    from nibble_drake.analysis.calibration.fit import calibrate
    from nibble_drake.analysis.calibration.overlay import overlay_text
    from nibble_drake.files import atomic_write_bytes

    facts, priors, vehicle = _load_inputs(args)
    out = Path(args.out) if args.out is not None else None
    if out is not None and out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a directory")
    # Without --params the screen chooses (the full 24-parameter fit exceeds the issue's
    # 10 min on this machine: docs/calibration.md "The fit").
    screen = args.screen or args.params is None
    result = calibrate(facts, priors, vehicle, params=args.params,
                       hold_out=tuple(args.hold_out or ()), screen=screen,
                       screen_top=SCREEN_TOP, progress=_progress)
    result["time_domain_rig"] = None
    if args.time_domain_rig and result["valid"]:
        from nibble_drake.analysis.calibration.time_rig import refit_to_time_domain_rig

        result, report = refit_to_time_domain_rig(
            facts, priors, vehicle, result, calibrate=calibrate, progress=_progress,
            hold_out=tuple(args.hold_out or ()))
        result["time_domain_rig"] = report
    result["selection"] = ("--params" if args.params is not None else
                           "--screen" if args.screen else "screen (the default)")
    result["facts_source"] = facts.source
    result["facts_name"] = facts.name
    result["priors_source"] = priors.source
    files = []
    if out is not None:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise InputError(f"--out {out}: cannot create directory ({e.strerror})") from None
        overlay = overlay_text(result, vehicle, priors) if result["valid"] else None
        if overlay is not None:
            files.append(str(out / OVERLAY_FILE))
            result["overlay"] = files[0]
        else:
            result["overlay"] = None
        files.append(str(out / RESULT_FILE))
        result["files"] = files
        text = json.dumps(_jsonable(result), indent=1, allow_nan=False)
        # both texts are complete before either file is replaced; each replace is atomic
        if overlay is not None:
            atomic_write_bytes(out / OVERLAY_FILE, lambda fh: fh.write(overlay.encode()))
        atomic_write_bytes(out / RESULT_FILE, lambda fh: fh.write(text.encode()))
    return result, summary(result)


def _jsonable(obj):
    """JSON-safe copy (numpy scalars to Python, non-finite floats to None), as the CLI's."""
    import math

    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if hasattr(obj, "tolist"):
        return _jsonable(obj.tolist())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    return obj


def _fmt(v, digits=4):
    return "n/a" if v is None else f"{v:.{digits}g}"


def summary(result):
    """The plain-text report: facts before/after, parameters, identifiability, conflicts,
    held-out predictions."""
    lines = [f"calibration: {result['status']} ({result['note']}); "
             f"{result['evaluations']} vehicles, {result['seconds']:.0f} s"]
    if result.get("screen"):
        sel = ", ".join(result["screen"]["selected"])
        lines.append(f"screen: {len(result['screen']['rows'])} parameters ranked; fitted {sel}")
    lines.append("fact                          value +- 1 sigma      before (sigma)    "
                 "after (sigma)   met")
    for f in result["facts"]:
        b, a = f["before"], f["after"]
        lines.append(f"{f['name']:<29} {f['value']:>8.4g} +- {f['uncertainty']:<6.3g} "
                     f"{f['unit']:<5} {_fmt(b['model']):>8} ({_fmt(b['residual'], 2):>5})  "
                     f"{_fmt(a['model']):>8} ({_fmt(a['residual'], 2):>5})  "
                     f"{'yes' if a['met'] else 'NO'}")
    lines.append("changed parameters (scale on the published value, 90 % interval):")
    for p in result["changed_parameters"]:
        iv = p["interval_90_si"]
        scale = "" if p["scale"] is None else f"x{p['scale']:.4g} "
        lines.append(f"  {p['name']}: {scale}= {p['value_si']:.5g} SI [{iv[0]:.5g}, "
                     f"{iv[1]:.5g}], range {p['prior_range']}, identifiability "
                     f"{p['identifiability']:.2f}"
                     + (f", AT {p['at_bound'].upper()} BOUND" if p["at_bound"] else ""))
    if not result["changed_parameters"]:
        lines.append("  (none)")
    ident = result["identifiability"]
    lines.append("identifiability: singular values "
                 + ", ".join(f"{s:.3g}" for s in ident["singular_values"])
                 + f" ({ident['n_significant']} >= {ident['threshold']:g})")
    lines.append(f"  identifiable: {', '.join(ident['identifiable']) or 'none'}")
    lines.append(f"  not identifiable: {', '.join(ident['unidentifiable']) or 'none'}")
    for c in ident["unidentifiable_combinations"]:
        comp = " ".join(f"{v:+.2f} {n}" for n, v in c["components"].items())
        lines.append(f"  not separated (s = {c['singular_value']:.2g}): {comp}")
    if "screen" in ident:
        scr = ident["screen"]
        lines.append(f"  among all {len(scr['scores'])} screened parameters (range secants): "
                     f"{scr['n_significant']} combinations fixed; identifiable: "
                     f"{', '.join(scr['identifiable']) or 'none'}")
    lines.append("  identified (both): "
                 f"{', '.join(ident['identifiable_overall']) or 'none'}")
    con = result["conflicts"]
    lines.append(f"conflicts: {', '.join(con['conflicting_facts']) or 'none'}")
    for p in con["pairs"]:
        lines.append(f"  {p['facts'][0]} vs {p['facts'][1]}: opposing (cos {p['cosine']:.2f})")
    for row in con["leave_one_out"]:
        if row["conflict"]:
            lines.append(f"  without {row['left_out']}: others' chi^2 "
                         f"{row['others_chi2_before']:.3g} -> {row['others_chi2_after']:.3g}"
                         f" ({', '.join(row['improved']) or 'none'} improve); predicted at "
                         f"{row['left_out_residual_predicted']:+.2f} sigma")
    if result["held_out"]:
        lines.append("held out (predicted, not fitted):")
    for f in result["held_out"]:
        b, a = f["before"], f["after"]
        verdict = (f"agrees {b['agrees']} -> {a['agrees']}" if f["expect"] else
                   f"{_fmt(b['model'])} -> {_fmt(a['model'])} {f['unit']}")
        lines.append(f"  {f['name']}: {_fmt(b['model'])} -> {_fmt(a['model'])}; {verdict}")
    tdr = result.get("time_domain_rig")
    if tdr:
        lines.append(f"time-domain rig (--time-domain-rig): max |error| vs the facts "
                     f"{tdr['max_abs_error_before_hz']:.3f} Hz at the first fit -> "
                     f"{tdr['max_abs_error_after_hz']:.3f} Hz after the corrected refit")
        for f in tdr["facts"]:
            lines.append(f"  {f['name']}: measured {f['measured_hz']:.3f}, time domain "
                         f"{f['time_domain_before_hz']:.3f} -> {f['time_domain_after_hz']:.3f}"
                         f" Hz (offset from the fast path {f['offset_hz']:+.3f})")
    for flag in result["bound_flags"]:
        lines.append(f"NOT VALID: {flag['message']}")
    return "\n".join(lines)


def _facts_type(text):
    if not str(text).strip():
        raise InputError("--facts: expected 'thesis' or a nibble-facts/1 YAML file, got ''")
    return text


def facts_arg(text):
    """The argparse ``type`` of ``--facts`` (calibrate, calibrate-check): the project's
    :func:`~nibble_drake.parsing.spec_type` around :func:`_facts_type`."""
    from nibble_drake.commands.common import spec_type

    return spec_type(_facts_type, "--facts")(text)


def register(sub):
    """Add ``calibrate``."""
    p = sub.add_parser(
        "calibrate", help="fit vehicle parameters to measured facts with a prior",
        description="Bounded scale factors of the built-in F-150's parameters (prior: "
                    "nibble_drake/vehicles/priors_f150.yaml) fitted to measured facts on "
                    "the fast paths (harmonic balance, linearised / describing-function "
                    "rig); reports every fact before and after, the changed parameters with "
                    "90 %% intervals, identifiability, conflicts and held-out predictions "
                    "(docs/calibration.md). --out DIR writes calibration.json and "
                    "vehicle_overlay.yaml (for --vehicle).")
    p.add_argument("--facts", required=True, metavar="F", type=facts_arg,
                   help="'thesis' (the built-in facts) or a nibble-facts/1 YAML file")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--params", nargs="+", metavar="NAME", default=None,
                       help="parameters to fit (names of the prior; default: the "
                            "screen's choice)")
    which.add_argument("--screen", action="store_true",
                       help="rank every parameter of the prior one at a time at its range "
                            "ends and fit the 6 that reduce the facts' misfit most (the "
                            "default without --params)")
    p.add_argument("--time-domain-rig", action="store_true",
                   help="then correct the rig facts to the time domain: the time-domain "
                        "backbone's offset from the fast path at the fitted vehicle, a warm "
                        "refit, the backbone again (one output-space-mapping step; about "
                        "3 min more)")
    p.add_argument("--hold-out", nargs="+", metavar="NAME", default=None,
                   help="facts to predict instead of fit (besides those marked holdout)")
    add_out(p)
    add_json(p)
    p.set_defaults(handler=_run)

