"""``nibble-drake modes | frf | campbell``: linear analysis of the corner / front axle.

All three linearise the integrated vehicle Diagram at straight running (uniform tires,
curb, AutoDiffXd through every system; :mod:`nibble_drake.analysis.linear.vehicle`).
"""

import csv

import numpy as np

from nibble_drake import units
from nibble_drake.analysis.linear import vehicle as vl
from nibble_drake.commands.common import (
    add_json,
    add_out,
    add_vehicle,
    grid_type,
    integer_type,
    number_type,
    out_dir,
    parse_grid,
    parse_number,
    vehicle_from_args,
    write_csv,
)
from nibble_drake.errors import InputError
from nibble_drake.params import Nonuniformity
from nibble_drake.progress import Progress


def _common(p, *, speed=True):
    if speed:
        p.add_argument("--speed-mph", default="75",
                       type=number_type("--speed-mph", minimum=0.0, maximum=200.0),
                       help="vehicle speed, mph (default 75)")
    p.add_argument("--model", choices=["corner", "axle"], default="corner",
                   help="corner (one corner, far rack end by its equivalent) or axle "
                        "(both corners on one rack); default corner")
    p.add_argument("--condition", choices=["road", "shop"], default="road",
                   help="road or shop (on jack stands); default road")
    p.add_argument("--friction", choices=list(vl.FRICTION_MODELS), default=None,
                   help="the nonlinear friction whose describing functions are used "
                        "(iwan; thesis: the eq. 5.7 spring at the tie-rod force "
                        "amplitude; linear: stuck); default: the vehicle file's")
    p.add_argument("--friction-state", choices=["stuck", "operating"], default=None,
                   help="stuck: small-amplitude friction; operating: friction at the "
                        "self-consistent amplitude of the wheel weight given by "
                        "--imbalance-g (harmonic balance)")
    p.add_argument("--imbalance-g", default=None,
                   type=number_type("--imbalance-g", minimum=0.0, maximum=5000.0),
                   help="operating friction state: wheel weight on the left rim, g "
                        "(default 28)")
    add_vehicle(p)
    add_json(p)
    add_out(p)


def _check_state(args, state):
    """``--imbalance-g`` sets the operating friction's amplitude: an error when stuck."""
    if state == "stuck" and args.imbalance_g is not None:
        raise InputError("--imbalance-g: only with --friction-state operating (the stuck "
                         "friction does not depend on the wheel weight)")
    return state


def _vehicle(args):
    vehicle = vehicle_from_args(args)
    g = parse_number(args.imbalance_g or "28", "--imbalance-g", minimum=0.0, maximum=5000.0)
    op = vehicle.operating
    import dataclasses as dc

    left = dc.replace(op.left, rim_mass=units.g_to_kg(g))
    right = op.right if args.model == "axle" else Nonuniformity()
    return dc.replace(vehicle, operating=dc.replace(op, left=left, right=right))


def _linear_model(vehicle, args, speed, state):
    if state == "operating":
        vlm, info = vl.operating_friction_model(vehicle, model=args.model, speed=speed,
                                                condition=args.condition,
                                                friction_model=args.friction)
        return vlm, info
    return vl.linearize_vehicle(vehicle, model=args.model, speed=speed,
                                condition=args.condition, friction_model=args.friction), None


def _speed(args):
    return units.mph_to_mps(parse_number(args.speed_mph, "--speed-mph", minimum=0.0,
                                         maximum=200.0))


# ----------------------------------------------------------------------- modes
def _run_modes(args):
    if args.animate_mode is not None and args.out is None:
        raise InputError("--animate-mode: only with --out DIR (where mode_<N>.html is written)")
    vehicle = _vehicle(args)
    speed = _speed(args)
    state = args.friction_state or "operating"
    if args.friction_state == "operating" and parse_number(args.speed_mph, "--speed-mph") == 0:
        raise InputError("--friction-state: operating needs --speed-mph > 0 (at rest the "
                         "wheel weight excites nothing: the friction is stuck)")
    if state == "operating" and speed <= 0:
        state = "stuck"
    _check_state(args, state)
    vlm, info = _linear_model(vehicle, args, speed, state)
    res = vlm.modes(penalty_hz=args.penalty_hz)
    stuck = vlm.with_amplitudes({n: 0.0 for n in vlm.contacts}).modes(
        penalty_hz=args.penalty_hz)
    # listed by frequency; each mode keeps its index (--animate-mode N names the index)
    by_frequency = sorted(res.modes, key=lambda m: (m.frequency_hz, m.index))
    out_modes = []
    for m in by_frequency:
        d = m.to_dict()
        d["energy_fractions"] = {k: float(v) for k, v in d["energy_fractions"].items()}
        d["closure_strain_fraction"] = float(m.closure_strain_fraction)
        out_modes.append(d)
    payload = {
        "modes": out_modes, "speed_mph": units.mps_to_mph(speed), "model": args.model,
        "friction": vlm.friction_model, "friction_state": state,
        "friction_amplitudes": dict(vlm.amplitudes),
        "friction_amplitude_units": {n: c.amplitude_unit for n, c in vlm.contacts.items()},
        "wheel_hz": vlm.wheel_hz,
    }
    for key, result in (("steering_mode", res), ("stuck_steering_mode", stuck)):
        try:
            m = vl.steering_mode(result)
            payload[key] = {"frequency_hz": m.frequency_hz, "damping_ratio": m.damping_ratio,
                            "label": m.label}
        except Exception:  # noqa: BLE001 - reported as absent
            payload[key] = None
    payload["stuck_modes"] = [{"index": m.index, "frequency_hz": m.frequency_hz,
                               "damping_ratio": m.damping_ratio, "label": m.label}
                              for m in sorted(stuck.physical(),
                                              key=lambda m: (m.frequency_hz, m.index))]
    if info is not None:
        payload["harmonic_balance"] = {k: v for k, v in info.items() if k != "amplitudes"}
    d = out_dir(args)
    if d is not None:
        path = d / "modes.csv"
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["index", "frequency_hz", "damping_ratio", "label", "is_penalty"]
                       + [f"energy_{g}" for g in vl.GROUPS])
            for m in by_frequency:
                w.writerow([m.index, m.frequency_hz, m.damping_ratio, m.label, m.is_penalty]
                           + [m.energy_fractions[g] for g in vl.GROUPS])
        payload["files"] = [str(path)]
        if args.animate_mode is not None:
            from nibble_drake.analysis.linear.vehicle.animation import animate_vehicle_mode

            k = int(args.animate_mode)
            indexed = {m.index: m for m in res.modes}
            if k not in indexed:
                raise InputError(f"--animate-mode: expected a mode index "
                                 f"{min(indexed)}..{max(indexed)}, got {k}")
            html = animate_vehicle_mode(vlm, indexed[k], d / f"mode_{k}.html")
            payload["files"].append(str(html))
    lines = [f"{args.model} at {payload['speed_mph']:.1f} mph, friction {state} "
             f"({vlm.friction_model}), by frequency (index, Hz, damping ratio, label):"]
    for m in by_frequency:
        flag = "  [penalty]" if m.is_penalty else ""
        lines.append(f"  {m.index:2d} {m.frequency_hz:8.2f} Hz  zeta {m.damping_ratio:6.3f}  "
                     f"{m.label}{flag}")
    if payload["stuck_steering_mode"]:
        lines.append(f"stuck steering-wheel torsion: "
                     f"{payload['stuck_steering_mode']['frequency_hz']:.2f} Hz")
    return payload, "\n".join(lines)


# ------------------------------------------------------------------------- frf
def _check_channel(option, name, known, model):
    """``--input``/``--output`` checked before the linearisation (axle: ``NAME_right`` too)."""
    base = name[:-len("_right")] if model == "axle" and name.endswith("_right") else name
    if base not in known:
        extra = " (with _right for the axle's right side)" if model == "axle" else ""
        raise InputError(f"{option}: expected one of {', '.join(known)}{extra}, got {name!r}")


def _run_frf(args):
    _check_channel("--input", args.input, list(vl.INPUTS), args.model)
    _check_channel("--output", args.output, list(vl.OUTPUTS), args.model)
    vehicle = _vehicle(args)
    speed = _speed(args)
    freqs = parse_grid(args.freq_hz, "--freq-hz", positive=True, maximum=1e4)
    state = _check_state(args, args.friction_state or "stuck")
    vlm, _ = _linear_model(vehicle, args, speed, state)
    inputs = [n for n in vlm.base.input_names]
    outputs = [n for n in vlm.base.output_names]
    if args.input not in inputs:
        raise InputError(f"--input: expected one of {', '.join(inputs)}, got {args.input!r}")
    if args.output not in outputs:
        raise InputError(f"--output: expected one of {', '.join(outputs)}, got "
                         f"{args.output!r}")
    fr = vlm.frf(args.input, args.output, freqs)
    payload = {"frequencies_hz": fr.frequencies_hz.tolist(), "magnitude": fr.magnitude.tolist(),
               "phase_deg": fr.phase_deg.tolist(), "units": fr.units, "input": args.input,
               "output": args.output, "speed_mph": units.mps_to_mph(speed),
               "model": args.model, "friction_state": state,
               "friction_amplitudes": dict(vlm.amplitudes),
               "friction_amplitude_units": {n: c.amplitude_unit
                                            for n, c in vlm.contacts.items()}}
    k = int(np.argmax(fr.magnitude))
    payload["peak"] = {"frequency_hz": float(freqs[k]), "magnitude": float(fr.magnitude[k])}
    d = out_dir(args)
    if d is not None:
        payload["files"] = _write_frf(d, fr)
    text = (f"FRF {args.output} / {args.input} ({fr.units}), {freqs.size} frequencies; "
            f"peak {fr.magnitude[k]:.4g} at {freqs[k]:.2f} Hz")
    return payload, text


def _write_frf(d, fr):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = d / "frf.csv"
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frequency_hz", "magnitude", "phase_deg"])
        for row in zip(fr.frequencies_hz, fr.magnitude, fr.phase_deg, strict=True):
            w.writerow(row)
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    a1.semilogy(fr.frequencies_hz, fr.magnitude)
    a1.set_ylabel(f"|H| ({fr.units})")
    a2.plot(fr.frequencies_hz, fr.phase_deg)
    a2.set_ylabel("phase (deg)")
    a2.set_xlabel("frequency (Hz)")
    a1.set_title(f"{fr.output_name} / {fr.input_name}")
    fig.tight_layout()
    png = d / "frf.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return [str(path), str(png)]


# -------------------------------------------------------------------- campbell
def _run_campbell(args):

    vehicle = _vehicle(args)
    speeds_mph = parse_grid(args.speeds_mph, "--speeds-mph", minimum=0.0, maximum=200.0)
    if speeds_mph.size < 2:
        raise InputError("--speeds-mph: expected at least two speeds")
    state = _check_state(args, args.friction_state or "stuck")

    tracker = {}

    def progress(k, n):
        p = tracker.setdefault("p", Progress(n, "campbell speeds"))
        p.update(k - p.done)

    res = vl.campbell_vehicle(vehicle, speeds=units.mph_to_mps(speeds_mph), model=args.model,
                              friction=state, condition=args.condition,
                              friction_model=args.friction, progress=progress)
    if "p" in tracker:
        tracker["p"].close()
    tracks = res["tracks"]
    payload = {
        "crossings": res["crossings"], "speeds_mph": speeds_mph.tolist(),
        "wheel_hz": res["wheel_hz"].tolist(), "friction_state": state, "model": args.model,
        "modes": {n: {"frequencies_hz": tr.frequencies_hz.tolist(),
                      "damping_ratios": tr.damping_ratios.tolist(),
                      "labels": list(tr.labels), "mac_to_previous": tr.mac_to_previous.tolist(),
                      "min_mac": tr.min_mac} for n, tr in tracks.items()},
    }
    d = out_dir(args)
    if d is not None:
        from nibble_drake.analysis.linear import Crossing, plot_campbell

        png = d / "campbell.png"
        plot_campbell(png, speeds=speeds_mph,
                      mode_frequencies_vs_speed={n: tr.frequencies_hz
                                                 for n, tr in tracks.items()},
                      wheel_hz_of_speed=res["wheel_hz"],
                      crossings=[Crossing(c["mode"], c["order"], c["speed_mph"],
                                          c["frequency_hz"]) for c in res["crossings"]],
                      speed_label="speed (mph)",
                      title=f"Campbell diagram ({args.model}, friction {state})")
        columns = {"speed_mph": speeds_mph.tolist(), "wheel_hz": res["wheel_hz"].tolist()}
        for n, tr in tracks.items():
            columns[f"{n} frequency_hz"] = tr.frequencies_hz.tolist()
            columns[f"{n} damping_ratio"] = tr.damping_ratios.tolist()
        payload["files"] = [write_csv(d / "campbell.csv", columns), str(png)]
    lines = [f"{len(res['crossings'])} crossings:"]
    for c in res["crossings"]:
        lines.append(f"  order {c['order']:g}  {c['mode']:35s} {c['speed_mph']:6.1f} mph "
                     f"{c['frequency_hz']:6.2f} Hz")
    return payload, "\n".join(lines)


def register(sub):
    p = sub.add_parser("modes", help="modes of the linearised corner/axle at a speed",
                       description="Modes of the vehicle linearised at straight running: "
                                   "frequency, damping ratio, label (dominant subsystem and "
                                   "coordinate), kinetic/strain energy fractions per "
                                   "subsystem, loop-closure penalty modes flagged. The "
                                   "friction is at the 28 g case's amplitude by default "
                                   "(--friction-state operating); the stuck steering "
                                   "frequency is reported too.")
    _common(p)
    p.add_argument("--penalty-hz", default=None,
                   type=number_type("--penalty-hz", value=True, positive=True),
                   help="also flag every mode above this undamped frequency, Hz (default: "
                        "only modes with most strain energy in the loop-closure bushing)")
    p.add_argument("--animate-mode", default=None, metavar="N",
                   type=integer_type("--animate-mode", minimum=0),
                   help="with --out: write mode_<N>.html, a standalone Meshcat animation "
                        "of mode N")
    p.set_defaults(handler=_run_modes)

    p = sub.add_parser("frf", help="frequency response between named inputs and outputs",
                       description="Frequency response of the linearised vehicle: inputs "
                                   + ", ".join(vl.INPUTS) + "; outputs "
                                   + ", ".join(vl.OUTPUTS)
                                   + " (right-side channels of the axle end in _right). "
                                     "Friction stuck by default.")
    p.add_argument("--input", required=True, help="input name, e.g. tie_rod_force")
    p.add_argument("--output", required=True, help="output name, e.g. sw_accel")
    p.add_argument("--freq-hz", default="1:30:0.05",
                   type=grid_type("--freq-hz", positive=True, maximum=1e4),
                   help="frequencies, Hz: start:stop:step or a list (default 1:30:0.05)")
    _common(p)
    p.set_defaults(handler=_run_frf)

    p = sub.add_parser("campbell", help="mode frequencies against speed, order crossings",
                       description="Campbell diagram: mode frequencies (tracked by MAC) "
                                   "against speed with the first- and second-order "
                                   "wheel lines; crossing speeds listed. --out writes "
                                   "campbell.png.")
    p.add_argument("--speeds-mph", default="0:100:2",
                   type=grid_type("--speeds-mph", minimum=0.0, maximum=200.0),
                   help="speeds, mph: start:stop:step or a list (default 0:100:2)")
    _common(p, speed=False)
    p.set_defaults(handler=_run_campbell)
