"""Harmonic balance against the time domain with the nonlinear (Iwan) friction on.

Slow (five 4 s time-domain runs of the corner, 6-15 min each on a shared machine): run
with ``pytest -m slow tests/test_vehicle_periodic_slow.py``. Measured once with the refit
Iwan element (docs/analysis.md, "The vehicle: ..."): time domain 101.6 / 923.9 / 1292.1 /
1719.3 / 1936.1 deg/s^2 at 60 / 70 / 75 / 80 / 85 mph; harmonic balance 101.8 / 935.4 /
1299.0 / 1725.5 / 1943.6 (within 1.2 %).
"""

import pytest

from nibble_drake import units
from nibble_drake.analysis.linear.vehicle import order1_response
from nibble_drake.analysis.time_domain.vehicle_run import simulate_vehicle
from nibble_drake.vehicle import load_vehicle


@pytest.mark.slow
@pytest.mark.parametrize("mph", [60.0, 70.0, 75.0, 80.0, 85.0])
def test_periodic_matches_time_domain_with_iwan_friction(mph):
    vehicle = load_vehicle()
    v = units.mph_to_mps(mph)
    per = order1_response(vehicle, model="corner", speed=v, method="periodic",
                          friction_model="iwan")
    run = simulate_vehicle(vehicle, model="corner", speed=v, friction="iwan", duration=4.0)
    s = run.summary
    assert per["sw_accel_order1_dps2"] == pytest.approx(s["sw_accel_order1_dps2"], rel=0.05)
    assert per["tie_rod_force_order1_N"] == pytest.approx(s["tie_rod_force_order1_N"],
                                                          rel=0.05)
    assert per["t1h_N"] == pytest.approx(s["t1h_N"], rel=0.05)
    # Speed is measured in benchmarks, not here (`python -m benchmarks.run --cases sweep`:
    # periodic vs time domain per case, target 20x, measured 101x with the compiled time
    # domain). The wall-time ratio this test asserted before (20x, first call including the
    # one-off linearisation) stopped holding when the time domain became 5x faster: 1.29 s
    # vs 8.2 s at 60 mph.
