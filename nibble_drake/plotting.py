"""Figure conventions shared by every plot the commands write.

The thesis and the test reports give steering-wheel motion in deg/s^2 and deg/s, forces in
N, accelerations in m/s^2 and speeds in mph; plots use those units (SI stays inside, this
module converts at the edge, with the factors of :mod:`nibble_drake.units`). Measured
points are drawn as markers, models as lines; every label lies inside the figure (checked
by :func:`labels_outside`); the 400 deg/s^2 "barely acceptable" line is drawn on
steering-wheel angular acceleration plots of an absolute amplitude (at a stated wheel
weight), never on a per-gram or per-newton plot.
"""

import math

from nibble_drake import units

__all__ = ["DISPLAY_UNITS", "THRESHOLD_DPS2", "THRESHOLD_LABEL", "display_unit",
           "CUT_LABELS", "labels_outside", "save_figure", "threshold_line"]

DISPLAY_UNITS = {
    "angular_acceleration": ("deg/s^2", units.rad_to_deg(1.0)),
    "angular_rate": ("deg/s", units.rad_to_deg(1.0)),
    "angle": ("deg", units.rad_to_deg(1.0)),
    "force": ("N", 1.0),
    "acceleration": ("m/s^2", 1.0),
    "length": ("mm", 1.0 / units.MM_TO_M),
    "speed": ("mph", 1.0 / units.MPH_TO_MPS),
}
"""Physical dimension -> (display unit, factor: display value = factor x SI value)."""

THRESHOLD_DPS2 = 400.0
"""Order-1 steering-wheel angular acceleration judged 'barely acceptable', deg/s^2."""

THRESHOLD_LABEL = "400 deg/s^2 (SAE J1060 rating 6, barely acceptable)"
"""Legend text of the threshold line."""


def display_unit(dimension):
    """(unit, factor) of a dimension's display unit (display = factor x SI)."""
    return DISPLAY_UNITS[dimension]


def threshold_line(ax, *, value=THRESHOLD_DPS2, label=THRESHOLD_LABEL, both_signs=False):
    """Draw the 400 deg/s^2 line on an axis whose y is SW angular acceleration in deg/s^2
    (``both_signs``: also at -value, for a time history)."""
    ax.axhline(value, color="r", ls="--", lw=1.0, label=label)
    if both_signs:
        ax.axhline(-value, color="r", ls="--", lw=1.0)


def labels_outside(fig, *, tolerance_px=1.0, draw=True):
    """What of ``fig`` is drawn beyond its edge (cut): the axis labels, titles, figure texts
    and legends by their text, an axes' tick labels as ``'tick labels of axes K'``; an empty
    list when everything lies inside. Draws the figure to measure it (only the ticks inside
    the view limits count: those are the ones drawn); ``draw=False`` measures the last
    drawing (e.g. just after ``savefig`` at the figure's own dpi)."""
    if draw:
        fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = fig.bbox

    def outside(ext):
        vals = (ext.x0, ext.x1, ext.y0, ext.y1)
        if not all(math.isfinite(v) for v in vals):
            return False
        return ext.x0 < box.x0 - tolerance_px or ext.x1 > box.x1 + tolerance_px or \
            ext.y0 < box.y0 - tolerance_px or ext.y1 > box.y1 + tolerance_px

    out = []
    for k, ax in enumerate(fig.axes):
        named = [ax.xaxis.label, ax.yaxis.label, ax.title, ax._left_title, ax._right_title]
        texts = [t for t in named if t.get_visible() and t.get_text().strip()]
        bad = [t.get_text() for t in texts if outside(t.get_window_extent(renderer))]
        legend = ax.get_legend()
        if legend is not None and outside(legend.get_window_extent(renderer)):
            bad.append("legend")
        out += bad
        tight = ax.get_tightbbox(renderer)
        if not bad and tight is not None and outside(tight):
            out.append(f"tick labels of axes {k}")
    for t in fig.texts + ([fig._suptitle] if fig._suptitle is not None else []):
        if t.get_visible() and t.get_text().strip() and \
                outside(t.get_window_extent(renderer)):
            out.append(t.get_text())
    for legend in fig.legends:
        if outside(legend.get_window_extent(renderer)):
            out.append("legend")
    return out


CUT_LABELS = {}
"""Path -> the labels :func:`save_figure` found cut at the figure's edge (a plot bug; also
warned on stderr). Empty when every saved figure kept its labels inside."""


def save_figure(fig, path, *, dpi=110):
    """Lay ``fig`` out (``tight_layout`` unless it uses ``constrained_layout``), check that
    no label is cut (those that are go to :data:`CUT_LABELS` and a warning on stderr),
    save it to ``path`` and close it. Returns ``path`` as a string."""
    import sys

    import matplotlib.pyplot as plt

    if not fig.get_constrained_layout():
        fig.tight_layout()
    fig.set_dpi(dpi)
    fig.savefig(path, dpi="figure")  # one drawing, measured below as it was saved
    cut = labels_outside(fig, draw=False)
    if cut:
        CUT_LABELS[str(path)] = cut
        sys.stderr.write(f"warning: {path}: label(s) cut at the figure's edge: "
                         f"{', '.join(cut[:3])}\n")
    plt.close(fig)
    return str(path)
