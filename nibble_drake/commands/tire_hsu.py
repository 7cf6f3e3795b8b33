"""``nibble-drake tire-hsu``: the tire on a High Speed Uniformity machine.

The hub is held on a fixed spindle and the tire rolls on a drum at the given
surface speed and radial load; the command reports the first- and
second-order tangential (T1H, T2H) and radial (R1H, R2H) hub-force amplitudes
of the steady state, from the time domain (fit on whole wheel periods).
"""


from nibble_drake.commands.common import (
    add_json,
    add_out,
    add_vehicle,
    grid_type,
    number_type,
    out_dir,
    parse_grid,
    parse_number,
    vehicle_from_args,
)
from nibble_drake.params import Nonuniformity
from nibble_drake.progress import Progress
from nibble_drake.units import (
    deg_to_rad,
    g_to_kg,
    mph_to_mps,
    rad_to_deg,
    wheel_frequency_hz,
)

MAX_SPEED_MPH = 200.0


def register(sub):
    """Add the ``tire-hsu`` command."""
    p = sub.add_parser(
        "tire-hsu", help="tire force variation on an HSU machine (fixed hub, drum)",
        description="Hub-force harmonics T1H/R1H/T2H/R2H (N) of the nonuniform rigid-ring "
                    "tire on a High Speed Uniformity machine: hub held, contact patch on "
                    "the drum. --imbalance-g is a wheel weight at the rim radius R_H (as "
                    "on a balancing machine); --tread-imbalance-g a mass on the tread ring.")
    speed = p.add_mutually_exclusive_group(required=True)
    speed.add_argument("--speed-mph", metavar="V", help="drum surface speed, mph",
                       type=number_type("--speed-mph", positive=True, maximum=MAX_SPEED_MPH))
    speed.add_argument("--speeds-mph", metavar="GRID",
                       type=grid_type("--speeds-mph", positive=True, maximum=MAX_SPEED_MPH),
                       help="speed grid, start:stop:step or a,b,c (mph); values become lists")
    p.add_argument("--imbalance-g", default="0", metavar="G",
                   type=number_type("--imbalance-g", minimum=0.0, maximum=5000.0),
                   help="wheel weight at the rim radius R_H, grams (default 0)")
    p.add_argument("--imbalance-angle-deg", default="0", metavar="DEG",
                   type=number_type("--imbalance-angle-deg"),
                   help="its angle from the contact point at t=0, spin direction (deg)")
    p.add_argument("--tread-imbalance-g", default="0", metavar="G",
                   type=number_type("--tread-imbalance-g", minimum=0.0, maximum=5000.0),
                   help="imbalance mass on the tread ring (the thesis's m), grams")
    p.add_argument("--tread-imbalance-angle-deg", default="0", metavar="DEG",
                   type=number_type("--tread-imbalance-angle-deg"),
                   help="its angle, deg (default 0)")
    p.add_argument("--runout-mm", default="0", metavar="MM",
                   type=number_type("--runout-mm", minimum=0.0, maximum=20.0),
                   help="first-harmonic radial run-out amplitude, mm")
    p.add_argument("--runout-angle-deg", default="0", metavar="DEG",
                   type=number_type("--runout-angle-deg"), help="its angle, deg (default 0)")
    p.add_argument("--stiffness-variation-1h", default="0", metavar="RATIO",
                   type=number_type("--stiffness-variation-1h", minimum=0.0, maximum=0.99),
                   help="first-harmonic contact-stiffness variation ratio (0 <= r < 1)")
    p.add_argument("--stiffness-variation-2h", default="0", metavar="RATIO",
                   type=number_type("--stiffness-variation-2h", minimum=0.0, maximum=0.99),
                   help="second-harmonic contact-stiffness variation ratio (0 <= r < 1)")
    p.add_argument("--load-n", default=None, metavar="N",
                   type=number_type("--load-n", minimum=0.0, maximum=1e5),
                   help="radial load on the drum, N (default: the vehicle's corner load)")
    p.add_argument("--model", default="integration", choices=("integration", "model1"),
                   help="integration = Table 3.2 Model 5 (default); model1 = Table 3.1 "
                        "literature tire, plain springs")
    p.add_argument("--split", action="store_true",
                   help="also report each nonuniformity's blocked-force T1H/R1H "
                        "(key 'contributions')")
    add_vehicle(p)
    add_json(p)
    add_out(p)
    p.set_defaults(handler=_run)


def _nonuniformity(args):
    ratio = {"minimum": 0.0, "maximum": 0.99}
    return Nonuniformity(
        rim_mass=g_to_kg(parse_number(args.imbalance_g, "--imbalance-g", minimum=0.0,
                                      maximum=5000.0)),
        rim_angle=deg_to_rad(parse_number(args.imbalance_angle_deg, "--imbalance-angle-deg")),
        tread_mass=g_to_kg(parse_number(args.tread_imbalance_g, "--tread-imbalance-g",
                                        minimum=0.0, maximum=5000.0)),
        tread_angle=deg_to_rad(parse_number(args.tread_imbalance_angle_deg,
                                            "--tread-imbalance-angle-deg")),
        runout_amplitude=parse_number(args.runout_mm, "--runout-mm", minimum=0.0,
                                      maximum=20.0) * 1e-3,
        runout_angle=deg_to_rad(parse_number(args.runout_angle_deg, "--runout-angle-deg")),
        stiffness_variation_1h=parse_number(args.stiffness_variation_1h,
                                            "--stiffness-variation-1h", **ratio),
        stiffness_variation_2h=parse_number(args.stiffness_variation_2h,
                                            "--stiffness-variation-2h", **ratio),
    )


def hsu_results_mapping(row, nu):
    """The HSU results of one speed (``row``) in the format ``tolerance --hsu`` reads
    (``nibble_drake/systems/force_variation.py``): amplitudes and phases at that reference
    speed, each harmonic's ``source`` (its speed scaling) from the tire's nonuniformity:
    ``imbalance`` (rim or tread mass), ``runout`` or ``stiffness``; ``fixed`` (no scaling)
    when the tire has none or several kinds."""
    kinds = set()
    if nu.rim_mass > 0 or nu.tread_mass > 0:
        kinds.add("imbalance")
    if nu.runout_amplitude > 0:
        kinds.add("runout")
    if nu.stiffness_variation_1h > 0 or nu.stiffness_variation_2h > 0:
        kinds.add("stiffness")
    source = kinds.pop() if len(kinds) == 1 else "fixed"
    out = {"reference_speed_mph": row["speed_mph"]}
    for key in ("t1h", "r1h", "t2h", "r2h"):
        phase = row.get(f"{key}_phase_deg", 0.0)
        out[key] = {"amplitude_N": row[f"{key}_N"], "phase_deg": phase, "source": source}
    return out


def _run(args):
    from nibble_drake.diagrams.hsu_rig import simulate_hsu  # heavy import, after parsing

    single = args.speed_mph is not None
    if single:
        speeds = [parse_number(args.speed_mph, "--speed-mph", positive=True,
                               maximum=MAX_SPEED_MPH)]
    else:
        speeds = [float(v) for v in parse_grid(args.speeds_mph, "--speeds-mph", positive=True,
                                                maximum=MAX_SPEED_MPH)]
    nu = _nonuniformity(args)
    vehicle = vehicle_from_args(args)
    load = vehicle.suspension.corner_load if args.load_n is None else parse_number(
        args.load_n, "--load-n", minimum=0.0, maximum=1e5)
    out = out_dir(args)
    tire = vehicle.tire
    radius = tire.rolling_radius if args.model == "integration" else \
        tire.literature.ring_radius
    rim_radius = tire.rim_radius if args.model == "integration" else \
        tire.literature.hub_radius
    rows = []
    contributions = []
    progress = Progress(len(speeds), "tire-hsu")
    for v_mph in speeds:
        r = simulate_hsu(tire=tire, nonuniformity=nu, speed=mph_to_mps(v_mph),
                         static_load=load, model=args.model, split_contributions=args.split)
        rows.append({
            "speed_mph": v_mph, "t1h_N": r.t1h, "r1h_N": r.r1h, "t2h_N": r.t2h,
            "r2h_N": r.r2h, "t1h_phase_deg": rad_to_deg(r.t1h_phase),
            "r1h_phase_deg": rad_to_deg(r.r1h_phase),
            "t2h_phase_deg": rad_to_deg(r.t2h_phase), "r2h_phase_deg": rad_to_deg(r.r2h_phase),
            "wheel_hz": wheel_frequency_hz(mph_to_mps(v_mph), radius),
            "rim_weight_analytic_N": nu.rim_mass * rim_radius * r.omega ** 2,
        })
        if args.split:
            contributions.append({k: {"t1h_N": t, "r1h_N": z}
                                  for k, (t, z) in r.contributions.items()
                                  if k != "hub_motion"})
        progress.update()
    progress.close()
    keys = list(rows[0])
    result = {k: (rows[0][k] if single else [row[k] for row in rows]) for k in keys}
    result.update({"load_N": load, "model": args.model,
                   "imbalance_g": nu.rim_mass * 1e3, "tread_imbalance_g": nu.tread_mass * 1e3,
                   "runout_mm": nu.runout_amplitude * 1e3})
    if not single:
        result["speeds_mph"] = result["speed_mph"]  # the list's key; speed_mph: deprecated
        result["deprecated_keys"] = {"speed_mph": "speeds_mph (speed_mph as a list is kept "
                                                  "for one release)"}
    result["hsu_results"] = hsu_results_mapping(rows[-1], nu)
    if args.split:
        result["contributions"] = contributions[0] if single else contributions
    if out is not None:
        result["files"] = _write(out, rows, result)
    lines = [f"{'mph':>6} {'Hz':>6} {'T1H N':>9} {'R1H N':>9} {'T2H N':>9} {'R2H N':>9} "
             f"{'m R_H W^2':>10}"]
    for row in rows:
        lines.append(f"{row['speed_mph']:6.1f} {row['wheel_hz']:6.2f} {row['t1h_N']:9.3f} "
                     f"{row['r1h_N']:9.3f} {row['t2h_N']:9.3f} {row['r2h_N']:9.3f} "
                     f"{row['rim_weight_analytic_N']:10.3f}")
    return result, "\n".join(lines)


def _write(out, rows, result):
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    csv_path = out / "tire_hsu.csv"
    with csv_path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    files.append(str(csv_path))
    v = [r["speed_mph"] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for key, label in (("t1h_N", "T1H"), ("r1h_N", "R1H"), ("t2h_N", "T2H"),
                       ("r2h_N", "R2H")):
        ax.plot(v, [r[key] for r in rows], "o-", label=label, ms=3)
    if result["imbalance_g"] > 0:
        ax.plot(v, [r["rim_weight_analytic_N"] for r in rows], "k--", lw=1,
                label="m R_H Omega^2 (rim weight)")
    ax.set_xlabel("drum speed (mph)")
    ax.set_ylabel("hub force amplitude (N)")
    ax.set_title(f"HSU rig, load {result['load_N']:.0f} N: rim {result['imbalance_g']:g} g, "
                 f"tread {result['tread_imbalance_g']:g} g, run-out {result['runout_mm']:g} mm",
                 fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    png = out / "tire_hsu.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    files.append(str(png))
    return files
