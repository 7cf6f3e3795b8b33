"""Report of a diagnosis: JSON and plots of measured against simulated, before and after."""

import json

import numpy as np

__all__ = ["write_report"]


def write_report(out, result, internal):
    """Write ``diagnosis.json`` and ``gap_<channel>.png`` (order-1 amplitude and phase vs
    speed: measured, nominal model, model with the selected effects) into ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    features, problem = internal["features"], internal["problem"]
    combo = [(e, internal["fitted"].get(e.name, e.synth_magnitude))
             for e in internal["selected"]]
    idx = list(range(len(features)))
    before = problem.predictions(idx, [])
    after = problem.predictions(idx, combo) if combo else before
    speeds = np.array([f.speed_mph for f in features])
    order = np.argsort(speeds)
    files = []
    chans = sorted({c for f in features for c in f.phasors})
    for c in chans:
        meas = np.array([features[i].phasors.get(c, {1: np.nan})[1] for i in idx])
        b = np.array([before[i].get(c, {1: np.nan})[1] for i in idx])
        a = np.array([after[i].get(c, {1: np.nan})[1] for i in idx])
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
        for y, style, label in ((meas, "ko", "measured"), (b, "b-", "nominal model"),
                                (a, "r--", "with " + "+".join(result["effects"]))):
            ax1.plot(speeds[order], np.abs(y[order]), style, label=label)
            ax2.plot(speeds[order], np.degrees(np.angle(y[order])), style)
        ax1.set_ylabel(f"{c} order 1 (SI)")
        ax2.set_ylabel("phase (deg)")
        ax2.set_xlabel("speed (mph)")
        ax1.legend(fontsize=7)
        fig.tight_layout()
        path = out / f"gap_{c}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        files.append(str(path))
    js = out / "diagnosis.json"
    js.write_text(json.dumps(result, indent=2, default=float) + "\n")
    return {"json": str(js), "plots": files}
