"""Order tracking, harmonic fits and PSDs on analytic signals."""

import math

import numpy as np
import pytest

from nibble_drake.analysis.signals import (
    band_rms,
    dominant_frequency,
    harmonic_fit,
    order_amplitudes,
    psd,
    settled,
)
from nibble_drake.errors import InputError

FS = 1000.0
WHEEL_HZ = 13.83  # 75 mph on the F-150 tire


def _time(duration=6.0, fs=FS):
    return np.arange(0.0, duration, 1.0 / fs)


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def test_orders_known_frequency_noise_free():
    t = _time()
    theta = 2 * math.pi * WHEEL_HZ * t
    # A start-up transient that the settle time must exclude.
    transient = 5.0 * np.exp(-t / 0.1) * np.cos(2 * math.pi * 3.1 * t)
    y = 0.4 + 2.5 * np.cos(theta + 0.7) + 0.8 * np.cos(2 * theta - 2.0) + transient
    fit = order_amplitudes(t, y, wheel_hz=WHEEL_HZ, settle_s=2.0)
    assert fit.method == "time" and fit.t_start >= 2.0
    assert fit.revolutions == math.floor((t[-1] - 2.0) * WHEEL_HZ + 1e-9) or \
        fit.revolutions == math.floor((t[-1] - fit.t_start) * WHEEL_HZ + 1e-6)
    assert fit[1].amplitude == pytest.approx(2.5, abs=1e-6)
    assert fit[2].amplitude == pytest.approx(0.8, abs=1e-6)
    assert abs(_wrap(fit[1].phase_rad - 0.7)) < 1e-6
    assert abs(_wrap(fit[2].phase_rad + 2.0)) < 1e-6
    assert fit[2].frequency_hz == pytest.approx(2 * WHEEL_HZ)
    assert fit.offset == pytest.approx(0.4, abs=1e-6)


def test_phase_convention_sine_is_minus_quarter_turn():
    t = _time(3.0)
    fit = order_amplitudes(t, np.sin(2 * math.pi * WHEEL_HZ * t), wheel_hz=WHEEL_HZ,
                           orders=(1,))
    assert fit[1].phase_rad == pytest.approx(-math.pi / 2, abs=1e-9)
    assert fit[1].phasor == pytest.approx(-1j, abs=1e-9)


def test_window_is_whole_revolutions_ending_at_record_end():
    t = _time(4.0)
    fit = order_amplitudes(t, np.cos(2 * math.pi * WHEEL_HZ * t), wheel_hz=WHEEL_HZ,
                           settle_s=1.0)
    span = fit.t_end - fit.t_start
    assert fit.t_end == pytest.approx(t[-1])
    # whole revolutions to within one sample
    assert abs(span * WHEEL_HZ - fit.revolutions) <= WHEEL_HZ / FS + 1e-9


def test_orders_with_noise_within_expected_bound():
    rng = np.random.default_rng(7)
    t = _time(20.0)
    sigma = 0.5
    y = 1.2 * np.cos(2 * math.pi * WHEEL_HZ * t + 0.3) + rng.normal(0, sigma, t.size)
    fit = order_amplitudes(t, y, wheel_hz=WHEEL_HZ, orders=(1, 2), settle_s=1.0)
    n = np.count_nonzero(t >= fit.t_start)
    se = sigma * math.sqrt(2.0 / n)  # std of each LS cos/sin coefficient
    assert abs(fit[1].amplitude - 1.2) < 5 * se
    assert abs(_wrap(fit[1].phase_rad - 0.3)) < 5 * se / 1.2
    # an absent order comes out at noise level (Rayleigh, mean se*sqrt(pi/2))
    assert fit[2].amplitude < 5 * se
    assert fit.residual_rms == pytest.approx(sigma, rel=0.05)


def _jittery_angle(t, rel_jitter=0.06):
    """Wheel angle with a slowly varying speed (trapz-integrated, exact enough)."""
    w = 2 * math.pi * WHEEL_HZ * (1 + rel_jitter * np.sin(2 * math.pi * 0.37 * t)
                                  + 0.5 * rel_jitter * np.sin(2 * math.pi * 1.1 * t + 1))
    theta = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t))])
    return theta + 0.25  # the angle signal's zero is not at t = 0


def test_angle_domain_tracking_handles_speed_jitter():
    t = _time(8.0, fs=2000.0)
    theta = _jittery_angle(t)
    y = 3.0 * np.cos(theta - 1.0) + 0.9 * np.cos(2 * theta + 2.5) - 0.2
    tracked = order_amplitudes(t, y, wheel_angle=theta, settle_s=0.5)
    assert tracked.method == "angle"
    assert tracked[1].amplitude == pytest.approx(3.0, abs=1e-6)
    assert tracked[2].amplitude == pytest.approx(0.9, abs=1e-6)
    assert abs(_wrap(tracked[1].phase_rad + 1.0)) < 1e-6
    assert abs(_wrap(tracked[2].phase_rad - 2.5)) < 1e-6
    assert tracked.wheel_hz == pytest.approx(WHEEL_HZ, rel=0.02)
    # The fixed-frequency fit smears the jittery orders badly.
    fixed = order_amplitudes(t, y, wheel_hz=WHEEL_HZ, settle_s=0.5)
    assert abs(fixed[1].amplitude - 3.0) > 0.5


def test_angle_domain_reverse_rotation_and_default_resolution():
    t = _time(4.0)
    theta = -2 * math.pi * WHEEL_HZ * t  # wheel spinning backwards
    y = np.cos(theta + 0.4)
    fit = order_amplitudes(t, y, wheel_angle=theta, orders=(1,))
    assert fit[1].amplitude == pytest.approx(1.0, abs=1e-5)
    assert abs(_wrap(fit[1].phase_rad - 0.4)) < 1e-5
    assert fit.wheel_hz == pytest.approx(WHEEL_HZ, rel=1e-9)


def test_angle_and_time_methods_agree_at_constant_speed():
    rng = np.random.default_rng(3)
    t = _time(5.0)
    theta = 2 * math.pi * WHEEL_HZ * t
    y = 0.7 * np.cos(theta + 1.9) + 0.05 * rng.normal(size=t.size)
    a = order_amplitudes(t, y, wheel_angle=theta, settle_s=1.0)
    b = order_amplitudes(t, y, wheel_hz=WHEEL_HZ, settle_s=1.0)
    assert a[1].amplitude == pytest.approx(b[1].amplitude, abs=5e-3)
    assert abs(_wrap(a[1].phase_rad - b[1].phase_rad)) < 5e-3


def test_harmonic_fit_recovers_sine_and_ignores_other_harmonics():
    t = _time(5.0)
    f = 14.2
    y = 1.5 * np.cos(2 * math.pi * f * t - 0.9) + 0.3 * np.cos(2 * math.pi * 3 * f * t) + 2.0
    fit = harmonic_fit(t, y, f, settle_s=0.5)
    # Whole periods to within one sample: leakage of the 3rd harmonic is tiny.
    assert fit.amplitude == pytest.approx(1.5, abs=1e-4)
    assert fit.periods == math.floor((t[-1] - t[t >= 0.5][0]) * f + 1e-9)
    assert fit.residual_rms == pytest.approx(0.3 / math.sqrt(2), rel=1e-3)
    joint = harmonic_fit(t, y, f, settle_s=0.5, harmonics=3)
    assert joint.amplitude == pytest.approx(1.5, abs=1e-6)
    assert abs(_wrap(joint.phase_rad + 0.9)) < 1e-6
    assert joint.offset == pytest.approx(2.0, abs=1e-6)
    assert joint.residual_rms < 1e-9


def test_psd_parseval_and_band_rms():
    rng = np.random.default_rng(11)
    t = _time(60.0)
    y = rng.normal(0, 0.8, t.size) + 2.0 * np.sin(2 * math.pi * 14.0 * t) + 5.0
    f, pxx = psd(t, y)
    assert f[1] - f[0] == pytest.approx(0.25)
    assert np.sum(pxx) * (f[1] - f[0]) == pytest.approx(np.var(y), rel=0.02)
    # A tone in its band: amplitude / sqrt(2); the white noise adds sigma^2 * B.
    tone = band_rms(t, 2.0 * np.sin(2 * math.pi * 14.0 * t), low_hz=12, high_hz=16)
    assert tone == pytest.approx(2.0 / math.sqrt(2), rel=0.02)
    noise = band_rms(t, rng.normal(0, 0.8, t.size), low_hz=100, high_hz=200)
    assert noise == pytest.approx(0.8 * math.sqrt(100 / 500), rel=0.05)


def test_psd_resolution_option():
    t = _time(20.0)
    f, _ = psd(t, np.sin(2 * math.pi * 10 * t), resolution_hz=0.5)
    assert f[1] - f[0] == pytest.approx(0.5)
    f, _ = psd(t[:500], np.sin(2 * math.pi * 10 * t[:500]), resolution_hz=0.1)
    assert f[1] - f[0] == pytest.approx(FS / 500)  # limited by the record


def test_psd_of_jittery_time_stamps_is_resampled():
    rng = np.random.default_rng(2)
    t = _time(40.0) + rng.uniform(-0.2e-3, 0.2e-3, 40000)  # +-20% of a sample interval
    y = 2.0 * np.sin(2 * math.pi * 14.0 * t)
    assert band_rms(t, y, low_hz=12, high_hz=16) == pytest.approx(math.sqrt(2), rel=1e-3)
    assert dominant_frequency(t, y) == pytest.approx(14.0, abs=0.01)


@pytest.mark.parametrize("f0", [12.0, 13.1, 13.37, 15.9])
def test_dominant_frequency_between_bins(f0):
    rng = np.random.default_rng(1)
    t = _time(20.0)
    y = np.sin(2 * math.pi * f0 * t) + 0.3 * np.sin(2 * math.pi * 31 * t) \
        + 0.01 * rng.normal(size=t.size)
    found = dominant_frequency(t, y, low_hz=5, high_hz=25)
    assert abs(found - f0) < 0.05 * 0.25


@pytest.mark.parametrize("call", [
    lambda t, y: order_amplitudes(t, y),  # neither wheel_hz nor wheel_angle
    lambda t, y: order_amplitudes(t, y, wheel_hz=10, wheel_angle=t),
    lambda t, y: order_amplitudes(t, y, wheel_hz=-1),
    lambda t, y: order_amplitudes(t, y, wheel_hz=0.01),  # < one revolution
    lambda t, y: order_amplitudes(t, y, wheel_hz=10, orders=(0,)),
    lambda t, y: order_amplitudes(t, y, wheel_angle=np.sin(t)),  # not monotonic
    lambda t, y: order_amplitudes(t, y, wheel_hz=10, settle_s=100),
    lambda t, y: harmonic_fit(t, y, float("nan")),
    lambda t, y: harmonic_fit(t, y, 10, harmonics=0),
    lambda t, y: harmonic_fit(t[::-1], y, 10),
    lambda t, y: harmonic_fit(t, np.where(t > 1, np.nan, y), 10),
    lambda t, y: harmonic_fit(t, y[:-1], 10),
    lambda t, y: psd(t, y, resolution_hz=0),
    lambda t, y: band_rms(t, y, low_hz=30, high_hz=20),
    lambda t, y: settled(t, y, -1.0),
])
def test_bad_inputs_raise_input_error(call):
    t = _time(2.0)
    with pytest.raises(InputError):
        call(t, np.cos(2 * math.pi * 10 * t))


def test_beat_of_two_close_tones_frequency_and_envelope():
    """Two wheels' first orders 0.082 Hz apart (issue 29's drifting axle): the beat
    frequency from the squared Hilbert envelope, the envelope between |A - B| and A + B."""
    from nibble_drake.analysis.signals import beat

    t = np.arange(0.0, 27.0, 1e-3)
    f1, f2 = 13.9708, 14.0529
    y = (1053.0 * np.cos(2 * np.pi * f1 * t + 0.3) + 934.0 * np.cos(2 * np.pi * f2 * t + 3.1)
         + 20.0 * np.cos(2 * np.pi * 2 * f1 * t) + 3.0 * np.cos(2 * np.pi * 4.0 * t))
    b = beat(t, y, center_hz=0.5 * (f1 + f2), settle_s=1.0)
    assert b.frequency_hz == pytest.approx(f2 - f1, rel=1e-3)
    assert b.periods > 1.9
    assert b.maximum == pytest.approx(1053.0 + 934.0, rel=2e-3)
    assert b.minimum == pytest.approx(1053.0 - 934.0, rel=2e-2)
    assert b.fit_maximum == pytest.approx(1987.0, rel=1e-3)
    # a single tone has no beat: the envelope is flat
    flat = beat(t, 5.0 * np.cos(2 * np.pi * f1 * t), center_hz=f1, settle_s=1.0)
    assert flat.maximum - flat.minimum < 1e-3 * flat.maximum


def test_two_reference_orders_separate_two_wheels_on_one_channel():
    """A synthetic beat: each wheel's order 1 at its own angle, plus order 2 of the left and
    noise; windows of 12 s (one beat period at 0.082 Hz) recover both phasors."""
    from nibble_drake.analysis.signals import two_reference_orders

    rng = np.random.default_rng(3)
    t = np.arange(0.0, 36.0, 1e-3)
    f_l, f_r = 13.9708, 14.0529
    th_l = 2 * np.pi * f_l * t + 0.01 * np.sin(0.7 * t)  # a measured angle, slight jitter
    th_r = 2 * np.pi * f_r * t + 1.0
    a_l, a_r = 10.0 * np.exp(0.4j), 7.0 * np.exp(-2.0j)
    y = (np.real(a_l * np.exp(1j * th_l)) + np.real(a_r * np.exp(1j * th_r))
         + 0.5 * np.cos(2 * th_l) + 0.05 * rng.standard_normal(t.size))
    fit = two_reference_orders(t, y, th_l, th_r, window_s=12.0)
    assert fit.time_s.size == 4  # 12 s windows every 6 s over 36 s
    assert np.allclose(fit.left, a_l, atol=0.01) and np.allclose(fit.right, a_r, atol=0.01)
    assert np.all(fit.condition < 10)
    # a short window against the beat period cannot tell the two apart: says so
    short = two_reference_orders(t, y, th_l, th_r, window_s=0.5)
    assert np.max(short.condition) > 10 * np.max(fit.condition)
    with pytest.raises(InputError, match="window_s"):
        two_reference_orders(t, y, th_l, th_r, window_s=100.0)
