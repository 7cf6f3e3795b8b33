"""The rig facts corrected to the time domain: one output-space-mapping step
(``nibble-drake calibrate --time-domain-rig``, issue 26).

The fit evaluates the steering rig's resonance on the describing-function fast path; the
time-domain backbone (:func:`nibble_drake.analysis.identification.backbone.backbone`, the
reference) differs from it by 0.0-0.1 Hz on the published vehicle and by up to 0.23 Hz on
a calibrated one. The step: at the fitted vehicle, the time domain's offset from the fast
path at each rig fact's force, ``d = f_td - f_fast``; the rig facts' values shifted by
``-d`` (so that fast path + d meets the measured value); a warm refit from the
solution of the same parameters and the friction element's shape (:data:`SHAPE`); the
time-domain backbone again at the new vehicle, reported against the measured values
(``time_domain_rig``). The road facts are unchanged (their
fast path is checked against the time domain separately, docs/calibration.md).
"""

import dataclasses as dc

SHAPE = ("friction.iwan.breakaway", "friction.iwan.stiffness_scale")
"""Added to the refit: the friction element's shape. The first fit's parameters move the
whole backbone; the time domain's offset is not uniform over the forces (+0.23 Hz at 10-15
lbf, 0 at 5 and 20 lbf on the calibrated F-150), and with the same six parameters the
refit did not move the 15 lbf error (0.329 -> 0.328 Hz); with these two it fell to 0.235."""


def time_domain_rig(facts, vehicle, priors, result, *, jobs=2, progress=None):
    """Time-domain resonances (Hz) at the rig facts among ``facts`` fitted in ``result``,
    on its fitted vehicle: ``{fact name: Hz}`` ({} when no rig fact was fitted)."""
    from nibble_drake.analysis.calibration.priors import vehicle_at
    from nibble_drake.analysis.identification.backbone import backbone

    fitted = {r["name"] for r in result["facts"]}
    rows = [f for f in facts if f.kind == "rig_resonance" and f.name in fitted]
    if not rows:
        return {}
    calibrated = vehicle_at(vehicle, priors, result["settings"])
    forces = [f.force_n for f in rows]
    if progress is not None:
        progress(f"calibrate: time-domain rig backbone at {len(forces)} forces")
    td = backbone(calibrated, forces, jobs=jobs)["resonance_hz"]
    return {r.name: float(f) for r, f in zip(rows, td, strict=True)}


def corrected_facts(facts, result, td):
    """The facts with each rig fact's value shifted by the time domain's offset from the
    fast path at the fitted vehicle (``td``: :func:`time_domain_rig`)."""
    fast = {r["name"]: r["after"]["model"] for r in result["facts"]}
    out = []
    for f in facts:
        if f.name in td and fast.get(f.name) is not None:
            out.append(dc.replace(f, value=f.value - (td[f.name] - fast[f.name])))
        else:
            out.append(f)
    return out


def refit_to_time_domain_rig(facts, priors, vehicle, result, *, calibrate, jobs=2,
                             progress=None, params=None, **options):
    """The step of the module docstring: ``(new result, report)``; the new result is
    ``result`` itself when it has no rig fact. ``params``: the refit's parameters
    (default the first fit's and :data:`SHAPE`), starting from the first fit's settings
    (others published)."""
    td0 = time_domain_rig(facts, vehicle, priors, result, jobs=jobs, progress=progress)
    if not td0:
        return result, None
    fixed = corrected_facts(facts, result, td0)
    start = {p["name"]: p["setting"] for p in result["parameters"]}
    if params is None:
        params = list(start) + [n for n in SHAPE if n not in start and n in priors.names()]
    new = calibrate(fixed, priors, vehicle, params=list(params), start=start,
                    progress=progress, **options)
    # the screen and the all-parameter identifiability of the first fit (near this one)
    new["screen"] = result.get("screen")
    if "at_solution" in result["identifiability"]:
        new["identifiability"]["at_solution"] = result["identifiability"]["at_solution"]
        ok = set(new["identifiability"]["identifiable"])
        ok &= set(result["identifiability"]["at_solution"]["identifiable"])
        new["identifiability"]["identifiable_overall"] = [
            n for n in new["identifiability"]["scores"] if n in ok]
    td1 = time_domain_rig(facts, vehicle, priors, new, jobs=jobs, progress=progress)
    measured = {f.name: f.value for f in facts if f.name in td0}
    for row in new["facts"]:
        # the rows state the measured value; the fitted (shifted) one beside it: "after"
        # is the fast path plus the time domain's offset against the measured value
        if row["name"] in measured:
            row["value_fitted"], row["value"] = row["value"], measured[row["name"]]
            row["corrected_to_time_domain"] = True
    report = {"method": "one output-space-mapping step: rig facts shifted by the time "
                        "domain's offset from the fast path at the first fit, warm refit "
                        "with the friction element's shape added",
              "parameters": list(params),
              "facts": [{"name": n, "measured_hz": measured[n],
                         "time_domain_before_hz": td0[n], "time_domain_after_hz": td1[n],
                         "offset_hz": td0[n] - next(r["after"]["model"]
                                                    for r in result["facts"]
                                                    if r["name"] == n),
                         "error_after_hz": td1[n] - measured[n]} for n in td0],
              "first_fit_settings": result["settings"]}
    report["max_abs_error_before_hz"] = max(abs(td0[n] - measured[n]) for n in td0)
    report["max_abs_error_after_hz"] = max(abs(r["error_after_hz"]) for r in report["facts"])
    return new, report
