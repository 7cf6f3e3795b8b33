"""The drifting axle's fast path (issue 29): the beat envelope of two wheels at their own
rates, against the locked axle's in-phase and opposed-phase responses and the superposition
of each wheel alone."""

import math

import numpy as np
import pytest

from nibble_drake.analysis.linear.vehicle import linearize_vehicle
from nibble_drake.analysis.linear.vehicle import response as vr
from nibble_drake.analysis.linear.vehicle.drifting import drifting_axle_envelope
from nibble_drake.errors import InputError
from nibble_drake.params import REFERENCE_PRESSURE
from nibble_drake.systems.tire import pressure as tp
from nibble_drake.vehicle import load_vehicle

SPEED = 33.528  # m/s, 75 mph


@pytest.fixture(scope="module")
def locked():
    v = load_vehicle()
    return v, linearize_vehicle(v, model="axle", speed=SPEED)


@pytest.fixture(scope="module")
def deflated():
    v = load_vehicle(data=f"tire: {{inflation_pressure: {{right: {0.7 * REFERENCE_PRESSURE}}}}}")
    return v, linearize_vehicle(v, model="axle", speed=SPEED)


@pytest.mark.parametrize("method", ["linear", "periodic"])
def test_locked_axle_envelope_is_the_in_phase_and_opposed_phase_response(locked, method):
    v, vlm = locked
    d = drifting_axle_envelope(v, speed=SPEED, method=method, vlm=vlm, phases=8)
    assert d.beat_hz == 0.0 and d.wheel_hz["left"] == d.wheel_hz["right"]
    for phase, angle in ((0.0, 0.0), (math.pi, math.pi)):
        u = (vr.imbalance_input(vlm, v, 28.0, side="left")
             + vr.imbalance_input(vlm, v, 28.0, angle_rad=angle, side="right"))
        ref = vr.order1(vlm, u, method=method)
        assert d.at(phase) == pytest.approx(abs(ref.sw_accel), rel=1e-6)
    # equal weights in phase nearly cancel on the rack; opposed they add (front_axle doc)
    assert d.at(0.0) < 0.05 * d.at(math.pi)
    assert d.maximum == pytest.approx(d.at(math.pi), rel=1e-12)


def test_drifting_axle_superposes_each_wheel_alone_at_its_own_rate(deflated):
    v, vlm = deflated
    d = drifting_axle_envelope(v, speed=SPEED, method="linear", vlm=vlm, phases=720)
    f_l, f_r = tp.wheel_hz(v, "left", SPEED), tp.wheel_hz(v, "right", SPEED)
    assert d.wheel_hz == {"left": f_l, "right": f_r}
    assert d.beat_hz == pytest.approx(f_r - f_l, rel=1e-12) and d.beat_hz > 0.05
    # each wheel alone, at its own wheel frequency, as the speed sweep's order1 gives it
    for side, f in (("left", f_l), ("right", f_r)):
        u = vr.imbalance_input(vlm, v, 28.0, side=side)
        ref = vr.order1(vlm, u, method="linear", frequency_hz=f)
        assert d.alone[side] == pytest.approx(ref.sw_accel, rel=1e-9)
    # ... and the right one's own rate matters (its FRF is steep near the steering mode)
    u = vr.imbalance_input(vlm, v, 28.0, side="right")
    at_left_rate = vr.order1(vlm, u, method="linear", frequency_hz=f_l).sw_accel
    assert abs(at_left_rate - d.alone["right"]) > 1e-3 * abs(d.alone["right"])
    # the envelope swings between the sum and the difference of the two alone
    a, b = abs(d.alone["left"]), abs(d.alone["right"])
    assert d.maximum == pytest.approx(a + b, rel=1e-4)
    assert d.minimum == pytest.approx(abs(a - b), rel=1e-2)
    assert np.all(d.sw_accel <= a + b + 1e-9) and np.all(d.sw_accel >= abs(a - b) - 1e-9)


def test_periodic_envelope_of_the_drifting_axle(deflated):
    v, vlm = deflated
    d = drifting_axle_envelope(v, speed=SPEED, vlm=vlm, phases=24)
    out = d.to_dict()
    assert out["method"] == "periodic" and out["friction"] == "iwan"
    assert out["beat_period_s"] == pytest.approx(1.0 / d.beat_hz)
    # opposed phases add, in-phase nearly cancel, as on the locked axle
    assert 0.0 <= d.minimum < 0.1 * d.maximum
    assert abs(d.phase_of_maximum - math.pi) < 0.3
    assert out["envelope_max_dps2"] == pytest.approx(math.degrees(d.maximum))


def test_bad_phase_count_is_refused(locked):
    v, vlm = locked
    with pytest.raises(InputError, match="phases"):
        drifting_axle_envelope(v, speed=SPEED, vlm=vlm, phases=2)


@pytest.mark.slow
def test_deflated_right_tire_beats_at_the_difference_frequency(capsys):
    """Issue 29's acceptance: the right tire at 70 % of nominal, 75 mph, 28 g on both rims at
    the same angle, the compiled time domain: the SW acceleration beats at the two wheels'
    difference frequency (within 2 % of what the two rolling radii give) and its envelope lies
    between the in-phase and opposed-phase responses of the locked axle from the fast path
    (within 5 % of the opposed-phase one). 17 s: the 2 s start-up and 1 s filter edges, then
    just over one 12.2 s beat period (the envelope's maximum at phi = pi and its minimum at
    phi = 2 pi both inside the window)."""
    import json
    import time

    from nibble_drake.cli import main

    start = time.perf_counter()
    assert main(["simulate", "--pressure-kpa-right", f"{0.7 * REFERENCE_PRESSURE / 1e3:.6f}",
                 "--speed-mph", "75", "--imbalance-g", "28", "--right-imbalance-g", "28",
                 "--duration-s", "17", "--json"]) == 0
    wall = time.perf_counter() - start
    s = json.loads(capsys.readouterr().out)
    v = load_vehicle(data=f"tire: {{inflation_pressure: {{right: {0.7 * REFERENCE_PRESSURE}}}}}")
    expected = tp.beat_hz(v, SPEED)
    assert s["beat_hz_expected"] == pytest.approx(expected, rel=1e-12)
    assert s["wheel_hz_right"] - s["wheel_hz_left"] == pytest.approx(expected, rel=1e-12)
    b, fast = s["beat"], s["drifting_axle"]
    assert b["periods"] >= 1.0
    assert b["frequency_hz"] == pytest.approx(expected, rel=0.02)
    top = fast["envelope_max_dps2"]
    assert b["envelope_max_dps2"] == pytest.approx(top, rel=0.05)
    assert abs(b["envelope_min_dps2"] - fast["envelope_min_dps2"]) < 0.05 * top
    assert fast["envelope_min_dps2"] < 0.1 * top  # in phase they nearly cancel
    print(f"\nbeat {b['frequency_hz']:.5f} Hz (expected {expected:.5f}); envelope "
          f"{b['envelope_min_dps2']:.1f}-{b['envelope_max_dps2']:.1f} deg/s^2, fast path "
          f"{fast['envelope_min_dps2']:.1f}-{top:.1f}; wall {wall:.0f} s")
