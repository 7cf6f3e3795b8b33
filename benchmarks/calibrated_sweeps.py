"""The published and the calibrated F-150 on one plot: 28 g front-axle road sweeps in the
time domain (default iwan friction), with the 400 deg/s^2 line (issue 26; docs/gallery.md,
docs/calibration.md "The calibrated vehicle").

Run from the repository root (about 20 min on 2 cores: 2 x 31 time-domain cases):

    python benchmarks/calibrated_sweeps.py --work DIR [--out docs/figures/calibration]
        [--speeds-mph 60:90:1] [--jobs 2]

Each sweep is ``nibble-drake sweep --method time --vehicle V --out DIR/V`` (resumed when
DIR/V exists). Writes ``sweeps.png`` and ``sweeps.csv`` in ``--out`` and prints one JSON
object: per vehicle the grid maximum, the parabola's vertex through it and its neighbours
(critical speed), the wheel frequency there, the level at 75 mph.
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

VEHICLES = ("f150", "f150-calibrated")
LABELS = {"f150": "published (thesis values)", "f150-calibrated": "calibrated to the facts"}


def sweep(vehicle, work, speeds, jobs):
    out = Path(work) / vehicle
    cmd = [sys.executable, "-m", "nibble_drake.cli", "sweep", "--json"]
    cmd += (["--resume", str(out)] if (out / "study.json").exists() else
            ["--speeds-mph", speeds, "--imbalance-g", "28", "--method", "time",
             "--vehicle", vehicle, "--jobs", str(jobs), "--out", str(out)])
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"sweep {vehicle}: exit {p.returncode}: {p.stderr[-1500:]}")
    return json.loads(p.stdout)


def vertex(speeds, values):
    """Grid maximum and the parabola's vertex through it and its neighbours (mph)."""
    i = int(np.argmax(values))
    if i == 0 or i == len(values) - 1:
        return float(speeds[i]), float(speeds[i]), True
    y0, y1, y2 = values[i - 1], values[i], values[i + 1]
    h = speeds[i + 1] - speeds[i]
    return float(speeds[i]), float(speeds[i] + 0.5 * h * (y0 - y2) / (y0 - 2 * y1 + y2)), False


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", required=True, help="directory for the two sweeps' cases")
    ap.add_argument("--out", default="docs/figures/calibration")
    ap.add_argument("--speeds-mph", default="60:90:1")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from nibble_drake import units
    from nibble_drake.vehicle import load_vehicle

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    result, columns = {}, {}
    for v in VEHICLES:
        print(f"calibrated_sweeps: {v}", file=sys.stderr)
        r = sweep(v, args.work, args.speeds_mph, args.jobs)
        s = np.array(r["speeds_mph"], dtype=float)
        a = np.array(r["sw_accel_order1_dps2"], dtype=float)
        grid_max, crit, on_edge = vertex(s, a)
        radius = load_vehicle(v).tire.rolling_radius
        freq = units.mph_to_mps(crit) / (2 * np.pi * radius)
        result[v] = {"grid_max_mph": grid_max, "critical_speed_mph": crit,
                     "on_edge": on_edge, "frequency_hz": float(freq),
                     "peak_dps2": float(a.max()),
                     "at_75_mph_dps2": float(np.interp(75.0, s, a)),
                     "rolling_radius_m": radius}
        columns["speed_mph"] = s
        columns[f"{v}_sw_accel_order1_dps2"] = a
        ax.plot(s, a, "o-", ms=3, label=f"{LABELS[v]}: peak {crit:.1f} mph, {freq:.2f} Hz")
    ax.axhline(400.0, color="k", ls="--", lw=1, label="400 deg/s^2 (barely acceptable)")
    ax.axvline(75.0, color="grey", ls=":", lw=1, label="the truck: 75 mph / 13.8 Hz")
    ax.set_xlabel("speed (mph)")
    ax.set_ylabel("order-1 SW angular acceleration (deg/s^2)")
    ax.set_title("2004 F-150 front axle, 28 g on the left rim, time domain (iwan friction)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(out / "sweeps.png", dpi=120)
    names = list(columns)
    rows = np.column_stack([columns[n] for n in names])
    np.savetxt(out / "sweeps.csv", rows, delimiter=",", header=",".join(names), comments="")
    result["files"] = [str(out / "sweeps.png"), str(out / "sweeps.csv")]
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
