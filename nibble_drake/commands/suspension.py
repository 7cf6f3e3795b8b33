"""``nibble-drake suspension-static`` and ``suspension-rig``: the double-wishbone corner."""

import math

import numpy as np

from nibble_drake.commands.common import (
    add_json,
    add_out,
    add_vehicle,
    deprecated_store_action,
    grid_type,
    number_type,
    out_dir,
    parse_grid,
    parse_number,
    vehicle_from_args,
    write_csv,
)


def _static(args):
    from nibble_drake.diagrams.suspension_rig import (
        build_suspension_rig,
        corner_modes,
        linearize_rig,
        solve_static,
    )
    from nibble_drake.systems.suspension import corner_report

    vehicle = vehicle_from_args(args)
    rig = build_suspension_rig(vehicle)
    ctx = solve_static(rig)
    rep = corner_report(ctx, rig.model, "left")
    curb = rig.model.curb
    al = rep["alignment"]
    kin = curb.kinematics
    lin = linearize_rig(rig, ctx)
    result = {
        "camber_deg": math.degrees(al["camber"]),
        "caster_deg": math.degrees(al["caster"]),
        "kpi_deg": math.degrees(al["kpi"]),
        "toe_deg": math.degrees(al["toe"]),
        "scrub_mm": 1e3 * al["scrub"],
        "trail_mm": 1e3 * al["trail"],
        "tie_rod_force_N": rep["tie_rod_force"],
        "upper_joint_gap_mm": 1e3 * rep["upper_joint_gap"],
        "strut_force_N": rep["strut_force"],
        "strut_free_length_m": curb.strut_free_length,
        "tie_rod_free_length_m": vehicle.suspension.tie_rod_free_length,
        "tie_rod_zero_toe_distance_m": kin.tie_rod_length,
        "lca_angle_deg": math.degrees(curb.q["lca_pivot"]),
        "uca_angle_deg": math.degrees(curb.q["uca_pivot"]),
        "sp_camber_rotation_deg": math.degrees(kin.camber_rotation),
        "sp_caster_rotation_deg": math.degrees(kin.caster_rotation),
        "wheel_centre_mm": (1e3 * rep["wheel_centre"]).tolist(),
        "static_wheel_load_N": vehicle.suspension.corner_load,
        "modes": corner_modes(rig, lin),
    }
    lines = [
        "Curb configuration of the left corner (static equilibrium, corner frame):",
        f"  camber {result['camber_deg']:+.3f} deg   caster {result['caster_deg']:.3f} deg   "
        f"KPI {result['kpi_deg']:.3f} deg   toe {result['toe_deg']:+.3f} deg (toe-in +)",
        f"  scrub radius {result['scrub_mm']:+.1f} mm   mechanical trail "
        f"{result['trail_mm']:+.1f} mm",
        f"  lower arm {result['lca_angle_deg']:+.3f} deg, upper arm "
        f"{result['uca_angle_deg']:+.3f} deg from the Table 4.1 design position",
        f"  tie-rod force {result['tie_rod_force_N']:+.1f} N (tension +), strut force "
        f"{result['strut_force_N']:.1f} N, strut free length "
        f"{result['strut_free_length_m']:.4f} m",
        f"  upper-joint gap {result['upper_joint_gap_mm']:.4f} mm",
        "Corner modes (inner tie rod fixed):",
    ]
    lines += _mode_lines(result["modes"])
    return result, "\n".join(lines)


def _rig(args):
    from nibble_drake.diagrams.suspension_rig import (
        mode_sensitivities,
        rig_sweep,
        wheel_travel_study,
    )

    force = parse_number(args.force_N, "--force-n", positive=True)
    freqs = parse_grid(args.freq_hz, "--freq-hz", positive=True, maximum=1000.0)
    vehicle = vehicle_from_args(args)
    res = rig_sweep(vehicle, direction=args.direction, force_N=force, freqs_hz=freqs,
                    toe=args.toe, rack=args.rack)
    res.pop("_H")
    res["in_band_modes"] = mode_sensitivities(vehicle, toe=args.toe, rack=args.rack,
                                              fmin=float(freqs.min()), fmax=float(freqs.max()))
    out = out_dir(args)
    if out is not None:
        travel = wheel_travel_study(vehicle, travel_m=vehicle.suspension.wheel_travel_range)
        res["wheel_travel"] = travel
        res["plots"] = _plots(out, res, travel, args)
    lines = [f"Suspension rig, {args.direction} hub force {force:g} N, toe {args.toe}, "
             f"inner tie rod {args.rack}:",
             "  f (Hz)   tie-rod force (N)   knuckle yaw (deg)"]
    for f, t, y in zip(res["frequencies_hz"], res["tie_rod_force_amplitude_N"],
                       res["knuckle_yaw_amplitude_deg"], strict=True):
        lines.append(f"  {f:6.2f}   {t:17.2f}   {y:17.5f}")
    lines.append("Modes:")
    lines += _mode_lines(res["modes"])
    for m in res["in_band_modes"]:
        top = ", ".join(f"{k} {v:+.2f}" for k, v in m["dominant_parameters"].items())
        lines.append(f"In band: {m['label']} {m['frequency_hz']:.2f} Hz; "
                     f"d ln f / d ln p: {top}")
    if out is not None:
        lines.append("Plots: " + ", ".join(res["plots"]))
    return res, "\n".join(lines)


def _mode_lines(modes):
    lines = []
    for m in modes:
        if not m["overdamped"]:
            lines.append(f"  {m['frequency_hz']:8.2f} Hz  zeta {m['damping_ratio']:.3f}  "
                         f"{m['label']}")
    real = [m for m in modes if m["overdamped"]]
    if real:
        lines.append("  real (overdamped) poles, |lambda|/2pi Hz: " + ", ".join(
            f"{m['frequency_hz']:.1f} ({m['label']})" for m in real))
    return lines


def _plots(out, res, travel, args):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    f = np.asarray(res["frequencies_hz"])
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    a1.plot(f, res["tie_rod_force_amplitude_N"], "o-")
    a1.set_ylabel("tie-rod force amplitude (N)")
    a1.set_title(f"{args.direction} hub force {float(args.force_N):g} N, toe {args.toe}")
    a2.plot(f, res["knuckle_yaw_amplitude_deg"], "o-")
    a2.set_ylabel("knuckle yaw (toe) amplitude (deg)")
    a2.set_xlabel("frequency (Hz)")
    for m in res["modes"]:
        if f.min() <= m["frequency_hz"] <= f.max() and not m["overdamped"]:
            for ax in (a1, a2):
                ax.axvline(m["frequency_hz"], color="grey", ls=":")
            a1.annotate(m["label"], (m["frequency_hz"], a1.get_ylim()[1]), fontsize=7,
                        rotation=90, va="top", ha="right")
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
    path = out / f"suspension_rig_{args.direction}_{args.toe}.png"
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    paths.append(str(path))
    paths.append(write_csv(path.with_suffix(".csv"), {
        "frequency_hz": list(f),
        "tie_rod_force_amplitude_N": list(res["tie_rod_force_amplitude_N"]),
        "knuckle_yaw_amplitude_deg": list(res["knuckle_yaw_amplitude_deg"])}))

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 4))
    a1.plot(travel["camber_deg"], travel["travel_mm"], "o-")
    a1.set_xlabel("camber (deg, top outboard +)")
    a1.set_ylabel("wheel travel (mm, bump +)")
    a2.plot(travel["toe_deg"], travel["travel_mm"], "o-")
    a2.set_xlabel("toe (deg, toe-in +)")
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
    fig.suptitle("Camber and toe over wheel travel (quasi-static, inner tie rod fixed)")
    path = out / "suspension_camber_toe_travel.png"
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    paths.append(str(path))
    paths.append(write_csv(path.with_suffix(".csv"), {
        "travel_mm": list(travel["travel_mm"]), "camber_deg": list(travel["camber_deg"]),
        "toe_deg": list(travel["toe_deg"])}))
    return paths


def register(sub):
    """Add ``suspension-static`` and ``suspension-rig``."""
    p = sub.add_parser(
        "suspension-static", help="curb equilibrium and alignment of the double-wishbone corner",
        description="Solve the corner's static equilibrium at curb (Table 4.1/4.2 geometry, "
                    "corner load, gravity) and report camber, caster, kingpin inclination, toe, "
                    "scrub radius, mechanical trail, tie-rod and strut forces, the upper "
                    "ball-joint gap and the corner modes (inner tie rod fixed).")
    add_vehicle(p)
    add_json(p)
    p.set_defaults(handler=_static)

    p = sub.add_parser(
        "suspension-rig", help="corner with a sinusoidal force at the wheel centre (FRF sweep)",
        description="Steady-state response of the corner (inner tie rod fixed) to a "
                    "sinusoidal fore-aft or vertical force at the wheel centre, from the "
                    "AutoDiff linearisation about the curb equilibrium: tie-rod force and "
                    "knuckle yaw (toe) amplitudes per frequency, and the labelled modes.")
    p.add_argument("--direction", required=True, choices=("fore_aft", "vertical"),
                   help="direction of the hub force (corner frame)")
    p.add_argument("--force-n", "--force-N", dest="force_N", default="200",
                   type=number_type("--force-n", positive=True, maximum=1e5),
                   action=deprecated_store_action(), deprecated=["--force-N"],
                   help="force amplitude in newtons (default 200, as thesis ch. 4; "
                        "--force-N: the old spelling, deprecated)")
    p.add_argument("--freq-hz", dest="freq_hz", default="1:20:0.5",
                   type=grid_type("--freq-hz", positive=True, maximum=1000.0),
                   help="frequencies: start:stop:step, a comma list or one value (Hz)")
    p.add_argument("--toe", choices=("free", "locked"), default="free",
                   help="free: normal tie rod; locked: knuckle rotation about the kingpin "
                        "blocked (thesis fig. 6.10)")
    p.add_argument("--rack", choices=("fixed", "mass"), default="fixed",
                   help="inner tie rod fixed (thesis ch. 4) or on a rack mass")
    add_vehicle(p)
    add_json(p)
    add_out(p)
    p.set_defaults(handler=_rig)
