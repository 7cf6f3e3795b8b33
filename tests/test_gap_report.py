"""The diagnosis report a person reads: report.html's structure, the plain-text verdict, the
figure conventions (units, per unit excitation, the 400 deg/s^2 line, labels inside), the
parameter intervals; and the small things: simulate's ETA, modes by frequency with stable
indices, the mode page's caption and camera. The browser render is a slow test."""

import base64
import math
import re
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest

from nibble_drake.analysis.gap.checks.synth import synth_runs
from nibble_drake.analysis.gap.fit.diagnose import diagnose, diagnosis_of
from nibble_drake.analysis.gap.fit.features import run_features
from nibble_drake.analysis.gap.model.forward import ForwardModel
from nibble_drake.analysis.gap.report.figures import (
    channel_figure,
    excitation,
    normalised,
    write_report,
)
from nibble_drake.analysis.gap.report.html import SECTIONS, render_html
from nibble_drake.analysis.gap.report.verdict import parameter_label, parameter_text, verdict_lines
from nibble_drake.commands.gap import diagnose_text
from nibble_drake.vehicle import load_vehicle

RUNS = "road:56:28:0,road:62:20:120,road:66:28:0,road:70:20:120,road:74:28:0,road:78:20:120"
"""Six road runs, 28 g and 20 g alternating (as the default runs), for a quick diagnosis."""


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle(None)


@pytest.fixture(scope="module")
def stuck(vehicle):
    """The forward model with the friction stuck (linear: fast, seconds per diagnosis)."""
    return ForwardModel(vehicle, friction="stuck")


@pytest.fixture(scope="module")
def report(vehicle, stuck, tmp_path_factory):
    """A quick diagnosis of the thesis truth (gauge gain 2 + rack damping 6000 N s/m) on six
    road runs, its report written."""
    import nibble_drake.plotting as plotting

    runs, truth = synth_runs(effect="steering_dissipation+strain_gauge_gain", seed=7,
                             runs=RUNS, vehicle=vehicle, forward=stuck)
    diagnosis = diagnosis_of(runs, vehicle=vehicle, forward=stuck,
                             effects=["strain_gauge_gain", "steering_dissipation"])
    result = diagnosis.result
    out = tmp_path_factory.mktemp("report")
    plotting.CUT_LABELS.clear()
    result["report"] = write_report(out, diagnosis)
    cut = dict(plotting.CUT_LABELS)
    return {"result": result, "diagnosis": diagnosis, "out": out, "truth": truth, "cut": cut,
            "html": (out / "report.html").read_text()}


class _Page(HTMLParser):
    """Sections (id order), images (src, alt), every URL-carrying attribute, tags, text."""

    def __init__(self):
        super().__init__()
        self.sections, self.images, self.urls, self.tags = [], [], [], []
        self.text_of, self._current = {}, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append(tag)
        if tag == "section":
            self.sections.append(a.get("id"))
            self._current = a.get("id")
        if tag == "img":
            self.images.append((a.get("src", ""), a.get("alt", "")))
        for key in ("src", "href", "data", "poster", "action"):
            if key in a:
                self.urls.append(a[key])

    def handle_data(self, data):
        if self._current:
            self.text_of[self._current] = self.text_of.get(self._current, "") + data


def _parse(text):
    page = _Page()
    page.feed(text)
    return page


def test_report_html_has_its_sections_in_order_embedded_images_and_no_external_url(report):
    page = _parse(report["html"])
    assert page.sections == list(SECTIONS)
    plots = report["result"]["report"]["plots"]
    assert len(page.images) == len(plots) >= 8  # every figure embedded once
    for src, _ in page.images:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert all(u.startswith("data:") for u in page.urls), page.urls
    assert not re.search(r"(https?:)?//[a-z0-9.-]+\.[a-z]{2,}", report["html"].replace(
        "data:image/png;base64,", ""))  # no address anywhere (styles, text)
    assert not {"script", "link", "iframe", "object"} & set(page.tags)
    assert report["cut"] == {}  # no figure has a label cut at its edge


def test_report_figures_state_their_units_and_the_threshold(report):
    page = _parse(report["html"])
    alts = {alt.split(":")[0]: alt for _, alt in page.images}
    sw = alts["SW angular acceleration"]
    assert "(deg/s^2)" in sw and "at 28 g" in sw and "400 deg/s^2" in sw
    assert "speed (mph)" in sw
    assert "(N/g)" in alts["tie-rod force, left"]  # per gram: the runs differ in weight
    assert "(m/s^2/g)" in alts["rack acceleration"]
    assert "(deg/s/g)" in alts["SW angular rate"]
    assert "400 deg/s^2" not in alts["tie-rod force, left"]


def test_report_verdict_names_the_effect_its_interval_and_the_gap_table(report):
    r = report["result"]
    assert "strain_gauge_gain" in r["effects"]
    page = _parse(report["html"])
    verdict = page.text_of["verdict"]
    gain = r["parameters"]["strain_gauge_gain"]["gain"]
    lo, hi = r["uncertainty"]["parameters_90"]["strain_gauge_gain"]["gain"]
    assert lo <= gain <= hi and lo < hi
    assert "strain_gauge_gain" in verdict
    assert f"gain {gain:.4g} (90 %: {lo:.4g}-{hi:.4g})" in verdict
    assert f"{r['gap_before']['overall']:.3f}" in verdict
    assert f"{r['gap_after']['overall']:.3f}" in verdict
    table = page.text_of["gap-table"]
    for c in r["gap_before"]:
        if c != "overall":
            assert c in table and f"{r['gap_before'][c]:.3f}" in table
    assert "None requested" in page.text_of["suggested-runs"]


def test_the_parameter_interval_covers_the_fit_and_the_truth_without_nuisance(vehicle, stuck,
                                                                            report):
    """The 90 % interval contains the fitted value and lies inside the bounds; on runs
    without the synthesis' nominal-parameter scatter (sensor noise and the 1 % channel
    gain scatter only) it covers the truth and excludes a gain 10 % off (it is not the
    whole bound range)."""
    r = report["result"]
    for eff, params in r["parameters"].items():
        for p, v in params.items():
            lo, hi = r["uncertainty"]["parameters_90"][eff][p]
            assert lo <= v <= hi and lo < hi
    runs, truth = synth_runs(effect="strain_gauge_gain", seed=3, runs=RUNS, vehicle=vehicle,
                             forward=stuck, scatter=0.0)
    clean = diagnose(runs, vehicle=vehicle, forward=stuck, effects=["strain_gauge_gain"])
    assert clean["effects"] == ["strain_gauge_gain"]
    lo, hi = clean["uncertainty"]["parameters_90"]["strain_gauge_gain"]["gain"]
    assert lo <= truth["parameters"]["strain_gauge_gain"]["gain"] <= hi
    assert 1.8 < lo and hi < 2.2


def test_suggested_runs_are_rendered_when_present(report):
    result = dict(report["result"], suggested_runs=[
        {"spec": "road:65:L28@0+R28@180", "separates": ["steering_dissipation",
                                                        "driver_hands"],
         "expected_separation": 4.25},
        {"spec": "modal:13:100", "separates": "misalignment vs driver_hands",
         "expected_separation": 2.0}])
    page = _parse(render_html(result, []))
    text = page.text_of["suggested-runs"]
    assert "road:65:L28@0+R28@180" in text and "modal:13:100" in text
    assert "steering_dissipation vs driver_hands" in text and "4.25" in text
    assert "None requested" not in text


# --------------------------------------------------------------- plain-text verdict
def _two_effect_result():
    """A diagnosis result as the JSON has it (the thesis case's shape, hand-built)."""
    return {
        "effects": ["strain_gauge_gain", "steering_dissipation"], "partial_effects": [],
        "parameters": {"strain_gauge_gain": {"gain": 1.9668},
                       "steering_dissipation": {"rack_damping_Ns_per_m": 6182.7}},
        "uncertainty": {"shrink_fraction_90": [0.8322, 0.9126],
                        "parameters_90": {"strain_gauge_gain": {"gain": [1.961, 1.972]},
                                          "steering_dissipation": {
                                              "rack_damping_Ns_per_m": [6109.0, 6257.0]}}},
        "location": {"subsystem": "sensor", "channels": ["tie_rod_force_left"],
                     "speeds_mph": [50.0, 80.0],
                     "gaps": [
                         {"effect": "strain_gauge_gain", "subsystem": "sensor",
                          "channels": ["tie_rod_force_left", "tie_rod_force_right"],
                          "speeds_mph": [50.0, 65.0, 80.0], "all_speeds": True,
                          "peak_speed_mph": 50.0, "band_hz": [9.357, 14.872]},
                         {"effect": "steering_dissipation", "subsystem": "steering",
                          "channels": ["sw_angular_acceleration", "rack_acceleration"],
                          "speeds_mph": [52.5, 67.5, 74.0], "all_speeds": False,
                          "peak_speed_mph": 67.5, "band_hz": [9.767, 13.74],
                          "modal_band_hz": [11.0, 13.0]}]},
        "gap_before": {"overall": 0.29949}, "gap_after": {"overall": 0.03738},
        "shrink_fraction": 0.8752, "ranking": [], "significant_gap": True,
    }


def test_plain_text_verdict_gives_each_effect_its_values_intervals_and_place():
    text = "\n".join(diagnose_text(_two_effect_result()))
    assert "gain 1.967 (90 %: 1.961-1.972)" in text
    assert "rack damping 6183 N s/m (90 %: 6109-6257)" in text
    lines = text.splitlines()
    gauge = lines.index("  strain_gauge_gain (sensor)")
    damp = lines.index("  steering_dissipation (steering)")
    # each effect's own channels and speeds, under its own name
    assert "tie_rod_force_left, tie_rod_force_right at all speeds, 50-80 mph" in \
        "\n".join(lines[gauge:damp])
    own = "\n".join(lines[damp:])
    assert "sw_angular_acceleration, rack_acceleration at 52.5-74 mph, peak at 67.5 mph" in own
    assert "modal runs at 11-13 Hz" in own and "tie_rod_force_right" not in own
    assert "0.299 -> 0.037" in text and "shrink 0.88 (90 %: 0.83-0.91)" in text
    assert "location: sensor" not in text  # no one location line for all effects


def test_plain_text_verdict_of_a_real_diagnosis_lists_the_fitted_values(report):
    r = report["result"]
    text = "\n".join(verdict_lines(r))
    for eff in r["effects"]:
        for p, v in r["parameters"][eff].items():
            iv = r["uncertainty"]["parameters_90"][eff][p]
            assert parameter_text(p, v, iv) in text
            assert f"{v:.4g}" in text and f"{iv[0]:.4g}-{iv[1]:.4g}" in text


def test_parameter_units_come_from_the_names():
    assert parameter_label("rack_damping_Ns_per_m") == ("rack damping", "N s/m")
    assert parameter_label("toe_damping_N_per_radps") == ("toe damping", "N/(rad/s)")
    assert parameter_label("inertia_kgm2") == ("inertia", "kg m^2")
    assert parameter_label("frequency_hz") == ("frequency", "Hz")
    assert parameter_label("gain") == ("gain", "")


# ------------------------------------------------------- per unit excitation, figures
def test_per_gram_normalisation_makes_a_28_g_and_a_20_g_run_agree(vehicle, stuck):
    """Linear truth (friction stuck, no parameter scatter): a 28 g run at 0 deg and a 20 g
    run at 120 deg at one speed give the same per-gram phasor within noise, while their raw
    phasors differ by 28/20 and by the angle (negative control). The synthesis jitters each
    run's true speed by up to 0.4 mph, so each per-gram phasor is compared with the model's
    response to 1 g at 0 deg at that run's own (measured) wheel frequency."""
    from nibble_drake.analysis.gap.io.runs import Imbalance, Run
    from nibble_drake.analysis.gap.model.forward import PhaseReference
    from nibble_drake.units import MPH_TO_MPS

    runs, _ = synth_runs(effect="none", seed=2, runs="road:66:28:0,road:66:20:120",
                         vehicle=vehicle, forward=stuck, scatter=0.0)
    feats = [run_features(r, vehicle) for r in runs]
    exc = [excitation(f) for f in feats]
    assert [e.size for e in exc] == [28.0, 20.0]
    assert exc[1].phase_rad == pytest.approx(math.radians(120.0))
    one_gram = []
    for f in feats:
        speed = f.wheel_hz * 2 * math.pi * vehicle.tire.rolling_radius / MPH_TO_MPS
        meta = Run(name="1g", test="road", sample_rate_hz=1000.0, time=np.arange(2.0),
                   channels={}, speed_mph=speed, imbalance=[Imbalance("left", 1.0, 0.0)])
        one_gram.append(stuck.predict(meta, reference=PhaseReference(
            frequency_hz=f.wheel_hz, side="left", offset_rad=0.0)))
    for c in ("sw_angular_acceleration", "tie_rod_force_left", "rack_acceleration"):
        raw = [f.phasors[c][1] for f in feats]
        per = [normalised(p, e) / g[c][1] for p, e, g in zip(raw, exc, one_gram, strict=True)]
        noise = sum(f.noise[c][1] / e.size / abs(g[c][1])
                    for f, e, g in zip(feats, exc, one_gram, strict=True))
        assert abs(per[0] - per[1]) < 4 * noise + 0.002, c
        assert abs(per[0] - 1.0) < 0.05, c  # the per-gram value is the model's 1 g response
        assert abs(raw[0]) / abs(raw[1]) == pytest.approx(28 / 20, rel=0.05)
        assert abs(np.angle(raw[0] / raw[1])) > math.radians(60)  # the angles differ


def _fake_runs(sizes, unit="g"):
    from nibble_drake.analysis.gap.report.figures import Excitation

    return [Excitation(s, 0.0, unit) for s in sizes]


def test_channel_figure_conventions():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from nibble_drake.plotting import labels_outside

    x = [55.0, 60.0, 65.0, 70.0]
    exc = _fake_runs([28, 20, 28, 20])
    per_g = np.array([2.0, 4.0, 8.0, 6.0]) * np.pi / 180  # rad/s^2 per g
    meas = [p * e.size for p, e in zip(per_g, exc, strict=True)]
    fig, text = channel_figure("sw_angular_acceleration", x, exc, meas,
                               [("nominal model", meas)], modal=False)
    ax1, ax2 = fig.axes
    assert ax1.get_ylabel() == "amplitude at 28 g (deg/s^2)"
    assert ax2.get_ylabel() == "phase (deg)" and ax2.get_xlabel() == "speed (mph)"
    ys = [line.get_ydata() for line in ax1.get_lines()]
    assert any(np.allclose(y, 400.0) for y in ys)  # the threshold line
    # the model: one line per weight (28 g: runs 0, 2; 20 g: runs 1, 3), no markers, each
    # the per-gram response x 28 g (no zigzag between the weights)
    models = [ln for ln in ax1.get_lines() if ln.get_label().startswith("nominal model")]
    assert [ln.get_label() for ln in models] == ["nominal model, 28 g", "nominal model, 20 g"]
    for ln, runs in zip(models, ([0, 2], [1, 3]), strict=True):
        assert ln.get_linestyle() == "-" and ln.get_marker() in ("None", "", None)
        assert np.allclose(ln.get_xdata(), np.array(x)[runs])
        assert np.allclose(ln.get_ydata(), np.degrees(per_g[runs]) * 28)
    assert labels_outside(fig) == []
    plt.close(fig)
    fig, _ = channel_figure("tie_rod_force_left", x, exc, meas, [("nominal model", meas)],
                            modal=False)
    assert fig.axes[0].get_ylabel() == "amplitude per g (N/g)"
    assert not any(np.allclose(line.get_ydata(), 400.0) for line in fig.axes[0].get_lines())
    plt.close(fig)
    same = _fake_runs([100, 100, 100, 100], "N")
    fig, _ = channel_figure("sw_angular_acceleration", x, same, meas, [("m", meas)],
                            modal=True)
    assert fig.axes[0].get_ylabel() == "amplitude per N (deg/s^2/N)" or \
        fig.axes[0].get_ylabel() == "amplitude at 100 N (deg/s^2)"
    assert fig.axes[1].get_xlabel() == "shaker frequency (Hz)"
    assert not any(np.allclose(line.get_ydata(), 400.0) for line in fig.axes[0].get_lines())
    plt.close(fig)


def test_labels_outside_finds_a_cut_label():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from nibble_drake.plotting import labels_outside

    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot([0, 1], [0, 1])
    ax.set_ylabel("a label", fontsize=10)
    fig.tight_layout()
    assert labels_outside(fig) == []
    ax.set_ylabel("a label far too large for this figure (deg/s^2)", fontsize=30)
    assert "a label far too large for this figure (deg/s^2)" in labels_outside(fig)
    plt.close(fig)


def test_save_figure_records_a_cut_label(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import nibble_drake.plotting as plotting

    plotting.CUT_LABELS.clear()
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot([0, 1], [0, 1])
    ax.set_ylabel("fits (N)")
    plotting.save_figure(fig, tmp_path / "ok.png")
    assert plotting.CUT_LABELS == {} and (tmp_path / "ok.png").stat().st_size > 1000
    fig, ax = plt.subplots(figsize=(4, 3), layout="constrained")
    ax.plot([0, 1], [0, 1])
    fig.text(0.9, 0.5, "a text running off the right edge (m/s^2)")
    plotting.save_figure(fig, tmp_path / "cut.png")
    assert list(plotting.CUT_LABELS.values()) == [["a text running off the right edge (m/s^2)"]]
    plotting.CUT_LABELS.clear()


# -------------------------------------------------------------------- small things
def test_simulated_time_progress_gives_time_left():
    import io

    from nibble_drake.progress import SimulatedTimeProgress

    now = [0.0]
    out = io.StringIO()
    p = SimulatedTimeProgress(4.0, "simulate", stream=out, quiet=False, clock=lambda: now[0])
    now[0] = 6.0
    p(1.5)
    now[0] = 16.0
    p(4.0)
    lines = out.getvalue().splitlines()
    assert lines[0] == "simulate: 1.50 / 4 s simulated, 6.0 s elapsed, ~10 s left"
    assert lines[1].endswith("~0.0 s left")


def test_simulate_progress_lines_carry_an_eta(monkeypatch, capfd):
    """The command's own progress callback (the run itself replaced by a stand-in that
    advances 1 s of 2 and stops)."""
    import nibble_drake.analysis.time_domain.vehicle_run as vr
    from nibble_drake.cli import main

    class Stop(Exception):
        pass

    def fake(*args, progress=None, **kw):
        progress(1.0)
        progress(2.0)
        raise Stop()

    monkeypatch.setattr(vr, "simulate_vehicle", fake)
    monkeypatch.delenv("NIBBLE_DRAKE_QUIET", raising=False)
    code = main(["simulate", "--duration-s", "2", "--json"])
    err = capfd.readouterr().err  # (progress writes to the process's stderr)
    assert code == 1
    lines = [x for x in err.splitlines() if x.startswith("simulate: ")]
    assert lines[0].startswith("simulate: 1.00 / 2 s simulated") and "left" in lines[0]
    assert re.search(r"~[0-9.]+ s left", lines[0])


def test_modes_are_listed_by_frequency_with_stable_indices(tmp_path, capsys):
    import json

    from nibble_drake.cli import main

    assert main(["modes", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    modes = payload["modes"]
    stuck = [m["frequency_hz"] for m in payload["stuck_modes"]]
    assert stuck == sorted(stuck)
    freqs = [m["frequency_hz"] for m in modes]
    assert freqs == sorted(freqs)
    idx = [m["index"] for m in modes]
    assert sorted(idx) == list(range(len(modes)))
    by_index = sorted(modes, key=lambda m: m["index"])  # the index: undamped-frequency order
    und = [m["undamped_frequency_hz"] for m in by_index]
    assert und == sorted(und)
    assert idx != sorted(idx), "this vehicle has a heavily damped mode out of order"


def test_mode_page_says_which_mode_and_frames_the_model(tmp_path, capsys):
    import json

    from nibble_drake.analysis.linear.vehicle.animation import camera_framing
    from nibble_drake.cli import main

    assert main(["modes", "--json"]) == 0
    modes = json.loads(capsys.readouterr().out)["modes"]
    moved = next(m for k, m in enumerate(modes) if m["index"] != k and not m["is_penalty"])
    k = moved["index"]
    assert main(["modes", "--out", str(tmp_path), "--animate-mode", str(k), "--json"]) == 0
    capsys.readouterr()
    page = (tmp_path / f"mode_{k}.html").read_text()
    caption = f"mode {k}: {moved['frequency_hz']:.2f} Hz, damping ratio " \
              f"{moved['damping_ratio']:.3f}, {moved['label']}"
    import html as html_lib

    assert html_lib.escape(caption) in page
    # the camera: every point of the model inside the default 75-degree field of view
    pts = np.array([[0.3, -0.6, 0.3], [0.3, 0.6, 0.3], [-0.8, 0.4, 0.9], [0.0, 0.8, 0.0]])
    cam, target = camera_framing(pts)
    view = (target - cam) / np.linalg.norm(target - cam)
    for p in pts:
        d = (p - cam) / np.linalg.norm(p - cam)
        assert math.degrees(math.acos(np.clip(d @ view, -1, 1))) < 75.0 / 2
    assert np.linalg.norm(cam - target) < 6.0  # close, not the model small at the horizon


# ------------------------------------------------------------------ browser render
@pytest.mark.slow
@pytest.mark.skipif(shutil.which("chromium") is None, reason="chromium not installed")
def test_report_renders_in_headless_chromium(report, tmp_path):
    """The page renders in a real browser (headless Chromium) to a full-size screenshot."""
    shot = tmp_path / "report.png"
    subprocess.run(["chromium", "--headless", "--no-sandbox", "--disable-gpu",
                    "--hide-scrollbars", f"--screenshot={shot}", "--window-size=1200,3000",
                    (report["out"] / "report.html").as_uri()],
                   check=True, timeout=120, capture_output=True)
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image as mpimg

    img = mpimg.imread(shot)
    assert img.shape[0] == 3000 and img.shape[1] == 1200
    assert float(np.std(img[:1500])) > 0.05  # not a blank page: text and figures drawn


def test_report_of_a_nominal_truth_says_no_effect_is_needed(vehicle, stuck, tmp_path):
    """Negative control: a nominal truth gives a page and a text without any effect, its
    figures with the nominal model only."""
    runs, _ = synth_runs(effect="none", seed=5, runs=RUNS, vehicle=vehicle, forward=stuck)
    diagnosis = diagnosis_of(runs, vehicle=vehicle, forward=stuck,
                             effects=["strain_gauge_gain", "steering_dissipation"])
    result = diagnosis.result
    assert result["effects"] == ["unexplained"] and not result["parameters"]
    result["report"] = write_report(tmp_path, diagnosis)
    page = _parse((tmp_path / "report.html").read_text())
    assert page.sections == list(SECTIONS)
    verdict = page.text_of["verdict"]
    assert "no effect is needed" in verdict or "unexplained" in verdict
    assert "90 %:" not in verdict  # no parameter, no parameter interval
    assert all("effects:" not in alt for _, alt in page.images)
    text = "\n".join(diagnose_text(result))
    assert "location:" in text and "effects: " in text


def test_the_steering_rig_sweep_reports_each_frequency():
    """``steering_rig._run`` calls ``progress()`` once per frequency (the steering-rig and
    backbone commands' ETA counts these)."""
    from nibble_drake.diagrams import steering_rig as sr

    class FakeRig:
        def measure(self, f, force):
            return {"amplitude": np.ones(len(sr.CHANNELS)),
                    "phase_rad": np.zeros(len(sr.CHANNELS)), "settled": True}

    calls = []
    out = sr._run(FakeRig(), [13.0, 14.0, 15.0], 66.7, lambda: calls.append(1))
    assert len(calls) == 3 and out["frequencies_hz"].size == 3
