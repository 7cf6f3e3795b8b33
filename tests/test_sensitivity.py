"""Sensitivity machinery on analytic functions: variations, gradients, ranking, Sobol."""

import math

import numpy as np
import pytest

from nibble_drake.analysis.studies.sensitivity import (
    central_difference_gradient,
    finite_variations,
    rank,
    saltelli_sample,
    sobol_indices,
    sobol_study,
    study_runner,
    tornado_plot,
)
from nibble_drake.errors import InputError, SimulationError


def oscillator(params):
    """A 1-DOF forced oscillator's resonance: f_n (Hz), peak magnification, peak accel."""
    m, k, c = params["m"], params["k"], params["c"]
    wn = math.sqrt(k / m)
    zeta = c / (2 * math.sqrt(k * m))
    return {"fn_hz": wn / (2 * math.pi), "q": 1 / (2 * zeta),
            "peak_accel": params["f"] / m / (2 * zeta)}


BASE = {"m": 20.0, "k": 1.6e5, "c": 60.0, "f": 10.0}


def test_finite_variations_match_power_laws():
    """f_n ~ sqrt(k/m): +-10 % of k changes it by sqrt(1.1) - 1 and sqrt(0.9) - 1 exactly."""
    vs = finite_variations(oscillator, BASE, ["k", "m", "c"], 10.0)
    k = vs[0]
    lo, hi = k.change_pct("fn_hz")
    assert hi == pytest.approx(100 * (math.sqrt(1.1) - 1), rel=1e-12)
    assert lo == pytest.approx(100 * (math.sqrt(0.9) - 1), rel=1e-12)
    assert k.low_value == pytest.approx(0.9 * 1.6e5) and k.high_value == pytest.approx(1.76e5)
    # peak_accel = f / c * sqrt(k/m): elasticity wrt c is -1 to O(pct^2).
    assert vs[2].elasticity("peak_accel") == pytest.approx(-1 / (1 - 0.01), rel=1e-12)
    table = rank(vs, "fn_hz")
    assert [r["name"] for r in table][:2] in (["m", "k"], ["k", "m"])  # c does not move f_n
    assert table[-1]["name"] == "c" and table[-1]["swing"] == 0.0
    with pytest.raises(InputError, match="'z'"):
        finite_variations(oscillator, BASE, ["z"], 10.0)
    with pytest.raises(InputError, match="pct"):
        finite_variations(oscillator, BASE, ["k"], 150.0)


def test_central_difference_gradient_matches_analytic():
    g = central_difference_gradient(oscillator, BASE, ["k", "m", "c"])
    fn = oscillator(BASE)["fn_hz"]
    assert g["fn_hz"]["k"] == pytest.approx(fn / (2 * BASE["k"]), rel=1e-7)
    assert g["fn_hz"]["m"] == pytest.approx(-fn / (2 * BASE["m"]), rel=1e-7)
    assert g["peak_accel"]["c"] == pytest.approx(-oscillator(BASE)["peak_accel"] / BASE["c"],
                                                 rel=1e-7)


def test_tornado_plot_written(tmp_path):
    rows = rank(finite_variations(oscillator, BASE, ["k", "m", "c"], 10.0), "peak_accel")
    path = tornado_plot(rows, tmp_path / "tornado.png", response_label="peak accel (m/s^2)",
                        pct=10.0, base_response=oscillator(BASE)["peak_accel"])
    assert path.stat().st_size > 5000


def ishigami(x, a=7.0, b=0.1):
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices(a=7.0, b=0.1):
    pi = math.pi
    v1 = 0.5 * (1 + b * pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * pi**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def test_sobol_ishigami_matches_analytic_indices():
    n, bounds = 2**12, {f"x{i}": (-math.pi, math.pi) for i in range(1, 4)}
    names, x = saltelli_sample(bounds, n, seed=1)
    assert x.shape == (n * 5, 3) and names == ["x1", "x2", "x3"]
    idx = sobol_indices(ishigami(x), n, 3, seed=1)
    s1, st = ishigami_indices()
    assert np.max(np.abs(idx["S1"] - s1)) < 0.05
    assert np.max(np.abs(idx["ST"] - st)) < 0.05
    # The bootstrap intervals are honest: small, and covering the truth within 2x.
    assert np.all(idx["S1_ci"] < 0.05) and np.all(np.abs(idx["ST"] - st) < 2 * idx["ST_ci"]
                                                   + 0.01)


def test_sobol_study_on_dict_model_and_additive_truth():
    """y = 2 p + q on U(0,1)^2: S1 = ST = (4/5, 1/5), through the dict-in/dict-out path."""
    out = sobol_study(lambda p: {"y": 2 * p["p"] + p["q"] + 0 * p["fixed"]},
                      {"p": (0.0, 1.0), "q": (0.0, 1.0)}, 1024, base_params={"fixed": 3.0},
                      n_bootstrap=20)
    assert out["n_evaluations"] == 1024 * 4
    assert out["indices"]["p"]["S1"] == pytest.approx(0.8, abs=0.02)
    assert out["indices"]["q"]["ST"] == pytest.approx(0.2, abs=0.02)
    with pytest.raises(SimulationError, match="non-finite"):
        sobol_indices(np.full(4 * 8, np.nan), 8, 2)


def test_study_runner_gives_the_same_variations_as_direct_calls():
    runner = study_runner("nibble_drake.analysis.studies.standin_cases:oscillator_response",
                          fixed={"scale": 1.0})
    direct = finite_variations(oscillator, BASE, ["k", "c"], 5.0)
    via_study = finite_variations(None, BASE, ["k", "c"], 5.0, evaluate_many=runner)
    for d, s in zip(direct, via_study, strict=True):
        for key in d.base:
            for a, b in ((d.low, s.low), (d.high, s.high), (d.base, s.base)):
                assert a[key] == pytest.approx(b[key], rel=1e-14)


def resonance(speed, fn_mph=75.3, zeta=0.05):
    r = speed / fn_mph
    return 100.0 * r**2 / math.sqrt((1 - r**2) ** 2 + (2 * zeta * r) ** 2)


def test_speed_sweep_metrics_refine_the_peak_between_grid_points():
    from scipy.optimize import minimize_scalar

    from nibble_drake.analysis.studies.sensitivity import speed_sweep_metrics

    speeds = np.arange(60.0, 86.0, 1.0)
    values = [resonance(s) for s in speeds]
    m = speed_sweep_metrics(speeds, values, frequencies_hz=speeds * 0.184)
    true = minimize_scalar(lambda s: -resonance(s), bounds=(70, 80), method="bounded",
                           options={"xatol": 1e-9})
    assert not m["on_edge"]
    assert abs(m["critical_speed_mph"] - true.x) < 0.05  # the grid alone is 0.3 mph off
    assert m["peak"] == pytest.approx(-true.fun, rel=5e-3)
    assert m["resonance_frequency_hz"] == pytest.approx(0.184 * m["critical_speed_mph"])
    edge = speed_sweep_metrics(speeds[:10], values[:10])
    assert edge["on_edge"] and edge["critical_speed_mph"] == 69.0


def test_variations_by_vehicle_file_name():
    from nibble_drake.analysis.studies.vehicle_sensitivity import parameters as vehicle_parameters
    from nibble_drake.analysis.studies.vehicle_sensitivity import vehicle_with
    from nibble_drake.vehicle import get_parameter, load_vehicle

    truck = load_vehicle()
    base = vehicle_parameters(truck, ["steering.sw_inertia", "steering.torsion_bar_stiffness"])
    assert base["steering.sw_inertia"] == pytest.approx(0.06)

    def sw_mode_hz(params):
        v = vehicle_with(truck, params)
        k = get_parameter(v, "steering.torsion_bar_stiffness")
        return {"f_hz": math.sqrt(k / get_parameter(v, "steering.sw_inertia")) / (2 * math.pi)}

    vs = finite_variations(sw_mode_hz, base, list(base), 10.0)
    assert vs[0].change_pct("f_hz")[1] == pytest.approx(100 * (1 / math.sqrt(1.1) - 1))
    with pytest.raises(InputError, match="steering.sw_inertja"):
        vehicle_parameters(truck, ["steering.sw_inertja"])
