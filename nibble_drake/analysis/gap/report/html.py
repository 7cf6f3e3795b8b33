"""``report.html``: a diagnosis on one self-contained page a test engineer reads in a browser.

Sections in this order (each a ``<section id=...>``): ``verdict`` (where, which effect with
its parameters and their 90 % intervals, where each acts, how far the held-out gap shrinks:
:mod:`~.verdict`), ``gap-table`` (the gap per channel before and after), ``figures`` (the
report's PNGs embedded as base64 ``data:`` URIs), ``suggested-runs`` (the result's
``suggested_runs`` when ``diagnose --suggest N`` asked for them, else "none requested"),
``runs`` (the runs used and the warnings). No external resource: no script, stylesheet,
font or image is fetched; the page opens from a file without a network.
"""

import base64
import html
from pathlib import Path

from nibble_drake.analysis.gap.report.verdict import (
    CHANNEL_LABELS,
    effect_lines,
    fault_lines,
    how_far_line,
    where_line,
)

__all__ = ["SECTIONS", "render_html", "write_html"]

SECTIONS = ("verdict", "gap-table", "figures", "suggested-runs", "runs")
"""The page's section ids, in order."""

_STYLE = """
body { font-family: sans-serif; max-width: 1100px; margin: 1.5em auto; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { font-size: 1.5em; margin-bottom: 0.2em; }
h2 { font-size: 1.2em; border-bottom: 1px solid #ccc; padding-bottom: 0.2em;
     margin-top: 1.6em; }
.verdict { background: #f4f7fb; border-left: 4px solid #2b6cb0; padding: 0.6em 1em; }
.verdict p { margin: 0.35em 0; }
.effect { margin: 0.5em 0 0.5em 1em; }
.effect b { font-family: monospace; font-size: 1.05em; }
table { border-collapse: collapse; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; }
td.name, th.name { text-align: left; }
tr.overall td { font-weight: bold; }
td.better { color: #276749; }
td.worse { color: #c53030; }
.figs { display: flex; flex-wrap: wrap; gap: 1em; }
figure { margin: 0; width: 520px; }
figure img { width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.8em; color: #555; }
.note { font-size: 0.85em; color: #555; }
"""


def _e(text):
    return html.escape(str(text))


def _cap(text):
    return text[:1].upper() + text[1:]


def _png_data_uri(path):
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f"data:image/png;base64,{data}"


def _verdict(result):
    effects = [e for e in result.get("effects", []) if e != "unexplained"]
    if effects:
        head = ("The gap is explained by <b>" + "</b> + <b>".join(_e(e) for e in effects)
                + "</b>.")
    elif result.get("partial_effects"):
        head = ("The gap is <b>unexplained</b>: "
                + ", ".join(_e(e) for e in result["partial_effects"])
                + " explain part of it only (the held-out gap left is above the limit).")
    elif not result.get("significant_gap", True):
        head = "No significant gap between the model and the runs: no effect is needed."
    else:
        head = "The gap is <b>unexplained</b>: no effect of the library shrinks it enough."
    parts = [f"<p>{head}</p>"] + [f"<p><b>{_e(_cap(line))}</b></p>"
                                  for line in fault_lines(result)]
    parts.append(f"<p>{_e(_cap(where_line(result)))}.</p>")
    for name, details in effect_lines(result, max_channels=20):
        items = "".join(f"<li>{_e(d)}</li>" for d in details)
        parts.append(f'<div class="effect"><b>{_e(name)}</b><ul>{items}</ul></div>')
    parts.append(f"<p>{_e(_cap(how_far_line(result)))} (rms of the complex log ratio "
                 "measured/model over channels and runs, net of the measurement noise; "
                 "each run's 'after' from a fit that did not see its condition).</p>")
    return '<div class="verdict">' + "".join(parts) + "</div>"


def _gap_table(result):
    before = result.get("gap_before") or {}
    after = result.get("gap_after") or {}
    chans = [c for c in before if c != "overall"]
    chans.sort(key=lambda c: -float(before.get(c, 0.0)))
    rows = ['<tr><th class="name">channel</th><th class="name">name</th>'
            "<th>gap before</th><th>gap after (held out)</th><th>change</th></tr>"]

    def row(name, words, b, a, cls=""):
        ch = "" if a is None or b is None else f"{a - b:+.3f}"
        kind = "" if not ch else ("better" if a < b else "worse" if a > b else "")
        a_text = "" if a is None else f"{a:.3f}"
        return (f'<tr class="{cls}"><td class="name">{_e(name)}</td>'
                f'<td class="name">{_e(words)}</td><td>{b:.3f}</td><td>{a_text}</td>'
                f'<td class="{kind}">{ch}</td></tr>')

    for c in chans:
        rows.append(row(c, CHANNEL_LABELS.get(c, c), float(before[c]),
                        None if c not in after else float(after[c])))
    if "overall" in before:
        rows.append(row("overall", "all channels", float(before["overall"]),
                        None if "overall" not in after else float(after["overall"]),
                        "overall"))
    unc = result.get("uncertainty") or {}
    note = ""
    if unc.get("gap_before_90") and unc.get("gap_after_90"):
        b, a = unc["gap_before_90"], unc["gap_after_90"]
        note = (f'<p class="note">Overall, 90 % intervals (bootstrap over runs): before '
                f"{b[0]:.3f}-{b[1]:.3f}, after {a[0]:.3f}-{a[1]:.3f}. The gap of a channel "
                "is the rms over the runs of |ln(measured/model)| of its order-1 phasor "
                "(and the order-2 difference), less what the measurement noise alone "
                "gives: 0.1 is about a 10 % amplitude or 6 deg phase difference.</p>")
    return "<table>" + "".join(rows) + "</table>" + note


def _figures(figures):
    if not figures:
        return "<p>No figure (no channel with a measured order-1 phasor).</p>"
    items = []
    for f in figures:
        alt = _e(f["description"])
        items.append(f'<figure><img src="{_png_data_uri(f["path"])}" alt="{alt}">'
                     f"<figcaption>{alt}.</figcaption></figure>")
    return ('<p class="note">Measured as markers (90 % bars; one shape per excitation), the '
            "nominal model and the model with the selected effects as lines. Where the runs "
            "differ in excitation the response is per gram of wheel weight (or per N of "
            "shaker force); the SW angular acceleration of road/shop runs is shown at a "
            "stated weight against the 400 deg/s^2 line. Phases relative to the "
            'excitation.</p><div class="figs">' + "".join(items) + "</div>")


def _suggested(result):
    runs = result.get("suggested_runs")
    if runs is None:
        return ("<p>None requested (<code>nibble-drake diagnose RUNS... --suggest N</code> "
                "proposes the runs that best settle what these runs leave open).</p>")
    if not runs:
        return "<p>None: no run of the test plan separates the open candidates further.</p>"
    rows = ['<tr><th class="name">run (synth-measured --runs grammar)</th>'
            '<th class="name">separates</th><th>expected separation (noise units)</th></tr>']
    for r in runs:
        sep = r.get("separates", "")
        if isinstance(sep, (list, tuple)):
            sep = " vs ".join(" + ".join(s) if isinstance(s, (list, tuple)) else str(s)
                              for s in sep)
        value = r.get("expected_separation")
        value = f"{value:.3g}" if isinstance(value, (int, float)) else _e(value)
        rows.append(f'<tr><td class="name"><code>{_e(r.get("spec", ""))}</code></td>'
                    f'<td class="name">{_e(sep)}</td><td>{value}</td></tr>')
    gains = (result.get("suggestion_basis") or {}).get("suggested_channels") or []
    extra = "".join(f"<li>also log <code>{_e(g['channel'])}</code> on them: "
                    f"{_e(' vs '.join(g['separates']))} (summed confusion "
                    f"{g['confusion_without']:.2f} -> {g['confusion_with']:.2f})</li>"
                    for g in gains[:3])
    return "<table>" + "".join(rows) + "</table>" + (f"<ul>{extra}</ul>" if extra else "")


def _runs(result):
    names = result.get("runs") or []
    text = f"<p>{len(names)} runs used: {_e(', '.join(names))}.</p>"
    warnings = result.get("warnings") or []
    if warnings:
        text += "<ul>" + "".join(f"<li>{_e(w)}</li>" for w in warnings) + "</ul>"
    return text


def render_html(result, figures):
    """The page as a string (``figures``: ``[{"path", "description", ...}]`` of PNGs)."""
    body = {
        "verdict": ("Verdict", _verdict(result)),
        "gap-table": ("Gap per channel, before and after", _gap_table(result)),
        "figures": ("Figures", _figures(figures)),
        "suggested-runs": ("Suggested runs", _suggested(result)),
        "runs": ("Runs", _runs(result)),
    }
    sections = "".join(f'<section id="{sid}"><h2>{_e(body[sid][0])}</h2>{body[sid][1]}'
                       "</section>\n" for sid in SECTIONS)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<title>nibble-drake diagnosis</title>"
            f"<style>{_STYLE}</style></head><body>\n"
            "<h1>Diagnosis: the gap between the model and the measured runs</h1>\n"
            f"{sections}</body></html>\n")


def write_html(path, result, figures):
    """Write ``report.html`` (see :func:`render_html`); returns its path."""
    from nibble_drake.files import atomic_write_bytes

    path = Path(path)
    data = render_html(result, figures).encode("utf-8")
    atomic_write_bytes(path, lambda fh: fh.write(data))
    return path
