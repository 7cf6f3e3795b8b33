"""Campbell diagram: :func:`campbell` finds where mode frequencies cross the wheel-order
lines; :func:`plot_campbell` draws the diagram.
"""

import dataclasses as dc
from collections.abc import Callable, Mapping, Sequence

import numpy as np


# --------------------------------------------------------------------------- Campbell
@dc.dataclass
class Crossing:
    """A mode frequency crossing an excitation order line.

    Attributes:
        mode: the mode's name (key of the input mapping).
        order: the excitation order (multiples of the wheel frequency).
        speed: the crossing speed, in the units of the speeds given.
        frequency_hz: the mode frequency there, Hz.
    """

    mode: str
    order: float
    speed: float
    frequency_hz: float

    def to_dict(self):
        return dc.asdict(self)


def _wheel_hz(wheel_hz_of_speed, speeds):
    if callable(wheel_hz_of_speed):
        return np.array([float(wheel_hz_of_speed(v)) for v in speeds])
    w = np.asarray(wheel_hz_of_speed, dtype=float)
    if w.shape != speeds.shape:
        raise ValueError("wheel_hz_of_speed must be callable or have one value per speed")
    return w


def campbell(mode_frequencies_vs_speed: Mapping[str, Sequence[float]], speeds,
             wheel_hz_of_speed: Callable | Sequence[float], orders=(1, 2)):
    """Crossings of mode frequencies with the order lines ``order * f_wheel(speed)``.

    Each sign change of ``g(v) = f_mode(v) - order f_wheel(v)`` between neighbouring
    speeds (NaN values skipped; an exact zero counts once) gives one crossing at the
    linear interpolation of g; its frequency is the mode frequency interpolated there.

    Args:
        mode_frequencies_vs_speed: mode name -> frequency (Hz) at each speed.
        speeds: increasing speeds (any unit; crossings come back in the same unit).
        wheel_hz_of_speed: callable speed -> wheel rotation frequency (Hz), or an array.
        orders: excitation orders.

    Returns:
        list of :class:`Crossing`, sorted by order then speed.
    """
    v = np.asarray(speeds, dtype=float)
    if v.ndim != 1 or v.size < 2 or np.any(np.diff(v) <= 0):
        raise ValueError("speeds must be at least two strictly increasing values")
    fw = _wheel_hz(wheel_hz_of_speed, v)
    out = []
    for name, freqs in mode_frequencies_vs_speed.items():
        f = np.asarray(freqs, dtype=float)
        if f.shape != v.shape:
            raise ValueError(f"mode '{name}': need one frequency per speed")
        for order in orders:
            g = f - order * fw
            for k in range(v.size - 1):
                g0, g1 = g[k], g[k + 1]
                if not (np.isfinite(g0) and np.isfinite(g1)):
                    continue
                if g0 == 0.0:
                    s = 0.0
                elif g0 * g1 < 0 or (g1 == 0.0 and k + 1 == v.size - 1):
                    s = g0 / (g0 - g1)
                else:
                    continue
                out.append(Crossing(mode=str(name), order=order,
                                    speed=float(v[k] + s * (v[k + 1] - v[k])),
                                    frequency_hz=float(f[k] + s * (f[k + 1] - f[k]))))
    out.sort(key=lambda c: (c.order, c.speed, c.mode))
    return out


def plot_campbell(path, *, speeds, mode_frequencies_vs_speed, wheel_hz_of_speed,
                  orders=(1, 2), crossings=(), speed_label="speed", title="Campbell diagram",
                  max_frequency_hz=None):
    """Save a Campbell diagram (mode frequencies and order lines against speed) to ``path``.

    ``max_frequency_hz`` (default: 1.5 x the highest order line, at least 30 Hz) caps the
    frequency axis so the band the orders sweep stays readable; modes wholly above it are
    named in the legend with their frequency range instead of squashing the plot.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    v = np.asarray(speeds, dtype=float)
    fw = _wheel_hz(wheel_hz_of_speed, v)
    top = (max(30.0, 1.5 * max(orders) * float(np.nanmax(fw))) if max_frequency_hz is None
           else float(max_frequency_hz))
    fig, ax = plt.subplots(figsize=(7, 4.5))
    above = []
    for name, f in mode_frequencies_vs_speed.items():
        f = np.asarray(f, dtype=float)
        if np.nanmin(f) > top:
            above.append(f"{name}: {np.nanmin(f):.0f}-{np.nanmax(f):.0f} Hz")
            continue
        ax.plot(v, f, "-", lw=1.6, label=str(name))
    if above:
        ax.plot([], [], " ", label="above the axis: " + "; ".join(above))
    ax.set_ylim(0.0, top)
    for order in orders:
        ax.plot(v, order * fw, "k--", lw=0.9)
        ax.annotate(f"order {order:g}", (v[-1], order * fw[-1]), fontsize=8,
                    ha="right", va="bottom")
    for c in crossings:
        ax.plot(c.speed, c.frequency_hz, "ro", ms=5)
    ax.set_xlabel(speed_label)
    ax.set_ylabel("frequency (Hz)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
