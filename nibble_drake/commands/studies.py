"""``nibble-drake sensitivity`` and ``nibble-drake tolerance``: design studies on the fast
order-1 response (harmonic balance with the friction, or friction stuck; see
:mod:`nibble_drake.analysis.linear.vehicle.response`)."""

import csv
import sys

from nibble_drake.commands.common import (
    add_json,
    add_out,
    add_vehicle,
    grid_type,
    integer_type,
    load_hsu,
    number_type,
    out_dir,
    parse_grid,
    parse_number,
    path_type,
    vehicle_from_args,
    write_csv,
)
from nibble_drake.errors import InputError, WorkFailed
from nibble_drake.progress import Progress

GRADIENT_METHOD = {
    "periodic": "implicit differentiation of the harmonic-balance fixed point: partials at "
                "fixed friction amplitudes by central differences (1e-4 in ln p) of the "
                "AutoDiff linearisation, describing functions and excitation; amplitude "
                "Jacobian by central differences; parabola-vertex derivatives by AutoDiffXd "
                "over all parameters at once",
    "linear": "friction stuck: central differences (1e-4 in ln p) of the AutoDiff "
              "linearisation and excitation at each speed; parabola-vertex derivatives by "
              "AutoDiffXd over all parameters at once",
}


def _speeds(args):
    return parse_grid(args.speeds_mph, "--speeds-mph", minimum=5.0, maximum=200.0)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# ------------------------------------------------------------------ sensitivity
def _sensitivity(args):
    from nibble_drake.analysis.studies import vehicle_sensitivity as vs
    from nibble_drake.analysis.studies.sensitivity import rank, tornado_plot
    vehicle = vehicle_from_args(args)
    speeds = _speeds(args)
    if speeds.size < 3:
        raise InputError("--speeds-mph: expected at least 3 speeds (the peak is refined "
                         "by a parabola)")
    imbalance = parse_number(args.imbalance_g, "--imbalance-g", positive=True, maximum=5000)
    pct = (None if args.variation_pct is None
           else parse_number(args.variation_pct, "--variation-pct", minimum=1e-6,
                             maximum=99.0))
    every = vs.parameter_names(vehicle, args.method)
    if args.params:
        names = list(dict.fromkeys(args.params))
    elif args.all_params:
        names = every
    else:
        names = [n for n, *_ in vs.THESIS_VARIATIONS]
    for n in names:
        if vs.parameter_value(vehicle, n) == 0:
            raise InputError(f"--params {n}: not a nonzero number (got 0)")
    thesis_pct = {n: p for n, p, *_ in vs.THESIS_VARIATIONS}
    kw = {"speeds_mph": speeds, "imbalance_g": imbalance, "model": args.model,
          "method": args.method, "friction_model": args.friction}

    groups = {}  # pct -> names
    skipped = []
    for n in names:
        p = pct if pct is not None else (thesis_pct.get(n, 10.0) if not args.params
                                         else 10.0)
        reason = _invalid_variation(vehicle, n, p)
        if reason is not None:
            if not args.all_params:
                raise InputError(f"--params {n}: a +-{p:g} % variation is not a valid "
                                 f"vehicle ({reason})")
            skipped.append({"name": n, "variation_pct": p, "reason": reason})
            continue
        groups.setdefault(p, []).append(n)
    names = [n for n in names if n not in {s["name"] for s in skipped}]
    variations = []
    with Progress(len(groups), "variations") as prog:
        for p, group in groups.items():
            variations += vs.run_variations(vehicle, group, p, **kw)
            prog.update()
    order = {n: i for i, n in enumerate(names)}
    variations.sort(key=lambda v: order[v.name])
    rows = vs.variation_rows(variations)

    if args.gradients == "all":
        grad_names = every + [n for n in names if n not in every]
    else:
        grad_names = names
    with Progress(len(grad_names), "gradients") as prog:
        g = vs.gradients(vehicle, grad_names, progress=lambda i, n: prog.update(), **kw)
    gp = g["gradients"]["peak_sw_accel_dps2"]
    ranking = sorted(({"name": n, "d_peak_d_log_param": gp[n],
                       "d_critical_speed_d_log_param": g["gradients"]["critical_speed_mph"][n],
                       "value": vs.parameter_value(vehicle, n)} for n in grad_names),
                     key=lambda r: -abs(r["d_peak_d_log_param"]))
    table = rank(variations, "peak_sw_accel_dps2")
    base = g["base"]
    result = {
        "parameters": rows,
        "skipped": skipped,
        "gradients": gp,
        "critical_speed_gradients": g["gradients"]["critical_speed_mph"],
        "resonance_frequency_gradients": g["gradients"]["resonance_frequency_hz"],
        "gradient_ranking": ranking,
        "variation_ranking": table,
        "base": {k: base[k] for k in vs.RESPONSES},
        "speeds_mph": speeds.tolist(), "imbalance_g": imbalance, "model": args.model,
        "method": args.method,
        "response_model": _response_model(vehicle, args),
        "base_on_edge": bool(base["on_edge"]),
        "gradient_method": GRADIENT_METHOD[args.method],
        "gradient_units": "response units per unit change of ln(parameter)",
        "plots": [],
    }
    result["caveats"] = _edge_caveats(base, rows, speeds)
    sobol_n = args.sobol_n
    if sobol_n:
        ranges = {n: p for p, group in groups.items() for n in group}
        with Progress(sobol_n * (len(ranges) + 2), "sobol") as prog:
            sob = vs.sobol(vehicle, ranges, sobol_n, progress=lambda i, n: prog.update(), **kw)
        result["sobol"] = {"ranges_pct": ranges, "n": sobol_n,
                           "n_evaluations": sob["peak_sw_accel_dps2"]["n_evaluations"],
                           **{resp: r["indices"] for resp, r in sob.items()}}
    out = out_dir(args)
    if out is not None:
        path = out / "sensitivity_tornado.png"
        tornado_plot(table, path, response_label="peak order-1 SW accel, deg/s^2",
                     pct=pct, base_response=base["peak_sw_accel_dps2"])
        result["plots"].append(str(path))
        result["plots"].append(str(_gradient_plot(ranking[:20], out / "sensitivity_gradients.png")))
        with open(out / "sensitivity_gradients.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(ranking[0]))
            w.writeheader()
            w.writerows(ranking)
        with open(out / "sensitivity_variations.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    lines = [f"base: peak {base['peak_sw_accel_dps2']:.0f} deg/s^2 at "
             f"{base['critical_speed_mph']:.2f} mph ({base['resonance_frequency_hz']:.2f} Hz), "
             f"{imbalance:g} g, {args.model}, {result['response_model']}",
             f"{'parameter':44s} {'var %':>7s} {'peak %':>8s} {'crit mph':>9s}"]
    for r in rows:
        lines.append(f"{r['name']:44s} {r['variation_pct']:+7.1f} "
                     f"{r['peak_sw_accel_change_pct']:+8.2f} "
                     f"{r['critical_speed_change_mph']:+9.3f}"
                     + (" *" if r["critical_speed_at_grid_end"] else ""))
    if any(r["critical_speed_at_grid_end"] for r in rows):
        lines.append("  * critical speed at the grid end: its change is bounded by the grid")
    lines += [f"caveat: {c}" for c in result["caveats"]]
    for c in result["caveats"]:
        sys.stderr.write(f"sensitivity: caveat: {c}\n")
    lines.append("largest d peak / d ln p (deg/s^2):")
    for r in ranking[:12]:
        lines.append(f"  {r['name']:44s} {r['d_peak_d_log_param']:+10.1f}")
    return result, "\n".join(lines)


def _edge_caveats(base, rows, speeds):
    """Caveats for optima on the speed grid's end (not peaks: the maximum lies beyond)."""
    caveats = []
    ends = f"{speeds[0]:g}-{speeds[-1]:g} mph"
    if base["on_edge"]:
        caveats.append(f"the base's critical speed {base['critical_speed_mph']:g} mph is at "
                       f"the grid end ({ends}), not a peak; widen --speeds-mph")
    edge = sorted({r["name"] for r in rows if r["critical_speed_at_grid_end"]})
    if edge:
        caveats.append(f"{len(edge)} variation(s) have their critical speed at the grid end "
                       f"({', '.join(edge[:4])}{', ...' if len(edge) > 4 else ''}): their "
                       "critical-speed changes are bounded by the grid; widen --speeds-mph")
    return caveats


def _response_model(vehicle, args):
    from nibble_drake.analysis.linear.vehicle.response import response_model

    return response_model(args.method, args.friction or vehicle.friction.model)


def _invalid_variation(vehicle, name, pct):
    """None when ``name`` at (1 -/+ pct/100) x its value validates, else the reason."""
    from nibble_drake.analysis.studies.vehicle_sensitivity import parameter_value, vehicle_with

    value = parameter_value(vehicle, name)
    for f in (1 - pct / 100, 1 + pct / 100):
        try:
            vehicle_with(vehicle, {name: value * f})
        except InputError as e:
            return str(e)
    return None


def _gradient_plot(rows, path):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.0, 0.35 * len(rows) + 1.2))
    y = list(range(len(rows)))[::-1]
    ax.barh(y, [r["d_peak_d_log_param"] for r in rows], color="tab:green")
    ax.set_yticks(y, [r["name"] for r in rows])
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("d peak order-1 SW accel / d ln(parameter), deg/s^2")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# ------------------------------------------------------------------ tolerance
def _tolerance(args):
    from nibble_drake.analysis.studies.vehicle_tolerance import tolerance

    if not args.round_trip:
        for option, value in (("--round-trip-friction", args.round_trip_friction),
                              ("--round-trip-duration-s", args.round_trip_duration_s)):
            if value is not None:
                raise InputError(f"{option}: only with --round-trip")
    vehicle = vehicle_from_args(args)
    speeds = _speeds(args)
    threshold = parse_number(args.threshold_dps2, "--threshold-dps2", positive=True)
    hsu = None if args.hsu is None else load_hsu(args.hsu)
    with Progress(2 * speeds.size, "tolerance") as prog:
        result = tolerance(vehicle, speeds_mph=speeds, threshold_dps2=threshold,
                           model=args.model, method=args.method, friction_model=args.friction,
                           hsu=hsu, progress=prog.update)
    if args.round_trip:
        result["round_trip"] = _round_trip(vehicle, result, args)
    result["plots"] = []
    out = out_dir(args)
    if out is not None:
        result["plots"].append(str(_tolerance_plot(result, out / "tolerance.png")))
        result["files"] = [write_csv(out / "tolerance.csv", {
            "speed_mph": list(result["speeds_mph"]),
            "admissible_imbalance_g": list(result["admissible_imbalance_g"]),
            "admissible_t1h_N": list(result["admissible_t1h_N"])}), *result["plots"]]
    lines = [f"threshold {threshold:g} deg/s^2 ({args.model}, {result['response_model']})",
             f"max imbalance {result['max_imbalance_g']:.2f} g (limiting speed "
             f"{result['limiting_speed_mph']:g} mph)",
             f"max T1H {result['max_t1h_N']:.2f} N (limiting speed "
             f"{result['t1h_limiting_speed_mph']:g} mph)"]
    if args.round_trip:
        rt = result["round_trip"]
        lines.append(f"round trip: {rt['imbalance_g']:.3f} g at {rt['speed_mph']:g} mph, "
                     f"time domain ({rt['friction']} friction, {rt['duration_s']:g} s) "
                     f"{rt['time_domain_dps2']:.1f} deg/s^2 ({rt['error_pct']:+.2f} %)")
    if hsu is not None:
        h = result["hsu"]
        lines.append(f"tire {args.hsu}: {'PASS' if h['pass'] else 'FAIL'}, max "
                     f"{h['max_sw_accel_dps2']:.0f} deg/s^2 at {h['speed_of_max_mph']:g} mph")
        if not h["pass"]:
            raise WorkFailed(f"tire {args.hsu}: FAIL (max {h['max_sw_accel_dps2']:.0f} deg/s^2 "
                             f"at {h['speed_of_max_mph']:g} mph, threshold {threshold:g})",
                             result, "\n".join(lines))
    return result, "\n".join(lines)


def _round_trip(vehicle, result, args):
    """Simulate the admissible imbalance at the limiting speed in the time domain."""
    from nibble_drake import units
    from nibble_drake.analysis.time_domain.vehicle_run import simulate_vehicle
    from nibble_drake.params import Nonuniformity

    duration = parse_number(args.round_trip_duration_s or "1.2", "--round-trip-duration-s",
                            minimum=0.5, maximum=60.0)
    friction = args.round_trip_friction or ("linear" if args.method == "linear"
                                            else result["friction"])
    speed, grams = result["limiting_speed_mph"], result["max_imbalance_g"]
    sides = ("left",) if args.model == "corner" else ("left", "right")
    nu = {s: Nonuniformity() for s in sides}
    nu["left"] = Nonuniformity(rim_mass=units.g_to_kg(grams))
    settle = max(0.5 * duration, duration - 0.5)
    run = simulate_vehicle(vehicle, model=args.model, speed=units.mph_to_mps(speed),
                           friction=friction, nonuniformity=nu,
                           duration=duration, settle_s=settle)
    sw = run.summary["sw_accel_order1_dps2"]
    return {"speed_mph": speed, "imbalance_g": grams, "friction": friction,
            "duration_s": duration, "settle_s": settle,
            "threshold_dps2": result["threshold_dps2"], "time_domain_dps2": sw,
            "error_pct": 100.0 * (sw / result["threshold_dps2"] - 1.0),
            "wall_time_s": run.summary["wall_time_s"]}


def _tolerance_plot(result, path):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    ax.plot(result["speeds_mph"], result["admissible_imbalance_g"], "o-", ms=3,
            label="imbalance, g")
    ax.plot(result["speeds_mph"], result["admissible_t1h_N"], "s-", ms=3, label="T1H, N")
    ax.axvline(result["limiting_speed_mph"], color="grey", lw=0.8, ls="--")
    ax.set_xlabel("speed, mph")
    ax.set_ylabel("admissible amplitude")
    ax.set_yscale("log")
    ax.set_title(f"admissible nonuniformity for {result['threshold_dps2']:g} deg/s^2")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _common(p):
    p.add_argument("--speeds-mph", default="60:85:1",
                   type=grid_type("--speeds-mph", minimum=5.0, maximum=200.0),
                   help="speed grid, mph: start:stop:step or a comma list (default 60:85:1)")
    p.add_argument("--model", choices=["corner", "axle"], default="axle",
                   help="axle (both corners on one rack, the tested configuration; the "
                        "weight on the left rim) or corner (one corner, the rack's far end "
                        "held by its equivalent); default axle")
    p.add_argument("--method", choices=["periodic", "linear"], default="periodic",
                   help="periodic (default): harmonic balance with the friction's "
                        "describing functions (amplitude dependent, within ~1-2 %% of the "
                        "time domain); linear: the friction stuck (linear in the "
                        "excitation; for comparison)")
    p.add_argument("--friction", choices=["iwan", "thesis", "linear"], default=None,
                   help="friction model of the periodic response (default: the vehicle "
                        "file's, iwan; linear = stuck)")
    add_vehicle(p)
    add_json(p)
    add_out(p)


def register(sub):
    """Add ``sensitivity`` and ``tolerance``."""
    p = sub.add_parser(
        "sensitivity", help="parameter sensitivity of the speed-sweep response",
        description="Vary vehicle-file parameters by +-P % one at a time on the speed "
                    "sweep (harmonic balance with the friction by default; --method linear: "
                    "friction stuck) and report the change of the peak order-1 "
                    "steering-wheel acceleration and of the critical speed; gradients "
                    "d peak / d ln(p) for every numeric physical parameter. Without "
                    "--params: the thesis's four variations (column bearing damping "
                    "+-50 %, SW inertia +-25 %, compliant friction stiffness "
                    "(friction.iwan.stiffness_scale: every stiffness of the friction "
                    "element) and torsion bar +-20 %).")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--params", nargs="+", metavar="NAME", default=None,
                   help="vehicle-file keys to vary (e.g. steering.sw_inertia) or the "
                        "derived friction.iwan.stiffness_scale")
    which.add_argument("--all-params", action="store_true",
                   help="vary every numeric physical parameter")
    p.add_argument("--variation-pct", default=None,
                   type=number_type("--variation-pct", minimum=1e-6, maximum=99.0),
                   help="variation, percent (default: the thesis's per parameter, else 10)")
    p.add_argument("--gradients", choices=["all", "varied"], default="all",
                   help="gradients for every numeric physical parameter (default) or only "
                        "the varied ones")
    p.add_argument("--sobol-n", default=0,
                   type=integer_type("--sobol-n", minimum=0, maximum=65536, power_of_two=True),
                   help="also a global variance-based (Sobol') study over uniform +-P %% "
                        "ranges of the varied parameters with N base samples (a power of "
                        "two; N (d + 2) sweeps); default 0: off")
    p.add_argument("--imbalance-g", default="28",
                   type=number_type("--imbalance-g", positive=True, maximum=5000.0),
                   help="left rim weight, g (default 28; with --method periodic the "
                        "response and its sensitivities depend on it)")
    _common(p)
    p.set_defaults(handler=_sensitivity)

    p = sub.add_parser(
        "tolerance", help="admissible imbalance and T1H against a SW acceleration threshold",
        description="Largest left-wheel imbalance (g, at the rim radius) and largest "
                    "first-harmonic tangential force T1H (N) for which the order-1 "
                    "steering-wheel acceleration stays at or below the threshold, per speed "
                    "and overall, with the limiting speed; --hsu FILE: pass/fail of that "
                    "tire. Response: harmonic balance with the friction (default) or the "
                    "friction stuck (--method linear); see docs/sensitivity.md.")
    p.add_argument("--threshold-dps2", default="400",
                   type=number_type("--threshold-dps2", positive=True),
                   help="order-1 SW acceleration limit, deg/s^2 (default 400)")
    p.add_argument("--round-trip", action="store_true",
                   help="simulate the admissible imbalance at the limiting speed in the time "
                        "domain and report its order-1 SW acceleration (slow: ~1 min)")
    p.add_argument("--round-trip-friction", choices=["linear", "iwan", "thesis"],
                   default=None,
                   help="friction of the round-trip run (default: that of the response "
                        "model: the vehicle's for --method periodic, linear for --method "
                        "linear)")
    p.add_argument("--round-trip-duration-s", default=None,
                   type=number_type("--round-trip-duration-s", minimum=0.5, maximum=60.0),
                   help="simulated time of the round-trip run, s (default 1.2; the order "
                        "fit uses the last 0.5 s)")
    p.add_argument("--hsu", metavar="FILE", default=None, type=path_type("--hsu"),
                   help="HSU results (YAML/JSON, see tire-hsu) of a tire to pass or fail")
    _common(p)
    p.set_defaults(handler=_tolerance)
