"""``nibble-drake runs check|orders|convert``: validate measured runs, their wheel orders.

``check`` loads each run (docs/measured-data.md) and reports what it holds, with the
model-free data-quality warnings of each (clipping, dropouts, spikes, time stamps, wheel
angles, order content: :mod:`~nibble_drake.analysis.gap.io.quality`; still exit 0);
``orders`` extracts the first and second wheel order (amplitude and phase) of
every channel on the settled part, by angle-domain tracking when a wheel-angle
channel is present, otherwise at the wheel frequency implied by ``speed_mph``
and the vehicle's rolling radius; a modal run is fitted at the shaker frequency.
``convert`` writes runs (logger files through ``--map``) as ``nibble-run/1``. Each reads
a logger's MDF / TDMS file through the channel map ``--map MAP`` (docs/measured-data.md
section 10; :mod:`~nibble_drake.analysis.gap.io.mapping`).
"""

import math

from nibble_drake.analysis.gap.io.quality import data_quality, format_warning
from nibble_drake.analysis.gap.io.runs import CHANNELS, SI_UNITS, load_runs
from nibble_drake.analysis.signals import harmonic_fit, order_amplitudes
from nibble_drake.commands.common import (
    add_json,
    add_vehicle,
    number_type,
    parse_number,
    path_type,
    vehicle_from_args,
)
from nibble_drake.errors import InputError
from nibble_drake.progress import Progress
from nibble_drake.units import wheel_frequency_hz


def add_map(parser):
    """Add ``--map MAP``: the channel map of a campaign's logger files."""
    parser.add_argument("--map", metavar="MAP", default=None, type=path_type("--map"),
                        help="channel map (YAML, format nibble-map/1): logger channel "
                             "names -> toolkit channels, units, signs, for .mf4/.mdf/.dat/"
                             ".tdms runs (docs/measured-data.md section 10)")


def map_from_args(args):
    """The channel map named by ``--map`` (checked), or None."""
    from nibble_drake.analysis.gap.io.mapping import load_map

    path = getattr(args, "map", None)
    return None if path is None else load_map(path, option="--map")


def _summary(run, quality):
    logger = run.logger
    return {"name": run.name, "path": str(run.source), "test": run.test,
            "speed_mph": run.speed_mph, "sample_rate_hz": run.sample_rate_hz,
            "samples": int(run.time.size), "duration_s": run.duration_s,
            "channels": dict(run.units), "warnings": list(run.warnings), "quality": quality,
            "logger": logger,
            "unmapped_channels": [] if logger is None else list(logger["unmapped"])}


def _logger_lines(run):
    """Plain-text lines for a run read from a logger file: resampling, unmapped channels."""
    info = run.logger
    if info is None:
        return ""
    lines = ""
    if info["resampled"]:
        rates = info["rates_hz"]
        lines += (f"\n  resampled onto the time base of {info['time_base']} "
                  f"({max(rates.values()):.6g} Hz): "
                  + ", ".join(f"{c} ({rates[c]:.6g} Hz)" for c in info["resampled"]))
    unmapped = info["unmapped"]
    lines += f"\n  unmapped logger channels ({len(unmapped)}): " + \
        (", ".join(unmapped) if unmapped else "none")
    return lines


def _check(args):
    runs = load_runs(args.paths, map_from_args(args))
    quality = [data_quality(r) for r in runs]  # model-free: warnings, never an error
    result = {"ok": True, "count": len(runs),
              "runs": [_summary(r, q) for r, q in zip(runs, quality, strict=True)],
              "warnings": [w for q in quality for w in q]}
    lines = [f"{r.source}: ok ({r.test}, {len(r.channels)} channels, "
             f"{r.duration_s:.3g} s at {r.sample_rate_hz:g} Hz)"
             + _logger_lines(r)
             + "".join(f"\n  warning: {w}" for w in r.warnings)
             + "".join(f"\n  warning: {format_warning(w)}" for w in q)
             for r, q in zip(runs, quality, strict=True)]
    return result, "\n".join(lines)


def _orders_of_run(run, settle_s, rolling_radius):
    out = {"name": run.name, "path": str(run.source), "test": run.test, "channels": {}}
    angle_name = next((n for n in ("wheel_angle_left", "wheel_angle_right")
                       if n in run.channels), None)
    signals = {n: v for n, v in run.channels.items() if not n.startswith("wheel_angle")}
    if not signals:
        raise InputError("no channel to analyse besides the wheel angle")
    if run.test == "modal":
        f = run.shaker.frequency_hz
        out.update(method="shaker", frequency_hz=f)
        for name, values in signals.items():
            fit = harmonic_fit(run.time, values, f, settle_s=settle_s)
            out["channels"][name] = {"unit": SI_UNITS[CHANNELS[name]],
                                     "amplitude": fit.amplitude,
                                     "phase_deg": math.degrees(fit.phase_rad)}
        return out
    if angle_name is not None:
        kwargs = {"wheel_angle": run.channels[angle_name]}
        out["wheel_angle_channel"] = angle_name
    else:
        kwargs = {"wheel_hz": wheel_frequency_hz(run.speed_mps, rolling_radius)}
    for name, values in signals.items():
        fit = order_amplitudes(run.time, values, orders=(1, 2), settle_s=settle_s, **kwargs)
        out.update(method=fit.method, wheel_hz=fit.wheel_hz, revolutions=fit.revolutions)
        entry = {"unit": SI_UNITS[CHANNELS[name]]}
        for k in (1, 2):
            entry[f"order{k}_amplitude"] = fit[k].amplitude
            entry[f"order{k}_phase_deg"] = math.degrees(fit[k].phase_rad)
        out["channels"][name] = entry
    return out


def _orders(args):
    settle_s = parse_number(args.settle_s, "--settle-s", minimum=0.0)
    vehicle = vehicle_from_args(args)
    runs = load_runs(args.paths, map_from_args(args))
    results = []
    with Progress(len(runs), "runs orders") as progress:
        for run in runs:
            try:
                results.append(_orders_of_run(run, settle_s, vehicle.tire.rolling_radius))
            except InputError as e:
                raise InputError(f"{run.source}: {e}") from None
            progress.update()
    lines = []
    for r in results:
        head = f"{r['path']}: {r['method']}"
        head += f", wheel {r['wheel_hz']:.3f} Hz" if "wheel_hz" in r else \
            f", shaker {r['frequency_hz']:g} Hz"
        lines.append(head)
        for name, c in r["channels"].items():
            if "order1_amplitude" in c:
                lines.append(f"  {name}: order 1 {c['order1_amplitude']:.4g} {c['unit']} at "
                             f"{c['order1_phase_deg']:.1f} deg, order 2 "
                             f"{c['order2_amplitude']:.4g} {c['unit']}")
            else:
                lines.append(f"  {name}: {c['amplitude']:.4g} {c['unit']} at "
                             f"{c['phase_deg']:.1f} deg")
    return {"count": len(results), "settle_s": settle_s, "runs": results}, "\n".join(lines)


def _convert(args):
    from nibble_drake.analysis.gap.io.convert import convert_runs

    channel_map = map_from_args(args)
    written = convert_runs(args.paths, args.out, channel_map, option="--out")
    lines = [f"{w['source']} -> {w['json']}"
             + (f" ({len(w['unmapped_channels'])} logger channels unmapped)"
                if w["unmapped_channels"] else "") for w in written]
    lines.append(f"wrote {len(written)} runs (nibble-run/1) to {args.out}")
    return {"out": str(args.out), "count": len(written), "runs": written}, "\n".join(lines)


def register(sub):
    """Add the ``runs`` command family."""
    p = sub.add_parser("runs", help="check measured runs and extract their wheel orders",
                       description="Measured runs in the nibble-run/1 format "
                                   "(docs/measured-data.md): NAME.json beside NAME.csv "
                                   "or NAME.mat, or beside a logger's NAME.mf4/.mdf/.dat/"
                                   ".tdms read through a channel map (--map).")
    rsub = p.add_subparsers(dest="runs_command", metavar="ACTION", parser_class=type(p))
    rsub.required = True
    check = rsub.add_parser("check", help="validate measured runs",
                            description="Load and validate runs (files or directories); "
                                        "exit 0 when all are valid (data-quality warnings "
                                        "included: clipping, dropout, spike, time, "
                                        "wheel_angle, no_order_content), 2 with one line "
                                        "naming the file and the problem otherwise.")
    check.add_argument("paths", metavar="PATH", nargs="+", type=path_type("PATH"),
                       help="NAME.json, its data file or a directory of runs")
    add_map(check)
    add_json(check)
    check.set_defaults(handler=_check)
    orders = rsub.add_parser("orders", help="first/second wheel order of every channel",
                             description="Amplitude (SI) and cosine phase (deg, relative to "
                                         "wheel angle 0) of wheel orders 1 and 2 of every "
                                         "channel; modal runs at the shaker frequency.")
    orders.add_argument("paths", metavar="PATH", nargs="+", type=path_type("PATH"),
                        help="NAME.json, its data file or a directory of runs")
    orders.add_argument("--settle-s", default="0", metavar="S",
                        type=number_type("--settle-s", minimum=0.0),
                        help="seconds at the start of each run to skip (default 0)")
    add_vehicle(orders)
    add_map(orders)
    add_json(orders)
    orders.set_defaults(handler=_orders)
    convert = rsub.add_parser("convert", help="write runs (logger files) as nibble-run/1",
                              description="Read runs (logger MDF/TDMS files through --map, "
                                          "or any run) and write each as NAME.json + "
                                          "NAME.csv into --out DIR (new or empty), all or "
                                          "none: the converted campaign is read without "
                                          "the mdf extra.")
    convert.add_argument("paths", metavar="SRC", nargs="+", type=path_type("SRC"),
                         help="NAME.json, its data file or a directory of runs")
    add_map(convert)
    convert.add_argument("--out", metavar="DIR", required=True, type=path_type("--out"),
                         help="directory to write the runs to (created; must be empty)")
    add_json(convert)
    convert.set_defaults(handler=_convert)
