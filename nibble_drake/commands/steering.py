"""``steering-rig``, ``backbone`` and ``steering-identify``: the steering modal test.

``steering-rig``: a shaker force sweep on the outer tie-rod end (Appendix D), steady
first-harmonic steering-wheel acceleration per frequency from the time domain.
``backbone``: the resonance per force level against the measured eq. 5.6.
``steering-identify``: rerun the fit of the ``iwan`` friction to eq. 5.6.

"Resonance" is the frequency of the largest steering-wheel angular-acceleration amplitude
(parabolic peak of the sampled curve), what the modal test read off the wheel; the phase
resonance (wheel angle 90 deg behind the force) is reported beside it.
"""

import sys

import numpy as np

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
from nibble_drake.progress import Progress
from nibble_drake.systems.compiled import LEAF_FORMS
from nibble_drake.systems.friction import MODELS
from nibble_drake.units import LBF_TO_N, rad_to_deg

RESONANCE_DEFINITION = ("peak of the steady first-harmonic steering-wheel angular-"
                        "acceleration amplitude at constant shaker force (parabolic on the "
                        "sampled curve); phase_resonance_hz: SW angle lags the force by 90 deg")


def _add_friction(p):
    p.add_argument("--friction", choices=MODELS, default=None,
                   help="friction model (default: the vehicle file's friction.model)")
    p.add_argument("--leaf", choices=list(LEAF_FORMS), default="compiled",
                   help="time domain: the steering and friction systems compiled (their "
                        "equations evaluated in C++, default) or python (the reference)")


def _settings(args):
    from nibble_drake.diagrams.steering_rig import SweepSettings

    return SweepSettings(leaf=args.leaf)


def _add_jobs(p, default=2):
    p.add_argument("--jobs", type=integer_type("--jobs", minimum=1, maximum=64), default=default,
                   metavar="N",
                   help=f"worker processes (default {default}; 1 = in this process)")


def _jobs(args):
    if args.jobs < 1 or args.jobs > 64:
        raise InputError(f"--jobs: expected 1-64, got {args.jobs}")
    return args.jobs


def _model(args, vehicle):
    return args.friction if args.friction is not None else vehicle.friction.model


# ------------------------------------------------------------ steering-rig
def _steering_rig(args):
    from nibble_drake.diagrams.steering_rig import (
        linear_resonance_hz,
        peak_of,
        phase_resonance_hz,
        sweep_parallel,
    )

    force_lbf = parse_number(args.force_lbf, "--force-lbf", positive=True, maximum=500)
    freqs = parse_grid(args.freq_hz, "--freq-hz", positive=True, maximum=200)
    if freqs.size < 3:
        raise InputError(f"--freq-hz: expected at least 3 frequencies, got {freqs.size}")
    if np.any(np.diff(freqs) <= 0):
        raise InputError("--freq-hz: expected increasing frequencies")
    vehicle = vehicle_from_args(args)
    model = _model(args, vehicle)
    jobs = _jobs(args)
    force_n = force_lbf * LBF_TO_N
    print(f"steering-rig: {freqs.size} frequencies, {force_lbf:g} lbf, friction {model}",
          file=sys.stderr)
    with Progress(freqs.size, "steering-rig frequencies") as prog:
        r = sweep_parallel(vehicle, freqs, force_amplitude_n=force_n, friction_model=model,
                           jobs=jobs, settings=_settings(args), progress=prog.update)
    acc = rad_to_deg(r["sw_accel_amplitude"])
    f_peak, a_peak = peak_of(freqs, acc)
    lin = linear_resonance_hz(vehicle, friction_model=model, force_amplitude_n=force_n)
    result = {
        "frequencies_hz": freqs,
        "sw_accel_amplitude_dps2": acc,
        "resonance_hz": f_peak,
        "peak_sw_accel_dps2": a_peak,
        "phase_resonance_hz": phase_resonance_hz(freqs, r["sw_angle_phase"]),
        "resonance_definition": RESONANCE_DEFINITION,
        "resonance_at_grid_end": bool(f_peak in (freqs[0], freqs[-1])),
        "friction": model,
        "force_lbf": force_lbf,
        "linearized_resonance_hz": lin,
        "rack_amplitude_m": r["amplitudes"]["rack_displacement"],
        "housing_amplitude_m": r["amplitudes"]["housing_displacement"],
        "pinion_accel_amplitude_dps2": rad_to_deg(r["amplitudes"]["pinion_angular_acceleration"]),
        "sw_accel_phase_deg": rad_to_deg(r["sw_accel_phase"]),
        "all_settled": bool(np.all(r["settled"])),
        "method": "time domain: warm-started upward sweep, first harmonic by Fourier "
                  "projection over whole periods of the settled tail",
    }
    out = out_dir(args)
    if out is not None:
        _plot_rig(out, freqs, acc, f_peak, a_peak, model, force_lbf)
        result["files"] = [str(out / "steering_rig.png"), str(out / "steering_rig.csv")]
        np.savetxt(out / "steering_rig.csv", np.column_stack([freqs, acc]), delimiter=",",
                   header="frequency_hz,sw_accel_amplitude_dps2", comments="")
    human = (f"steering rig, {force_lbf:g} lbf, friction {model}: resonance "
             f"{f_peak:.2f} Hz, peak SW acceleration {a_peak:.0f} deg/s^2 (linearised, stuck: "
             f"{lin:.2f} Hz)")
    return result, human


def _plot_rig(out, freqs, acc, f_peak, a_peak, model, force_lbf):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(freqs, acc, "-o", ms=3)
    ax.plot([f_peak], [a_peak], "r*", ms=10, label=f"resonance {f_peak:.2f} Hz")
    ax.set_xlabel("shaker frequency (Hz)")
    ax.set_ylabel("SW angular acceleration amplitude (deg/s$^2$)")
    ax.set_title(f"steering rig, {force_lbf:g} lbf, friction {model}")
    ax.grid(True)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "steering_rig.png", dpi=120)
    plt.close(fig)


# --------------------------------------------------------------- backbone
def _backbone(args):
    from nibble_drake.analysis.identification.backbone import METHOD, backbone

    forces_lbf = parse_grid(args.forces_lbf, "--forces-lbf", positive=True, maximum=500)
    vehicle = vehicle_from_args(args)
    model = _model(args, vehicle)
    jobs = _jobs(args)
    print(f"backbone: {forces_lbf.size} force levels, friction {model}", file=sys.stderr)
    with Progress(forces_lbf.size, "backbone force levels") as prog:
        r = backbone(vehicle, forces_lbf * LBF_TO_N, friction_model=model, jobs=jobs,
                     settings=_settings(args), progress=prog.update)
    err = r["resonance_hz"] - r["empirical_hz"]
    measured = (forces_lbf >= 2.0) & (forces_lbf <= 20.0)
    result = {
        "force_lbf": forces_lbf,
        "resonance_hz": r["resonance_hz"],
        "empirical_hz": r["empirical_hz"],
        "max_abs_error_hz": float(np.max(np.abs(err))),
        "error_hz": err,
        "max_abs_error_hz_2_to_20_lbf": (float(np.max(np.abs(err[measured])))
                                         if measured.any() else None),
        "phase_resonance_hz": r["phase_resonance_hz"],
        "peak_sw_accel_dps2": rad_to_deg(r["peak_sw_accel"]),
        "resonance_shift_hz": float(np.max(r["resonance_hz"]) - np.min(r["resonance_hz"])),
        "friction": model,
        "resonance_definition": RESONANCE_DEFINITION,
        "method": METHOD,
        "all_settled": bool(all(r["settled"])),
    }
    if model == "iwan":
        result.update(_iwan_report(vehicle, r))
    out = out_dir(args)
    if out is not None:
        _plot_backbone(out, forces_lbf, r, model)
        data = write_csv(out / "backbone.csv", {
            "force_lbf": forces_lbf.tolist(), "resonance_hz": list(r["resonance_hz"]),
            "empirical_hz": list(r["empirical_hz"]), "error_hz": list(err),
            "phase_resonance_hz": list(r["phase_resonance_hz"]),
            "peak_sw_accel_dps2": list(rad_to_deg(np.asarray(r["peak_sw_accel"])))})
        result["files"] = [data, str(out / "backbone.png")]
    human = "\n".join(
        [f"backbone, friction {model} (resonance = peak SW acceleration)",
         "  F_TR (lbf)  model (Hz)  eq. 5.6 (Hz)  error (Hz)"]
        + [f"  {F:9.1f}  {m:10.2f}  {e:12.2f}  {m - e:+9.2f}"
           for F, m, e in zip(forces_lbf, r["resonance_hz"], r["empirical_hz"], strict=True)]
        + [f"  max |error| {result['max_abs_error_hz']:.2f} Hz"])
    return result, human


def _iwan_report(vehicle, r):
    """Loss factor and energy per cycle of the Iwan element at the amplitude at resonance."""
    from nibble_drake.analysis.identification.identify_steering import loss_factor
    from nibble_drake.systems.friction import iwan_summary

    iw = vehicle.friction.iwan
    summary = iwan_summary(iw)
    acc = r["peak_sw_accel"]
    f = r["resonance_hz"]
    amp = acc / (2 * np.pi * f) ** 2  # SW angle amplitude at the peak (rad)
    eta, energy, k_re = loss_factor(iw, amp)
    return with_deprecated_keys({
        "sw_angle_amplitude_at_resonance_rad": amp,
        "iwan_loss_factor": eta,
        "iwan_energy_per_cycle_J": energy,
        "iwan_secant_stiffness_Nm_per_rad": k_re,
        "iwan_breakaway_Nm": summary["breakaway"],
        "iwan_stuck_stiffness_Nm_per_rad": summary["stuck_stiffness"],
        "rack_housing_breakaway_N": iw.rack_housing_breakaway,
    })


DEPRECATED_KEYS = {"iwan_energy_per_cycle_j": "iwan_energy_per_cycle_J",
                   "iwan_secant_stiffness_nm_per_rad": "iwan_secant_stiffness_Nm_per_rad",
                   "iwan_breakaway_nm": "iwan_breakaway_Nm",
                   "iwan_stuck_stiffness_nm_per_rad": "iwan_stuck_stiffness_Nm_per_rad",
                   "rack_housing_breakaway_n": "rack_housing_breakaway_N"}
"""backbone's JSON keys before the one vocabulary (SI unit symbols: N, Nm, J), kept for one
release beside the new ones; ``deprecated_keys`` in the JSON maps old -> new."""


def with_deprecated_keys(result):
    """``result`` plus each old key of :data:`DEPRECATED_KEYS` whose new key it holds."""
    out = dict(result)
    old = {o: n for o, n in DEPRECATED_KEYS.items() if n in result}
    out.update({o: result[n] for o, n in old.items()})
    if old:
        out["deprecated_keys"] = old
    return out


def _plot_backbone(out, forces_lbf, r, model):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(forces_lbf, r["empirical_hz"], "k-", label="eq. 5.6 (measured law)")
    ax.plot(forces_lbf, r["resonance_hz"], "o", label=f"model, friction {model}")
    ax.axvspan(2, 20, color="0.9", zorder=0, label="measured range")
    ax.set_xlabel("tie-rod force amplitude F_TR (lbf)")
    ax.set_ylabel("steering-wheel resonance (Hz)")
    ax.grid(True)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "backbone.png", dpi=120)
    plt.close(fig)


# ------------------------------------------------------- steering-identify
def _identify(args):
    from nibble_drake.analysis.identification.identify_steering import run

    vehicle = vehicle_from_args(args)
    jobs = _jobs(args)
    r = run(seed=args.seed, verify=args.verify, vehicle=vehicle, workers=jobs, rig=args.rig)
    y = r["yaml"]
    r["vehicle_file"] = vehicle_file_text(y)
    lines = ["fitted (paste into the vehicle file):", "friction:", "  iwan:"]
    ks = ", ".join(f"{x:.2f}" for x in y["friction.iwan"]["element_stiffness"])
    lines += [f"    element_stiffness: [{ks}]"]
    lines += [f"    {k}: {y['friction.iwan'][k]:.6g}"
              for k in ("stiffness", "breakaway", "residual_stiffness")]
    lines += ["steering:"] + [f"  {k}: {v:.6g}" for k, v in y["steering"].items()]
    lines += [f"describing-function max |error| {r['df_max_abs_error_hz']:.3f} Hz"]
    return r, "\n".join(lines)


def vehicle_file_text(fitted):
    """The fitted values (``{"friction.iwan": {...}, "steering": {...}}``) as vehicle-file
    YAML (nested sections, full precision): what ``vehicle check`` and ``--vehicle`` read."""
    import yaml

    nested = {}
    for section, values in fitted.items():
        node = nested
        for part in section.split("."):
            node = node.setdefault(part, {})
        node.update({k: ([float(x) for x in v] if isinstance(v, list | tuple | np.ndarray)
                         else float(v)) for k, v in values.items()})
    return yaml.safe_dump(nested, sort_keys=False)


def register(sub):
    """Add ``steering-rig``, ``backbone`` and ``steering-identify``."""
    p = sub.add_parser("steering-rig", help="shaker sweep on the outer tie-rod end (modal test)",
                       description=__doc__.split("\n\n")[1])
    p.add_argument("--force-lbf", default="15", metavar="F",
                   type=number_type("--force-lbf", positive=True, maximum=500),
                   help="shaker force amplitude, lbf (default 15)")
    p.add_argument("--freq-hz", default="10:18:0.1", metavar="GRID",
                   type=grid_type("--freq-hz", positive=True, maximum=200),
                   help="frequencies start:stop:step or a,b,c (default 10:18:0.1)")
    _add_friction(p)
    _add_jobs(p)
    add_vehicle(p)
    add_json(p)
    add_out(p)
    p.set_defaults(handler=_steering_rig)

    b = sub.add_parser("backbone", help="resonance against tie-rod force amplitude vs eq. 5.6",
                       description="Time-domain resonance of the steering rig per force level, "
                                   "with the measured eq. 5.6 beside it.")
    b.add_argument("--forces-lbf", default="2:30:2", metavar="GRID",
                   type=grid_type("--forces-lbf", positive=True, maximum=500),
                   help="force amplitudes, lbf (default 2:30:2)")
    _add_friction(b)
    _add_jobs(b)
    add_vehicle(b)
    add_json(b)
    add_out(b)
    b.set_defaults(handler=_backbone)

    i = sub.add_parser("steering-identify", help="refit the iwan friction to eq. 5.6",
                       description="Rerun the describing-function fit of the iwan friction "
                                   "to eq. 5.6 over 2-20 lbf; --verify checks it in the time "
                                   "domain.")
    i.add_argument("--verify", action="store_true", help="time-domain check at 4 forces")
    i.add_argument("--seed", type=integer_type("--seed", minimum=0), default=3,
                   help="search seed, an integer >= 0 (default 3)")
    i.add_argument("--rig", choices=("steering", "vehicle"), default="steering",
                   help="model of the modal test fitted: steering (isolated, both tie rods "
                        "off their knuckles; default) or vehicle (the far knuckle on its "
                        "tie rod, the car standing)")
    _add_jobs(i, default=1)
    add_vehicle(i)
    add_json(i)
    i.set_defaults(handler=_identify)
