"""Tire populations: deterministic draws, analytic exceedance fraction, plots."""

import math

import numpy as np
import pytest
from scipy.stats import norm

from nibble_drake.analysis.studies import standin_cases
from nibble_drake.analysis.studies.population import (
    draw_tires,
    plot_distribution,
    population_cases,
    summarize,
)
from nibble_drake.analysis.studies.sweep import ProcessExecutor, SerialExecutor, Study, run_study
from nibble_drake.errors import InputError

SPEEDS = [float(s) for s in np.arange(60.0, 86.0, 1.0)]


def test_draws_are_seeded_nonnegative_and_have_the_asked_moments():
    a = draw_tires(4000, imbalance_mean_g=20.0, imbalance_sd_g=5.0, seed=3)
    assert a == draw_tires(4000, imbalance_mean_g=20.0, imbalance_sd_g=5.0, seed=3)
    g = np.array([t["imbalance_g"] for t in a])
    assert g.min() >= 0 and g.mean() == pytest.approx(20.0, abs=0.3)
    assert g.std() == pytest.approx(5.0, rel=0.05)
    b = draw_tires(10, imbalance_mean_g=1.0, imbalance_sd_g=2.0, runout_mean_m=3e-4,
                   runout_sd_m=1e-4)
    assert all(t["runout_m"] >= 0 and 0 <= t["runout_phase_rad"] < 2 * math.pi for t in b)
    with pytest.raises(InputError, match="--imbalance-sd-g"):
        draw_tires(10, imbalance_mean_g=1.0, imbalance_sd_g=-1.0)
    with pytest.raises(InputError, match="--n"):
        draw_tires(0, imbalance_mean_g=1.0, imbalance_sd_g=1.0)


def test_population_fraction_matches_truncated_normal(tmp_path):
    """Linear stand-in: peak = imbalance * G_max, so P(peak > thr) is a normal tail."""
    mu, sd, n = 20.0, 8.0, 1000
    tires = draw_tires(n, imbalance_mean_g=mu, imbalance_sd_g=sd, seed=11)
    study = Study("population", "nibble_drake.analysis.studies.standin_cases:two_dof_peak",
                  population_cases(tires), fixed={"speeds_mph": SPEEDS})
    pool = ProcessExecutor(2)
    try:
        out = run_study(study, pool)
    finally:
        pool.close()
    serial = run_study(study, SerialExecutor())
    assert out.results() == serial.results()
    peaks = [r["peak_a2_m_s2"] for r in out.results()]
    g_max = standin_cases.two_dof_peak(tire=0, imbalance_g=1.0, imbalance_phase_rad=0.0,
                                       speeds_mph=SPEEDS)["peak_a2_m_s2"]
    threshold = 28.0 * g_max  # imbalance above 28 g fails
    s = summarize(peaks, threshold)
    tail = norm.sf((28.0 - mu) / sd) / norm.sf(-mu / sd)
    sigma = math.sqrt(tail * (1 - tail) / n)
    assert s["n"] == n and abs(s["fraction_above_threshold"] - tail) < 4 * sigma
    lo, hi = s["fraction_above_threshold_ci95"]
    assert lo < s["fraction_above_threshold"] < hi and hi - lo < 0.05
    assert s["percentiles"]["p50"] == pytest.approx(
        g_max * np.median([t["imbalance_g"] for t in tires]), rel=1e-9)
    assert plot_distribution(peaks, threshold, tmp_path / "p.png").stat().st_size > 5000
    with pytest.raises(InputError, match="non-finite"):
        summarize([1.0, math.nan], 1.0)


def test_vehicle_speed_case_reuses_one_linearisation_per_speed_and_matches_order1():
    """The population's vehicle case on the cached linear model equals a fresh
    ``order1_response`` (its own linearisation and blocked forces), also with run-out,
    and a population of tires linearises once per speed."""
    from nibble_drake import units
    from nibble_drake.analysis.linear.vehicle import order1_response
    from nibble_drake.analysis.studies import vehicle_case
    from nibble_drake.analysis.studies.population import peak_over_speeds
    from nibble_drake.params import Nonuniformity
    from nibble_drake.vehicle import dump_vehicle, load_vehicle

    vehicle = load_vehicle()
    yaml = dump_vehicle(vehicle)
    vehicle_case.linear_model.cache_clear()
    for method in ("linear", "periodic"):
        for runout in (0.0, 4e-4):
            got = vehicle_case.speed_case(speed_mph=74.0, imbalance_g=12.0, vehicle_yaml=yaml,
                                          model="axle", method=method, imbalance_phase_rad=0.5,
                                          runout_m=runout, runout_phase_rad=1.1)
            nu = {"left": Nonuniformity(rim_mass=0.012, rim_angle=0.5, runout_amplitude=runout,
                                        runout_angle=1.1),
                  "right": Nonuniformity()}
            ref = order1_response(load_vehicle(data=yaml), model="axle", method=method,
                                  speed=units.mph_to_mps(74.0), nonuniformity=nu)
            for key in ("sw_accel_order1_dps2", "tie_rod_force_order1_N", "t1h_N", "r1h_N"):
                assert got[key] == pytest.approx(ref[key], rel=1e-9), (method, runout, key)
    assert vehicle_case.linear_model.cache_info().misses == 1
    speeds = [66.0, 74.0, 82.0]
    tires = draw_tires(6, imbalance_mean_g=10.0, imbalance_sd_g=5.0, seed=2)
    peaks = [peak_over_speeds(speed_case="nibble_drake.analysis.studies.vehicle_case:speed_case",
                              response="sw_accel_deg_s2", speeds_mph=speeds,
                              fixed={"vehicle_yaml": yaml, "model": "axle",
                                     "method": "periodic"}, **t)["peak"] for t in tires]
    assert vehicle_case.linear_model.cache_info().misses == 1 + 2  # 74 mph was cached
    # Heavier tires respond more (same speeds, monotone harmonic-balance response).
    order = np.argsort([t["imbalance_g"] for t in tires])
    assert np.all(np.diff(np.array(peaks)[order]) > 0)
