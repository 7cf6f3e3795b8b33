"""HSU force-variation source: loader, speed scaling, agreement with the tire model."""

import json
import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from nibble_drake.diagrams.hsu_rig import simulate_hsu
from nibble_drake.errors import InputError
from nibble_drake.params import Nonuniformity, TireParams
from nibble_drake.systems.force_variation import (
    ForceVariationSource,
    hsu_results_from_dict,
    load_hsu_results,
)

TIRE = TireParams()


def _harmonics(system, speed, radius=TIRE.rolling_radius, n=64):
    """Amplitude and phase of Fx, Fz order 1 and 2 from the source's output over a period."""
    ctx = system.CreateDefaultContext()
    system.GetInputPort("hub_state").FixValue(ctx, np.zeros(4))
    om = speed / radius
    ts = 2 * math.pi / om * np.arange(n) / n
    f = []
    for t in ts:
        ctx.SetTime(t)
        f.append(system.GetOutputPort("hub_force").Eval(ctx).copy())
    f = np.array(f).T
    out = {}
    for axis, name in ((0, "t"), (1, "r")):
        for h in (1, 2):
            c = 2 * np.mean(f[axis] * np.exp(-1j * h * om * ts))
            out[f"{name}{h}h"] = (abs(c), float(np.angle(c)))
    return f, out


def test_loader_reads_yaml_and_json_in_si(tmp_path):
    y = tmp_path / "hsu.yaml"
    y.write_text("reference_speed_kmh: 120\n"
                 "r1h: {amplitude_N: 40, phase_deg: 90, source: runout}\n"
                 "t1h: {amplitude_N: 25, source: imbalance}\n")
    r = load_hsu_results(y)
    assert r.reference_speed == pytest.approx(120 / 3.6)
    by = {(h.direction, h.order): h for h in r.harmonics}
    assert by[("radial", 1)].phase == pytest.approx(math.pi / 2)
    assert by[("tangential", 1)].source == "imbalance"
    assert by[("tangential", 1)].phase == 0.0
    j = tmp_path / "hsu.json"
    j.write_text(json.dumps({"reference_speed_mph": 60,
                             "t2h": {"amplitude_N": 5, "phase_deg": -30}}))
    r = load_hsu_results(j)
    assert r.reference_speed == pytest.approx(60 * 0.44704)
    assert r.harmonics[0].order == 2 and r.harmonics[0].source == "fixed"


@pytest.mark.parametrize("text,key", [
    ("r1h: {amplitude_N: 4}\n", "reference_speed"),
    ("reference_speed_kmh: 100\nreference_speed_mph: 60\n", "exactly one"),
    ("reference_speed_kmh: 100\nr3h: {amplitude_N: 4}\n", "r3h: unknown key"),
    ("reference_speed_kmh: 100\nr1h: {amplitude: 4}\n", "r1h.amplitude: unknown key"),
    ("reference_speed_kmh: 100\nr1h: {phase_deg: 4}\n", "r1h.amplitude_N: missing"),
    ("reference_speed_kmh: 100\nr1h: {amplitude_N: big}\n", "r1h.amplitude_N: expected a"),
    ("reference_speed_kmh: 100\nr1h: {amplitude_N: -1}\n", "r1h.amplitude_N: expected >= 0"),
    ("reference_speed_kmh: 100\nt1h: {amplitude_N: 1, source: magic}\n", "t1h.source"),
    ("reference_speed_kmh: 0\n", "reference_speed_kmh: expected a speed > 0"),
    ("reference_speed_kmh: 100\nr1h: 5\n", "r1h: expected a mapping"),
    ("- 1\n", "expected a mapping"),
    ("r1h: {amplitude_N: 1\n", "not valid YAML"),
])
def test_loader_errors_name_the_file_and_key(tmp_path, text, key):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(InputError) as e:
        load_hsu_results(f)
    msg = str(e.value)
    assert str(f) in msg and key in msg and "\n" not in msg
    with pytest.raises(InputError, match="cannot read"):
        load_hsu_results(tmp_path / "missing.yaml")


def test_source_reproduces_the_tire_rim_weight_at_another_speed():
    # Measure a 28 g rim weight on the HSU rig at 75 mph, feed the result to the source as
    # an "imbalance" harmonic, and compare with the tire model on the rig at 50 mph.
    nu = Nonuniformity(rim_mass=0.028, rim_angle=0.8)
    v_ref, v = 75 * 0.44704, 50 * 0.44704
    ref = simulate_hsu(tire=TIRE, nonuniformity=nu, speed=v_ref, static_load=0.0)
    hsu = hsu_results_from_dict({
        "reference_speed_mps": v_ref,
        "t1h": {"amplitude_N": ref.t1h, "phase_deg": math.degrees(ref.t1h_phase),
                "source": "imbalance"},
        "r1h": {"amplitude_N": ref.r1h, "phase_deg": math.degrees(ref.r1h_phase),
                "source": "imbalance"}})
    src = ForceVariationSource(hsu=hsu, speed=v, rolling_radius=TIRE.rolling_radius)
    _, h = _harmonics(src, v)
    at = simulate_hsu(tire=TIRE, nonuniformity=nu, speed=v, static_load=0.0)
    assert h["t1h"][0] == pytest.approx(at.t1h, rel=1e-2)
    assert h["r1h"][0] == pytest.approx(at.r1h, rel=1e-2)
    # F = A cos(Omega t - phase): the complex coefficient's angle is -phase.
    assert math.remainder(h["t1h"][1] + at.t1h_phase, 2 * math.pi) == pytest.approx(0, abs=1e-3)
    assert math.remainder(h["r1h"][1] + at.r1h_phase, 2 * math.pi) == pytest.approx(0, abs=1e-3)


def test_speed_scaling_per_source_and_static_load():
    hsu = hsu_results_from_dict({
        "reference_speed_mps": 30.0,
        "r1h": {"amplitude_N": 40.0, "source": "runout"},
        "t1h": {"amplitude_N": 20.0, "source": "imbalance"},
        "r2h": {"amplitude_N": 8.0, "source": "stiffness", "phase_deg": 45.0},
        "t2h": {"amplitude_N": 3.0, "source": "fixed"}})
    src = ForceVariationSource(hsu=hsu, speed=15.0, rolling_radius=0.4, static_load=7000.0)
    f, h = _harmonics(src, 15.0, radius=0.4)
    assert h["r1h"][0] == pytest.approx(40.0)
    assert h["t1h"][0] == pytest.approx(20.0 * 0.25)  # half the speed: a quarter
    assert h["r2h"][0] == pytest.approx(8.0)
    assert h["r2h"][1] == pytest.approx(-math.pi / 4)
    assert h["t2h"][0] == pytest.approx(3.0)
    assert np.mean(f[1]) == pytest.approx(7000.0)


def test_source_is_a_drop_in_for_the_tire_and_converts():
    src = ForceVariationSource(hsu=hsu_results_from_dict(
        {"reference_speed_kmh": 100, "r1h": {"amplitude_N": 10}}), speed=30.0)
    hub = src.GetInputPort("hub_state").get_index()
    assert not src.HasDirectFeedthrough(hub, src.GetOutputPort("hub_force").get_index())
    ad = src.ToAutoDiffXd()
    ctx = ad.CreateDefaultContext()
    ad.GetInputPort("hub_state").FixValue(ctx, np.zeros(4))
    assert ad.GetOutputPort("hub_force").Eval(ctx).shape == (2,)
    builder = DiagramBuilder()
    s = builder.AddSystem(src)
    builder.Connect(builder.AddSystem(ConstantVectorSource(np.zeros(4))).get_output_port(),
                    s.GetInputPort("hub_state"))
    builder.Build()
