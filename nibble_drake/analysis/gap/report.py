"""Report of a diagnosis: JSON and plots of measured against simulated, before and after."""

import json

import numpy as np

__all__ = ["write_report"]


def write_report(out, result, internal):
    """Write ``diagnosis.json`` and ``gap_<channel>.png`` (order-1 amplitude and phase vs
    speed over the road/shop runs: measured, nominal model, model with the selected
    effects), and ``gap_modal_<channel>.png`` (vs shaker frequency) for modal runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    features, problem = internal["features"], internal["problem"]
    combo = [(e, internal["fitted"].get(e.name, e.synth_magnitude))
             for e in internal["selected"]]
    idx = list(range(len(features)))
    before = problem.predictions(idx, [])
    after = problem.predictions(idx, combo) if combo else before
    files = []
    chans = sorted({c for f in features for c in f.phasors})
    groups = (("gap", [i for i in idx if not features[i].is_modal], "speed (mph)",
               lambda f: f.speed_mph),
              ("gap_modal", [i for i in idx if features[i].is_modal],
               "shaker frequency (Hz)", lambda f: f.wheel_hz))
    for prefix, sel, xlabel, xof in groups:
        if not sel:
            continue
        x = np.array([xof(features[i]) for i in sel])
        order = np.argsort(x)
        for c in chans:
            meas = np.array([features[i].phasors.get(c, {1: np.nan})[1] for i in sel])
            b = np.array([before[i].get(c, {1: np.nan})[1] for i in sel])
            a = np.array([after[i].get(c, {1: np.nan})[1] for i in sel])
            fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
            for y, style, label in ((meas, "ko", "measured"), (b, "b-", "nominal model"),
                                    (a, "r--", "with " + "+".join(result["effects"]))):
                ax1.plot(x[order], np.abs(y[order]), style, label=label)
                ax2.plot(x[order], np.degrees(np.angle(y[order])), style)
            ax1.set_ylabel(f"{c} {'order 1' if prefix == 'gap' else 'at shaker'} (SI)")
            ax2.set_ylabel("phase (deg)")
            ax2.set_xlabel(xlabel)
            ax1.legend(fontsize=7)
            fig.tight_layout()
            path = out / f"{prefix}_{c}.png"
            fig.savefig(path, dpi=90)
            plt.close(fig)
            files.append(str(path))
    js = out / "diagnosis.json"
    js.write_text(json.dumps(result, indent=2, default=float) + "\n")
    return {"json": str(js), "plots": files}
