"""Tire-population studies: draw a production population, one case per tire, summarise.

The tires are drawn up front from a seeded generator and each tire's nonuniformity is
written into its :class:`~nibble_drake.analysis.studies.sweep.Case`, so the study is the same set
of cases on every executor and on resume. The case function (the vehicle's speed sweep,
later) returns the tire's peak response; :func:`summarize` gives the fraction above the
threshold and percentiles, :func:`plot_distribution` the histogram.
"""

import math

import numpy as np

from nibble_drake.analysis.studies.sweep import Case
from nibble_drake.errors import InputError

PERCENTILES = (5.0, 50.0, 90.0, 95.0, 99.0)


def _truncated_normal(rng, mean, sd, n):
    """Normal(mean, sd) draws conditioned on >= 0 (redrawn), as a production tolerance."""
    if sd == 0:
        return np.full(n, float(mean))
    out = rng.normal(mean, sd, n)
    for _ in range(1000):
        bad = out < 0
        if not bad.any():
            return out
        out[bad] = rng.normal(mean, sd, int(bad.sum()))
    raise InputError("population: the distribution is almost entirely below zero")


def draw_tires(n, *, imbalance_mean_g, imbalance_sd_g, runout_mean_m=None, runout_sd_m=0.0,
               random_phase=True, seed=0):
    """Draw ``n`` tires: imbalance (g), optionally radial run-out (m), and their phases.

    Imbalance and run-out are normal, truncated at zero; phases (rad, where the imbalance
    and the run-out high point sit on the wheel) are uniform on [0, 2 pi) when
    ``random_phase``, else zero.

    Returns:
        A list of dicts ``{"tire": i, "imbalance_g", "imbalance_phase_rad"[, "runout_m",
        "runout_phase_rad"]}``.
    """
    checks = [("--n", n, n is not None and int(n) == n and n >= 1, "an integer >= 1"),
              ("--imbalance-mean-g", imbalance_mean_g,
               math.isfinite(imbalance_mean_g) and imbalance_mean_g >= 0, "a number >= 0"),
              ("--imbalance-sd-g", imbalance_sd_g,
               math.isfinite(imbalance_sd_g) and imbalance_sd_g >= 0, "a number >= 0")]
    if runout_mean_m is not None:
        checks += [("--runout-mean-mm", runout_mean_m,
                    math.isfinite(runout_mean_m) and runout_mean_m >= 0, "a number >= 0"),
                   ("--runout-sd-mm", runout_sd_m,
                    math.isfinite(runout_sd_m) and runout_sd_m >= 0, "a number >= 0")]
    for option, value, ok, expected in checks:
        if not ok:
            raise InputError(f"{option}: expected {expected}, got {value!r}")
    n = int(n)
    rng = np.random.default_rng(seed)
    imbalance = _truncated_normal(rng, imbalance_mean_g, imbalance_sd_g, n)
    phase = rng.uniform(0, 2 * math.pi, n) if random_phase else np.zeros(n)
    tires = [{"tire": i, "imbalance_g": float(imbalance[i]),
              "imbalance_phase_rad": float(phase[i])} for i in range(n)]
    if runout_mean_m is not None:
        runout = _truncated_normal(rng, runout_mean_m, runout_sd_m, n)
        rphase = rng.uniform(0, 2 * math.pi, n) if random_phase else np.zeros(n)
        for i, t in enumerate(tires):
            t["runout_m"] = float(runout[i])
            t["runout_phase_rad"] = float(rphase[i])
    return tires


def population_cases(tires):
    """One :class:`Case` per tire (its index and drawn nonuniformity)."""
    return [Case.of(t) for t in tires]


def summarize(peaks, threshold, *, percentiles=PERCENTILES):
    """Fraction of tires whose peak response exceeds ``threshold``, and percentiles.

    Returns ``{"fraction_above_threshold", "fraction_above_threshold_ci95": [lo, hi]
    (Wilson score interval), "percentiles": {"p5": ..., "p50": ...}, "n", "threshold",
    "mean", "max"}``; non-finite peaks are an error (failed cases must be reported, not
    silently dropped).
    """
    peaks = np.asarray([float(p) for p in peaks])
    if peaks.size == 0:
        raise InputError("population: no results to summarise")
    if not np.all(np.isfinite(peaks)):
        raise InputError("population: non-finite peak responses (failed cases?)")
    n = peaks.size
    k = int(np.sum(peaks > threshold))
    p = k / n
    z = 1.959963984540054
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return {"fraction_above_threshold": p,
            "fraction_above_threshold_ci95": [max(0.0, centre - half), min(1.0, centre + half)],
            "percentiles": {f"p{q:g}": float(np.percentile(peaks, q)) for q in percentiles},
            "n": n, "threshold": float(threshold), "mean": float(peaks.mean()),
            "max": float(peaks.max())}


def plot_distribution(peaks, threshold, path, *, label="peak response", title=None):
    """Histogram and empirical CDF of the peak responses with the threshold; returns path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    peaks = np.sort(np.asarray(peaks, dtype=float))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    ax1.hist(peaks, bins=max(10, min(60, int(math.sqrt(peaks.size)))), color="tab:blue")
    ax2.plot(peaks, np.arange(1, peaks.size + 1) / peaks.size, color="tab:blue")
    for ax in (ax1, ax2):
        ax.axvline(threshold, color="tab:red", ls="--", label=f"threshold {threshold:g}")
        ax.set_xlabel(label)
    ax1.set_ylabel("tires")
    ax2.set_ylabel("fraction of tires at or below")
    above = float(np.mean(peaks > threshold))
    ax1.set_title(f"{peaks.size} tires, {100 * above:.1f} % above threshold")
    ax2.legend(loc="lower right")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def peak_over_speeds(*, speed_case, response, speeds_mph, fixed=None, tire=None, **nonuniformity):
    """Case function of a population: one tire's speed sweep and its peak ``response``.

    ``speed_case`` (``"module:function"``) is called at every speed with the tire's
    ``nonuniformity`` keywords and ``fixed``. Returns ``{"peak", "speed_of_peak_mph"}``.
    """
    from nibble_drake.analysis.studies.cases import import_function
    from nibble_drake.errors import SimulationError

    fn = import_function(speed_case)
    values = []
    for s in speeds_mph:
        value = float(fn(speed_mph=float(s), **nonuniformity, **(fixed or {}))[response])
        if not math.isfinite(value):
            raise SimulationError(f"tire {tire}: non-finite {response} at {s:g} mph")
        values.append(value)
    i = int(np.argmax(values))
    return {"peak": values[i], "speed_of_peak_mph": float(speeds_mph[i])}
