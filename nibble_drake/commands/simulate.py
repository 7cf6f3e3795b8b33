"""``nibble-drake simulate``: one time-domain run of the corner or front axle."""

import dataclasses as dc
import math

from nibble_drake import units
from nibble_drake.commands.common import (
    add_json,
    add_out,
    add_vehicle,
    load_hsu,
    number_type,
    out_dir,
    parse_number,
    path_type,
    vehicle_from_args,
    write_csv,
)
from nibble_drake.errors import InputError, SimulationError, WorkFailed
from nibble_drake.params import PRESSURE_RANGE, Nonuniformity
from nibble_drake.plotting import save_figure, threshold_line
from nibble_drake.progress import SimulatedTimeProgress
from nibble_drake.systems.compiled import LEAF_FORMS


def add_run_condition_options(p):
    """Wheel-weight angles, right wheel, condition, friction, run length and accuracy:
    the options every vehicle run shares (simulate, sweep, population)."""
    p.add_argument("--imbalance-angle-deg", default="0",
                   type=number_type("--imbalance-angle-deg"),
                   help="angle of the left wheel weight, deg (default 0)")
    p.add_argument("--right-imbalance-g", default=None,
                   type=number_type("--right-imbalance-g", minimum=0.0, maximum=5000.0),
                   help="axle model: wheel weight on the right rim, g (default 0)")
    p.add_argument("--right-imbalance-angle-deg", default=None,
                   type=number_type("--right-imbalance-angle-deg"),
                   help="axle model: angle of the right wheel weight, deg (default 0)")
    for side in ("left", "right"):
        p.add_argument(f"--pressure-kpa-{side}", default=None,
                       type=number_type(f"--pressure-kpa-{side}", positive=True,
                                        maximum=1500.0),
                       help=f"cold inflation pressure of the {side} front tire, kPa (default "
                            "the vehicle file's, 241.3 = 35 psi, where the published tire "
                            "data hold); unequal pressures roll the wheels at different "
                            "rates (docs/analysis.md, 'The drifting axle')")
    p.add_argument("--condition", choices=["road", "shop"], default="road",
                   help="road (tire on the road) or shop (on jack stands); default road")
    p.add_argument("--friction", choices=["iwan", "thesis", "linear"], default=None,
                   help="steering friction model (default: the vehicle file's, iwan)")
    p.add_argument("--duration-s", default=None,
                   type=number_type("--duration-s", positive=True, maximum=600.0),
                   help="time domain: simulated time per run, s (default 4)")
    p.add_argument("--accuracy", default=None,
                   type=number_type("--accuracy", positive=True, maximum=0.1),
                   help="time domain: integrator accuracy (radau3, error-controlled; "
                        "default 1e-5)")
    p.add_argument("--leaf", choices=list(LEAF_FORMS), default=None,
                   help="time domain: the leaf systems' form: compiled (their equations "
                        "evaluated in C++ by Drake, default) or python (the readable "
                        "reference systems; same results, about 4x slower)")


def add_vehicle_run_options(p, *, speed=True, imbalance=True):
    """The options shared by simulate and sweep (model, condition, friction, ...)."""
    if speed:
        p.add_argument("--speed-mph", default="75",
                       type=number_type("--speed-mph", positive=True, maximum=200.0),
                       help="vehicle speed, mph (default 75)")
    if imbalance:
        p.add_argument("--imbalance-g", default=None,
                       type=number_type("--imbalance-g", minimum=0.0, maximum=5000.0),
                       help="wheel weight on the left rim (at R_H), g (default 28; not with "
                            "--hsu)")
    p.add_argument("--model", choices=["corner", "axle"], default="axle",
                   help="corner: one corner, the rack's far end held by the far side's "
                        "equivalent stiffness; axle: both corners on one rack (as tested); "
                        "default axle")
    add_run_condition_options(p)
    add_vehicle(p)
    add_json(p)
    add_out(p)


def check_right_wheel(args, model):
    """The right wheel's options are errors with a model that has no right wheel."""
    if model not in ("axle",):
        for option, value in (("--right-imbalance-g", args.right_imbalance_g),
                              ("--right-imbalance-angle-deg", args.right_imbalance_angle_deg)):
            if value is not None:
                raise InputError(f"{option}: only with --model axle (the {model} model has "
                                 "no right wheel)")


PRESSURE_OPTIONS = (("--pressure-kpa-left", "pressure_kpa_left", "left"),
                    ("--pressure-kpa-right", "pressure_kpa_right", "right"))


def with_pressures(args, vehicle, model):
    """The vehicle with the tire pressures of ``--pressure-kpa-left/right`` (kPa at the
    edge, Pa in ``tire.inflation_pressure``), checked by the vehicle file's rules; the right
    one is an error with a model that has no right wheel."""
    from nibble_drake.vehicle import validation_errors

    pressures = {}
    for option, dest, side in PRESSURE_OPTIONS:
        text = getattr(args, dest, None)
        if text is None:
            continue
        if side == "right" and model not in ("axle",):
            raise InputError(f"{option}: only with --model axle (the {model} model has no "
                             "right wheel)")
        pressures[side] = units.kpa_to_pa(parse_number(text, option, positive=True,
                                                       maximum=1500.0))
    if not pressures:
        return vehicle
    tire = vehicle.tire
    lo, hi = PRESSURE_RANGE
    p0 = units.pa_to_kpa(tire.reference_pressure)
    for option, _, side in PRESSURE_OPTIONS:
        if side in pressures and not lo * p0 <= units.pa_to_kpa(pressures[side]) <= hi * p0:
            raise InputError(f"{option}: expected {lo * p0:.0f}-{hi * p0:.0f} kPa ({lo:g}-{hi:g}"
                             f" x the reference {p0:.1f} kPa), got "
                             f"{units.pa_to_kpa(pressures[side]):g}")
    candidate = dc.replace(vehicle, tire=dc.replace(tire, inflation_pressure=dc.replace(
        tire.inflation_pressure, **pressures)))
    errors = validation_errors(candidate)
    if errors:
        option = next((o for o, _, side in PRESSURE_OPTIONS if side in pressures), "")
        raise InputError(f"{option}: {errors[0]}")
    return candidate


def pressure_summary(vehicle, sides):
    """JSON keys of the run's tire pressures (kPa) and what they change per side."""
    from nibble_drake.systems.tire import pressure as tire_pressure

    out = {}
    for side in sides:
        p = getattr(vehicle.tire.inflation_pressure, side)
        f = tire_pressure.factors(vehicle.tire, p, vehicle.suspension.corner_load)
        out[f"pressure_kpa_{side}"] = units.pa_to_kpa(p)
        out[f"rolling_radius_{side}_m"] = tire_pressure.rolling_radius(vehicle, side)
        out[f"pressure_factors_{side}"] = {k: f[k] for k in (
            "radial", "tangential", "cornering", "relaxation", "aligning")}
    return out


def right_wheel(args):
    """(grams, deg) of the right wheel weight; 0 when not given."""
    return (parse_number(args.right_imbalance_g or "0", "--right-imbalance-g", minimum=0.0,
                         maximum=5000.0),
            parse_number(args.right_imbalance_angle_deg or "0", "--right-imbalance-angle-deg"))


def nonuniformity_from_args(args, imbalance_g):
    """Per-side Nonuniformity from the options (wheel weights at the rim radius)."""
    right_g, right_deg = right_wheel(args)
    return {
        "left": Nonuniformity(rim_mass=units.g_to_kg(imbalance_g), rim_angle=units.deg_to_rad(
            parse_number(args.imbalance_angle_deg, "--imbalance-angle-deg"))),
        "right": Nonuniformity(rim_mass=units.g_to_kg(right_g),
                               rim_angle=units.deg_to_rad(right_deg)),
    }


TIME_DOMAIN_OPTIONS = (("--duration-s", "duration_s"), ("--accuracy", "accuracy"),
                       ("--leaf", "leaf"))
"""The options only a time-domain run reads (None when not given)."""


def leaf_of(args):
    """``--leaf`` (default compiled)."""
    return args.leaf or "compiled"


def check_time_domain_options(args, reason):
    """The time-domain options are errors when the run has none (``reason`` says why)."""
    for option, dest in TIME_DOMAIN_OPTIONS:
        if getattr(args, dest) is not None:
            raise InputError(f"{option}: {reason}")


def run_options(args):
    """Duration and accuracy options, checked."""
    duration = parse_number(args.duration_s or "4", "--duration-s", positive=True,
                            maximum=600.0)
    accuracy = parse_number(args.accuracy or "1e-5", "--accuracy", positive=True, maximum=0.1)
    return duration, accuracy


TRANSIENT_S = 0.5
"""Start-up transient of a run, s: an order fit that starts earlier carries a caveat (the
steering mode, ~14 Hz at a damping ratio of a few per cent, decays over a few tenths of a
second)."""


def analysis_window(vehicle, speed_mph, duration, model="axle", condition="road"):
    """Start of the order-fit window of a run (as ``simulate_vehicle`` chooses it), checked
    before any work: at least two wheel revolutions must follow it. A drifting axle (tires at
    different pressures) keeps all but the first ``DRIFT_SETTLE_S`` (its beat is the
    result)."""
    from nibble_drake.analysis.time_domain.vehicle_run import DRIFT_SETTLE_S
    from nibble_drake.systems.tire import pressure as tire_pressure

    speed = units.mph_to_mps(speed_mph)
    wheel_hz = tire_pressure.wheel_hz(vehicle, "left", speed, condition)
    settle_s = 0.5 * duration
    if model == "axle" and tire_pressure.pressures_differ(vehicle, condition):
        settle_s = min(settle_s, DRIFT_SETTLE_S)
    settle_s = min(settle_s, max(0.0, duration - 10.0 / wheel_hz))
    if duration - settle_s < 2.0 / wheel_hz:
        raise InputError(f"--duration-s: {duration:g} s leaves less than two wheel "
                         f"revolutions ({2.0 / wheel_hz:.3g} s at {speed_mph:g} mph) after "
                         f"the {settle_s:g} s settling time")
    return settle_s


CHANNEL_UNITS = (("angular_acceleration", "rad_per_s2"), ("angular_rate", "rad_per_s"),
                 ("yaw_rate", "rad_per_s"), ("acceleration", "m_per_s2"), ("force", "N"),
                 ("angle", "rad"))
"""The SI unit of a logged channel by its name (first match), for the CSV column names."""


def channel_unit(name):
    """The unit suffix of a logged channel's CSV column (SI), e.g. ``N``, ``rad_per_s2``."""
    for word, unit in CHANNEL_UNITS:
        if word in name:
            return unit
    raise KeyError(f"no unit for channel {name!r}")  # a new channel needs its unit here


def _write_outputs(run, directory, excitation=""):
    """Write the time histories (CSV, SI), their plot and the SW acceleration's PSD
    (deg/s^2; ``excitation`` names the run's wheel weights in the title)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from nibble_drake.analysis.signals import psd

    files = []
    scalars = run.scalar_channels()
    files.append(write_csv(directory / "time_histories.csv",
                           {"time_s": run.time,
                            **{f"{n}_{channel_unit(n)}": scalars[n] for n in scalars}}))
    t = run.time
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    axes[0].plot(t, units.rad_to_deg(scalars["sw_angular_acceleration"]), lw=0.8,
                 label="model")
    threshold_line(axes[0], both_signs=True)
    axes[0].set_ylabel("SW angular accel. (deg/s^2)")
    axes[0].legend(loc="upper right", fontsize=8)
    for s in run.model.sides:
        axes[1].plot(t, scalars[f"tie_rod_force_{s}"], lw=0.8, label=s)
        axes[2].plot(t, scalars[f"hub_force_x_{s}"] - scalars[f"hub_force_x_{s}"].mean(),
                     lw=0.8, label=f"Fx {s}")
    axes[1].set_ylabel("tie-rod force (N)")
    axes[1].legend(loc="upper right", fontsize=8)
    axes[2].set_ylabel("hub Fx - mean (N)")
    axes[2].set_xlabel("time (s)")
    for a in axes:
        a.axvline(run.settle_s, color="k", lw=0.5, alpha=0.5)
        a.grid(alpha=0.3)
    fig.suptitle(f"{run.summary['model']} at {run.summary['speed_mph']:.1f} mph"
                 f"{', ' + excitation if excitation else ''} ({run.summary['friction']} "
                 "friction); the order fit starts "
                 f"at the grey line", fontsize=10)
    files.append(save_figure(fig, directory / "time_histories.png", dpi=110))
    fig, ax = plt.subplots(figsize=(7, 4.5))
    f, pxx = psd(t, units.rad_to_deg(scalars["sw_angular_acceleration"]), settle_s=run.settle_s,
                 resolution_hz=max(0.25, 1.0 / (t[-1] - run.settle_s)))
    ax.semilogy(f, pxx, label="model: SW angular acceleration")
    ax.axvline(run.wheel_hz, color="k", ls=":", label="wheel order 1")
    ax.set_xlim(0, 50)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("PSD ((deg/s^2)^2/Hz)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    files.append(save_figure(fig, directory / "psd.png", dpi=110))
    return files


def _simulate(args):
    import sys

    from nibble_drake.analysis.time_domain.vehicle_run import simulate_vehicle

    check_right_wheel(args, args.model)
    speed_mph = parse_number(args.speed_mph, "--speed-mph", positive=True, maximum=200.0)
    if args.hsu is not None and args.imbalance_g is not None:
        raise InputError("--imbalance-g: not with --hsu (the HSU results are the left tire's "
                         "whole force variation)")
    imbalance_g = 0.0 if args.hsu is not None else parse_number(
        args.imbalance_g or "28", "--imbalance-g", minimum=0.0, maximum=5000.0)
    duration, accuracy = run_options(args)
    hsu = None if args.hsu is None else load_hsu(args.hsu)
    vehicle = with_pressures(args, vehicle_from_args(args), args.model)
    settle_s = analysis_window(vehicle, speed_mph, duration, args.model, args.condition)
    directory = out_dir(args)
    nu = nonuniformity_from_args(args, imbalance_g)
    base = vehicle.operating
    nu = {s: dc.replace(getattr(base, s), rim_mass=n.rim_mass, rim_angle=n.rim_angle)
          for s, n in nu.items()}

    progress = SimulatedTimeProgress(duration, "simulate")
    run = simulate_vehicle(vehicle, model=args.model, speed=units.mph_to_mps(speed_mph),
                           condition=args.condition, friction=args.friction,
                           nonuniformity=nu, duration=duration, accuracy=accuracy,
                           settle_s=settle_s, progress=progress, leaf=leaf_of(args),
                           force_variation=None if hsu is None else {"left": hsu})
    s = run.summary
    s["hsu"] = args.hsu
    s["caveats"] = []
    s.update(pressure_summary(vehicle, run.model.sides))
    if "beat_hz_expected" in s:
        s["caveats"] += _drift_caveats(s)
        if hsu is None:
            try:
                s["drifting_axle"] = _fast_path(vehicle, run, nu)
            except SimulationError as e:  # the run stands; say why its fast path is missing
                s["drifting_axle"] = None
                s["caveats"].append(f"the drifting axle's fast path failed: {e}")
    if settle_s < TRANSIENT_S:
        s["caveats"].append(
            f"the order fit starts at {settle_s:g} s, within the first {TRANSIENT_S:g} s of "
            "the run: it includes the start-up transient; lengthen --duration-s")
    right_g, _ = right_wheel(args)
    excitation = f"{imbalance_g:g} g" if hsu is None else f"left tire from HSU {args.hsu}"
    if directory is not None:
        s["files"] = _write_outputs(run, directory, excitation + (
            f" left, {right_g:g} g right" if right_g and hsu is None else ""))
    verdict = "ABOVE" if s["above_threshold"] else "below"
    if s.get("beat"):
        b = s["beat"]
        human_beat = (f"\n  wheels at {s['wheel_hz_left']:.4f} / {s['wheel_hz_right']:.4f} Hz: "
                      f"the SW acceleration beats at {b['frequency_hz']:.4f} Hz (expected "
                      f"{s['beat_hz_expected']:.4f} Hz), envelope {b['envelope_min_dps2']:.0f}"
                      f"-{b['envelope_max_dps2']:.0f} deg/s^2 over {b['periods']:.2f} beats")
        if s.get("drifting_axle"):
            d = s["drifting_axle"]
            human_beat += (f"; fast path {d['envelope_min_dps2']:.0f}-"
                           f"{d['envelope_max_dps2']:.0f} deg/s^2")
    else:
        human_beat = ""
    human = (f"{s['model']} at {s['speed_mph']:.1f} mph (wheel {s['wheel_hz']:.2f} Hz), "
             f"{excitation}, {s['condition']}, {s['friction']} friction:\n"
             f"  order-1 steering-wheel acceleration {s['sw_accel_order1_dps2']:.0f} deg/s^2 "
             f"({verdict} the {s['threshold_dps2']:.0f} deg/s^2 'barely acceptable' line)\n"
             f"  tie-rod force order 1 {s['tie_rod_force_order1_N']:.1f} N; hub T1H "
             f"{s['t1h_N']:.1f} N, R1H {s['r1h_N']:.1f} N; dominant "
             f"{s['dominant_frequency_hz']:.2f} Hz; wall {s['wall_time_s']:.1f} s"
             + human_beat)
    human += "".join(f"\n  caveat: {c}" for c in s["caveats"])
    for c in s["caveats"]:
        sys.stderr.write(f"simulate: caveat: {c}\n")
    if not math.isfinite(s["sw_accel_order1_dps2"]):
        raise WorkFailed("the order-1 steering-wheel acceleration is not finite", s, human)
    return s, human


def _drift_caveats(s):
    """What a reader of a drifting axle's summary must know."""
    out = ["the wheels roll at different rates (tire pressures): the order-1 amplitudes are "
           "fitted at the left wheel's rate and average over the beat; the beat's envelope "
           "is under 'beat'"]
    periods = (s["duration_s"] - s["settle_s"]) * s["beat_hz_expected"]
    if periods < 1.0:
        out.append(f"the analysed window covers {periods:.2f} beat periods (period "
                   f"{s['beat_period_s_expected']:.1f} s): the envelope's extremes may not "
                   "be reached; lengthen --duration-s")
    return out


def _fast_path(vehicle, run, nu):
    """The drifting axle's fast path (harmonic balance, the run's friction and condition)
    beside the time domain: its envelope's max/min against the relative phase."""
    from nibble_drake.analysis.linear.vehicle import linearize_vehicle
    from nibble_drake.analysis.linear.vehicle.drifting import drifting_axle_envelope

    vlm = linearize_vehicle(vehicle, model="axle", speed=run.speed,
                            condition=run.model.condition, friction_model=run.model.friction_model)
    d = drifting_axle_envelope(vehicle, speed=run.speed, left_g=units.kg_to_g(nu["left"].rim_mass),
                               right_g=units.kg_to_g(nu["right"].rim_mass),
                               left_angle_rad=nu["left"].rim_angle,
                               right_angle_rad=nu["right"].rim_angle, vlm=vlm)
    return d.to_dict()


def register(sub):
    """Add ``simulate``."""
    p = sub.add_parser(
        "simulate", help="time-domain run of the corner or front axle at one speed",
        description="Simulate the integrated vehicle model (tire, suspension plant, "
                    "steering, friction in one Diagram, one error-controlled integrator) at "
                    "constant speed with wheel weights on the rims, and report the order-1 "
                    "steering-wheel acceleration against the 400 deg/s^2 threshold. --out "
                    "writes time histories (CSV), time plots and the PSD.")
    add_vehicle_run_options(p)
    p.add_argument("--hsu", metavar="FILE", default=None, type=path_type("--hsu"),
                   help="drive the left wheel with a tire's HSU results (the JSON of tire-hsu "
                        "or the HSU mapping, docs/cli.md) instead of a wheel weight")
    p.set_defaults(handler=_simulate)
