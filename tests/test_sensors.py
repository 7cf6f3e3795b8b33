"""Sensor models (App. D): Butterworth low passes, gains, Drake vs offline."""

import dataclasses as dc
import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Sine
from scipy import signal as sps

from nibble_drake.analysis.signals import harmonic_fit, psd
from nibble_drake.errors import InputError
from nibble_drake.params import SensorParams
from nibble_drake.systems.sensors import (
    CHANNEL_SENSORS,
    SENSOR_KINDS,
    AddSensor,
    apply_sensor,
    butterworth_state_space,
    correct_harmonic,
    frequency_response,
    sensor_model,
)

FILTERED = {"accelerometer": 2, "sw_accelerometer": 2, "rate_gyro": 3, "strain_gauge": 2}


@pytest.mark.parametrize("kind", SENSOR_KINDS)
def test_dc_gain_and_minus_3db_at_bandwidth(kind):
    h = frequency_response(kind, None, [0.0, 50.0])
    assert abs(h[0]) == pytest.approx(1.0, abs=1e-12)
    if kind in FILTERED:
        assert 20 * math.log10(abs(h[1])) == pytest.approx(-3.0103, abs=1e-3)
    else:
        assert abs(h[1]) == pytest.approx(1.0)


@pytest.mark.parametrize("kind,order", sorted(FILTERED.items()))
def test_rolloff_matches_order(kind, order):
    h = frequency_response(kind, None, [1000.0, 10000.0])
    slope_db_per_decade = 20 * math.log10(abs(h[1]) / abs(h[0]))
    assert slope_db_per_decade == pytest.approx(-20 * order, abs=0.01)
    # phase at the cut-off of a Butterworth of order N is -N * 45 degrees
    ph = np.angle(frequency_response(kind, None, [50.0])[0], deg=True)
    assert (ph - (-45 * order) + 180) % 360 - 180 == pytest.approx(0, abs=1e-9)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_cascade_equals_scipy_butterworth(order):
    A, B, C, D = butterworth_state_space(order, 50.0)
    wc = 2 * math.pi * 50.0
    num, den = sps.butter(order, wc, btype="low", analog=True)
    w = 2 * math.pi * np.array([0.0, 5.0, 20.0, 50.0, 77.0, 300.0])
    _, ref = sps.freqs(num, den, w)
    ours = np.array([(C @ np.linalg.solve(1j * wi * np.eye(order) - A, B))[0, 0] + D[0, 0]
                     for wi in w])
    np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=1e-14)


def test_strain_gauge_gain_and_params_used():
    p = dc.replace(SensorParams(), strain_gauge_gain=0.5, bandwidth_hz=40.0,
                   gyro_filter_order=1)
    assert abs(frequency_response("strain_gauge", p, [0.0])[0]) == pytest.approx(0.5)
    h = frequency_response("rate_gyro", p, [40.0])[0]
    assert abs(h) == pytest.approx(1 / math.sqrt(2))
    assert np.angle(h, deg=True) == pytest.approx(-45.0)
    assert sensor_model("strain_gauge", p) == (2, 40.0, 0.5, p.force_noise_rms)


def test_every_channel_has_a_sensor_kind():
    from nibble_drake.analysis.gap.io.runs import CHANNELS

    assert set(CHANNEL_SENSORS) == set(CHANNELS)
    assert set(CHANNEL_SENSORS.values()) <= set(SENSOR_KINDS)


def _simulate_drake(kind, f_hz, amp, phase, t_end, dt, offset=0.0):
    builder = DiagramBuilder()
    src = builder.AddSystem(Sine(amp, 2 * math.pi * f_hz, phase, 1))
    sensor = AddSensor(builder, kind, None, f"{kind}_sensor", offset=offset)
    builder.Connect(src.get_output_port(0), sensor.GetInputPort("measurand"))
    log = LogVectorOutput(sensor.GetOutputPort("measurement"), builder, publish_period=dt)
    diagram = builder.Build()
    sim = Simulator(diagram)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-10,
                                         max_step_size=1e-3), sim)
    sim.AdvanceTo(t_end)
    data = log.FindLog(sim.get_context())
    return diagram, sensor, data.sample_times(), data.data()[0]


@pytest.mark.parametrize("kind", ["rate_gyro", "strain_gauge", "load_cell"])
def test_drake_system_equals_offline_filter(kind):
    dt = 2e-4
    diagram, sensor, t, y_drake = _simulate_drake(kind, 15.0, 2.0, 0.3, 0.6, dt, offset=0.1)
    u = 2.0 * np.sin(2 * math.pi * 15.0 * t + 0.3)
    y_off = apply_sensor(t, u, kind, None, offset=0.1, initial="zero")
    np.testing.assert_allclose(y_drake, y_off, atol=1e-6)
    assert sensor.get_name() == f"{kind}_sensor"
    assert sensor.HasDirectFeedthrough(0, 0) == (kind not in FILTERED)


def test_steady_state_amplitude_matches_frequency_response():
    t = np.arange(0.0, 3.0, 1e-3)
    f = 14.0
    out = apply_sensor(t, np.cos(2 * math.pi * f * t), "rate_gyro")
    fit = harmonic_fit(t, out, f, settle_s=1.0)
    h = frequency_response("rate_gyro", None, [f])[0]
    assert fit.amplitude == pytest.approx(abs(h), rel=1e-6)
    assert fit.phase_rad == pytest.approx(np.angle(h), abs=1e-6)


@pytest.mark.parametrize("kind", ["accelerometer", "rate_gyro", "strain_gauge"])
def test_correcting_a_measured_harmonic_recovers_the_measurand(kind):
    t = np.arange(0.0, 4.0, 1e-3)
    f, amp, phase = 15.5, 3.0, 0.4
    measured = apply_sensor(t, amp * np.cos(2 * math.pi * f * t + phase), kind)
    fit = harmonic_fit(t, measured, f, settle_s=1.0)
    assert abs(fit.amplitude - amp) > 1e-3  # the sensor does change it
    true = correct_harmonic(fit.harmonic, kind)
    assert true.amplitude == pytest.approx(amp, rel=1e-6)
    assert true.phase_rad == pytest.approx(phase, abs=1e-6)


@pytest.mark.parametrize("kind", ["accelerometer", "rate_gyro"])
def test_filtered_white_noise_psd_follows_response_squared(kind):
    # Two paths: the time-domain filter + Welch PSD vs |H|^2 times the flat input PSD.
    fs = 1000.0
    t = np.arange(0.0, 100.0, 1 / fs)
    x = np.random.default_rng(5).normal(size=t.size)  # one-sided PSD 2/fs
    f, pxx = psd(t, apply_sensor(t, x, kind), settle_s=0.5)
    for fc in (10.0, 50.0, 100.0):
        band = (f >= fc - 2.5) & (f <= fc + 2.5)
        expected = np.mean(np.abs(frequency_response(kind, None, f[band])) ** 2) * 2 / fs
        assert np.mean(pxx[band]) == pytest.approx(expected, rel=0.1)  # ~3 sigma
    # far above the cut-off the roll-off order shows: 40 or 60 dB per decade
    band = (f >= 150) & (f <= 200)
    assert np.mean(pxx[band]) < 0.05 * 2 / fs


def test_offline_noise_offset_and_steady_start():
    t = np.arange(0.0, 20.0, 1e-3)
    y = np.full(t.size, 3.0)
    out = apply_sensor(t, y, "accelerometer", None, np.random.default_rng(0), offset=0.2)
    assert np.mean(out) == pytest.approx(3.2, abs=5e-3)
    assert np.std(out) == pytest.approx(SensorParams().accel_noise_rms, rel=0.03)
    clean = apply_sensor(t, y, "accelerometer")  # steady start: no transient
    np.testing.assert_allclose(clean, 3.0, atol=1e-12)
    zero = apply_sensor(t, y, "accelerometer", initial="zero")
    assert zero[0] == pytest.approx(0.0) and zero[-1] == pytest.approx(3.0)


def test_autodiff_and_symbolic_conversion():
    builder = DiagramBuilder()
    for kind in SENSOR_KINDS:
        AddSensor(builder, kind, None, kind)
    diagram = builder.Build()
    ad = diagram.ToAutoDiffXd()
    assert ad.num_continuous_states() == 2 + 2 + 3 + 2
    ctx = ad.CreateDefaultContext()
    for kind in SENSOR_KINDS:
        sub = ad.GetSubsystemByName(kind)
        sub.GetInputPort("measurand").FixValue(ad.GetMutableSubsystemContext(sub, ctx),
                                               [AutoDiffXd(1.0, [1.0])])
    deriv = ad.EvalTimeDerivatives(ctx).CopyToVector()
    assert all(isinstance(d, AutoDiffXd) for d in deriv)
    diagram.ToSymbolic()


@pytest.mark.parametrize("bad", [
    lambda: frequency_response("thermometer", None, [1.0]),
    lambda: frequency_response("rate_gyro", None, [-1.0]),
    lambda: apply_sensor([0, 1, 3], [1, 2, 3], "rate_gyro"),
    lambda: apply_sensor([0, 1], [1, 2, 3], "rate_gyro"),
    lambda: apply_sensor([0, 1, 2], [1, np.nan, 3], "rate_gyro"),
    lambda: apply_sensor([0, 1, 2], [1, 2, 3], "rate_gyro", initial="warm"),
])
def test_bad_sensor_inputs(bad):
    with pytest.raises(InputError):
        bad()
