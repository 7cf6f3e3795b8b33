"""Report of a diagnosis: JSON, plots of measured against simulated (before and after), and
one self-contained HTML page (:mod:`~.report_html`).

Plot conventions (:mod:`nibble_drake.plotting`): amplitudes in the units of the thesis and
the test reports (deg/s^2, deg/s, N, m/s^2; speeds in mph), measured phasors as markers
(one marker shape per excitation), the nominal model and the model with the selected
effects as lines. Where the runs differ in excitation (28 g and 20 g alternate in the
default runs) the response is divided by it -- per gram of wheel weight at the run's
speed, per N of shaker force -- so a linear response does not zigzag from run to run;
the steering-wheel angular acceleration of road/shop runs is shown as the absolute
amplitude at a stated weight (the per-gram value times the runs' most common weight)
with the 400 deg/s^2 line. Phases are relative to the excitation's own phase (the
weight's angle, the shaker force).
"""

import json
import math

import numpy as np

from nibble_drake.analysis.gap.io.channels import CHANNELS
from nibble_drake.analysis.gap.report.verdict import CHANNEL_LABELS
from nibble_drake.plotting import display_unit, save_figure, threshold_line

__all__ = ["Excitation", "channel_figure", "excitation", "normalised", "write_report"]

SW = "sw_angular_acceleration"
_MARKERS = ("o", "s", "^", "D", "v", "P", "X")


class Excitation:
    """A run's excitation: ``size`` (g of wheel weight, summed over the rims; N of shaker
    force), ``phase_rad`` (of the reference wheel's weights, or of the shaker force) and
    ``unit`` ('g' or 'N')."""

    def __init__(self, size, phase_rad, unit, nominal=None, text=None):
        self.size = float(size)
        self.phase_rad = float(phase_rad)
        self.unit = unit
        self.nominal = float(size if nominal is None else nominal)
        """The excitation as the test plan states it (the metadata's shaker amplitude, the
        grams): groups the runs in the figures; ``size`` (the logged force) divides."""
        self.text = text or f"{self.nominal:g} {unit}"
        """How a legend names it: ``'28 g'``, ``'L28+R28 g'`` (both rims), ``'100 N'``."""


def excitation(feat):
    """The :class:`Excitation` of a run's features (modal: the logged shaker force's
    phasor, else the metadata amplitude; road/shop: the wheel weights)."""
    if feat.is_modal:
        ref = feat.reference
        f = ref.shaker_force if ref is not None and ref.shaker_force is not None \
            else complex(feat.run.shaker.force_amplitude_N)
        return Excitation(abs(f), float(np.angle(f)), "N",
                          nominal=round(float(feat.run.shaker.force_amplitude_N), 3))
    weights = [i for i in feat.run.imbalance if i.mass_g > 0]
    side = getattr(feat.reference, "side", None) or (weights[0].wheel if weights else "left")
    own = [i for i in weights if i.wheel == side] or weights
    phasor = sum(i.mass_g * np.exp(1j * i.angle_rad) for i in own)
    text = None
    if len({i.wheel for i in weights}) > 1:
        text = "+".join(f"{i.wheel[0].upper()}{i.mass_g:g}" for i in weights) + " g"
    return Excitation(sum(i.mass_g for i in weights),
                      float(np.angle(phasor)) if abs(phasor) > 0 else 0.0, "g", text=text)


def normalised(phasor, exc, reference_size=None):
    """A phasor divided by its run's excitation: per unit (``reference_size`` None) or at
    ``reference_size`` units of excitation; its phase made relative to the excitation's."""
    scale = (reference_size or 1.0) / exc.size if exc.size > 0 else math.nan
    return phasor * scale * np.exp(-1j * exc.phase_rad)


def _reference_size(sizes):
    """The most common excitation size (the largest of equally common ones)."""
    values, counts = np.unique(np.round(sizes, 6), return_counts=True)
    return float(values[counts == counts.max()].max())


def _display(channel):
    """(words, unit, factor SI -> display) of a channel."""
    unit, factor = display_unit(CHANNELS[channel])
    return CHANNEL_LABELS.get(channel, channel), unit, factor


def _model_lines(ax1, ax2, xs, models, norm, groups, ex_sorted, names, factor):
    """Draw the models as lines per excitation; return the nominal's phase branch (x, deg)."""
    branch = None  # the nominal's unwrapped phase over all runs (for the measured phase)
    for k, (label, phasors) in enumerate(models):
        y = norm(phasors)
        ok = np.isfinite(y)
        style = {"ls": ("-", "--", "-.")[k % 3], "color": ("C0", "C3", "C2")[k % 3]}
        if branch is None and np.any(ok):
            branch = (xs[ok], np.degrees(np.unwrap(np.angle(y[ok]))))
        # one line per excitation: a response that is not quite linear in the weight (the
        # friction's partial slip) is not drawn as a zigzag between alternating weights
        for g_k, size in enumerate(groups):
            sel = ok if size is None else ok & np.isclose(ex_sorted, size)
            if not np.any(sel):
                continue
            tag = label if size is None else f"{label}, {names[size]}"
            alpha = 1.0 if g_k == 0 else 0.55
            # a weight with one run only: a short level line at its point (a line of one
            # point would not show)
            one = {"marker": "_", "ms": 14, "mew": 1.6} if np.sum(sel) == 1 else {}
            ax1.plot(xs[sel], factor * np.abs(y[sel]), lw=1.6, alpha=alpha, label=tag,
                     **style, **one)
            ax2.plot(xs[sel], np.degrees(np.unwrap(np.angle(y[sel]))), lw=1.6, alpha=alpha,
                     **style, **one)
    return branch


def _measured_markers(ax1, ax2, xs, m, err, groups, ex_sorted, names, factor, branch):
    """Draw the measured phasors as markers: amplitude with 90 % bars, phase (deg) on branch."""
    for k, size in enumerate(groups):
        sel = np.isfinite(m) if size is None else np.isclose(ex_sorted, size) & np.isfinite(m)
        if not np.any(sel):
            continue
        label = "measured" + (f", {names[size]}" if size is not None else "")
        ax1.errorbar(xs[sel], factor * np.abs(m[sel]),
                     yerr=None if err is None else 1.645 * factor * err[sel],
                     fmt=_MARKERS[k % len(_MARKERS)], color="k", ms=5, mfc="none",
                     capsize=2, lw=0.8, label=label)
        ph = np.degrees(np.angle(m[sel]))
        if branch is not None:  # on the nominal's branch of the unwrapped phase
            ref_ph = np.interp(xs[sel], branch[0], branch[1])
            ph = ref_ph + (ph - ref_ph + 180.0) % 360.0 - 180.0
        ax2.plot(xs[sel], ph, _MARKERS[k % len(_MARKERS)], color="k", ms=5, mfc="none")


def _finish_axes(fig, ax1, ax2, words, amp_label, xlabel, *, modal, absolute):
    """Threshold line, title, axis labels (amplitude unit, deg, mph or Hz), grid and legend."""
    if absolute:
        threshold_line(ax1, label="400 deg/s^2 (barely acceptable)")
    ax1.set_ylim(bottom=0)
    group = "modal runs" if modal else "road/shop runs"
    ax1.set_title(f"{words}, order 1 ({group})", fontsize=11)
    ax1.set_ylabel(amp_label, fontsize=10)
    ax2.set_ylabel("phase (deg)", fontsize=10)
    ax2.set_xlabel(xlabel, fontsize=10)
    for a in (ax1, ax2):
        a.grid(alpha=0.3)
        a.tick_params(labelsize=9)
    handles, labels = ax1.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", fontsize=8, frameon=False,
               ncol=min(len(handles), 3 if max(map(len, labels)) < 24 else 2))


def _description(words, amp_label, xlabel, absolute):
    """The figure's text: what its axes show, with their units."""
    return (f"{words}: {amp_label} and phase (deg) against {xlabel}; measured as "
            "markers, models as lines" + ("; the 400 deg/s^2 line" if absolute else ""))


def channel_figure(channel, x, excitations, measured, models, *, modal, noise=None):
    """Order-1 amplitude and phase of one channel over the runs of one group.

    Args:
        channel: channel name.
        x: speed (mph) or shaker frequency (Hz) per run.
        excitations: :class:`Excitation` per run.
        measured: measured order-1 phasors (SI, complex) per run.
        models: ``[(label, phasors per run)]`` drawn as lines.
        modal: the runs are modal (shaker) runs.
        noise: standard error of each measured modulus (SI), drawn as 90 % bars.

    Returns:
        ``(figure, description)``; the description names the axes with their units.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    words, unit, factor = _display(channel)
    x = np.asarray(x, dtype=float)
    order = np.argsort(x)
    sizes = np.array([e.nominal for e in excitations])
    exc_unit = excitations[0].unit
    differ = sizes.min() <= 0 or sizes.max() / sizes.min() > 1.01
    absolute = channel == SW and not modal
    ref = _reference_size(sizes)
    names = {}  # group size -> legend text
    for e in excitations:
        names.setdefault(round(e.nominal, 6), e.text)
    if absolute or not differ:
        scale_to = ref
        amp_label = f"amplitude at {names[round(ref, 6)]} ({unit})"
    else:
        scale_to = None
        amp_label = f"amplitude per {exc_unit} ({unit}/{exc_unit})"

    def norm(phasors):
        return np.array([normalised(p, e, scale_to) for p, e in
                         zip(phasors, excitations, strict=True)])[order]

    xs = x[order]
    ex_sorted = sizes[order]
    groups = sorted(set(np.round(ex_sorted, 6)), reverse=True) if differ else [None]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.4, 6.0), sharex=True,
                                   layout="constrained")
    branch = _model_lines(ax1, ax2, xs, models, norm, groups, ex_sorted, names, factor)
    m = norm(measured)
    err = None if noise is None else np.array(
        [n * (scale_to or 1.0) / e.size if e.size > 0 else math.nan
         for n, e in zip(noise, excitations, strict=True)])[order]
    _measured_markers(ax1, ax2, xs, m, err, groups, ex_sorted, names, factor, branch)
    xlabel = "shaker frequency (Hz)" if modal else "speed (mph)"
    _finish_axes(fig, ax1, ax2, words, amp_label, xlabel, modal=modal, absolute=absolute)
    return fig, _description(words, amp_label, xlabel, absolute)


def write_report(out, diagnosis):
    """Write ``diagnosis.json``, ``gap_<channel>.png`` (order-1 amplitude and phase vs speed
    over the road/shop runs: measured, nominal model, model with the selected effects),
    ``gap_modal_<channel>.png`` (vs shaker frequency) for modal runs, and ``report.html``
    (:func:`~nibble_drake.analysis.gap.report.html.write_html`: the verdict, the gap table,
    these figures embedded, the suggested runs) of a
    :class:`~nibble_drake.analysis.gap.fit.diagnose.Diagnosis`. Returns ``{"json", "html",
    "plots"}``."""
    from nibble_drake.analysis.gap.report.html import write_html

    result = diagnosis.result
    features, problem = diagnosis.features, diagnosis.problem
    combo = diagnosis.combo()
    idx = list(range(len(features)))
    before = problem.predictions(idx, [])
    after = problem.predictions(idx, combo) if combo else before
    files, figures = [], []
    chans = sorted({c for f in features for c in f.phasors})
    gb = result.get("gap_before", {})
    chans.sort(key=lambda c: (c != SW, -float(gb.get(c, 0.0))))
    effects = [e.name for e in diagnosis.selected]
    groups = (("gap", [i for i in idx if not features[i].is_modal],
               lambda f: f.speed_mph, False),
              ("gap_modal", [i for i in idx if features[i].is_modal],
               lambda f: f.wheel_hz, True))
    nan = {1: complex(math.nan, math.nan)}
    for prefix, sel, xof, modal in groups:
        if not sel:
            continue
        x = [xof(features[i]) for i in sel]
        exc = [excitation(features[i]) for i in sel]
        for c in chans:
            meas = [features[i].phasors.get(c, nan)[1] for i in sel]
            if not any(np.isfinite(v) for v in meas):
                continue
            noise = [features[i].noise.get(c, {1: math.nan})[1] for i in sel]
            models = [("nominal model", [before[i].get(c, nan)[1] for i in sel])]
            if effects:
                name = "model with " + " + ".join(effects)
                models.append((name if len(name) <= 36 else "model with the effects",
                               [after[i].get(c, nan)[1] for i in sel]))
            fig, text = channel_figure(c, x, exc, meas, models, modal=modal, noise=noise)
            if effects:
                text += f" (effects: {' + '.join(effects)})"
            path = out / f"{prefix}_{c}.png"
            files.append(save_figure(fig, path, dpi=90))
            figures.append({"path": str(path), "channel": c, "modal": modal,
                            "description": text})
    js = out / "diagnosis.json"
    js.write_text(json.dumps(result, indent=2, default=float) + "\n")
    html = write_html(out / "report.html", result, figures)
    return {"json": str(js), "html": str(html), "plots": files}
