"""The integrated corner / front-axle Diagram (issue 6).

Time-domain runs here are short (about a second of simulated time, linear
friction unless the test is about friction); the 4 s runs and the speed
sweeps are measured in benchmarks/.
"""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from nibble_drake import units
from nibble_drake.analysis.time_domain.vehicle_run import simulate_vehicle
from nibble_drake.diagrams.corner import build_corner, build_vehicle_model
from nibble_drake.diagrams.cosim import build_corner_cosim, initialize_corner_cosim
from nibble_drake.params import ForceVariationHarmonic, HsuResults, Nonuniformity
from nibble_drake.simulation import simulator_config
from nibble_drake.systems.suspension import default_static_wheel_load
from nibble_drake.vehicle import load_vehicle

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def truck():
    return load_vehicle()


@pytest.fixture(scope="module")
def run28(truck):
    """Corner, 75 mph, 28 g on the left rim, linear friction, 1.2 s."""
    return simulate_vehicle(truck, model="corner", friction="linear", duration=1.2)


@pytest.mark.parametrize("sides", [("left",), ("left", "right")])
def test_diagram_converts_to_autodiff_and_has_appendix_d_outputs(truck, sides):
    vm = build_vehicle_model(truck, sides=sides, friction="iwan")
    vm.diagram.ToAutoDiffXd()
    names = set(vm.output_names())
    for s in sides:
        for ch in ("tie_rod_force", "knuckle_yaw_rate", "uca_acceleration",
                   "lca_acceleration", "hub_force", "wheel_angle"):
            assert f"{ch}_{s}" in names
    for ch in ("sw_angular_acceleration", "sw_angular_rate", "pinion_angular_rate",
               "rack_acceleration", "rack_housing_acceleration"):
        assert ch in names


def test_initial_state_carries_the_corner_load(truck):
    nu = {"left": Nonuniformity()}
    vm = build_corner(truck, friction="linear", nonuniformity=nu)
    ctx = vm.default_context()
    fz = vm.diagram.GetOutputPort("hub_force_left").Eval(ctx)[1]
    # Independent of the helper: the documented corner load (road on tire) less the weight
    # of the tread ring, a tire body of its own, at Drake's default |g| = 9.81 m/s^2.
    # measured 6891.7224 N = 6960 - 6.96 * 9.81 to 1e-16 rel; tolerance 1e-9 (9.80665
    # instead of 9.81 is off by 3.4e-6 and fails)
    want = truck.suspension.corner_load - truck.tire.ring_mass * 9.81
    assert fz == pytest.approx(want, rel=1e-9)
    assert want == pytest.approx(
        default_static_wheel_load(truck, include_tread_ring_mass=False), rel=1e-12)
    # Uniform tire, rack centred: the curb is (nearly) static, no nibble at all.
    run = simulate_vehicle(truck, model="corner", friction="linear", nonuniformity=nu,
                           duration=0.6, accuracy=1e-5)
    assert run.summary["sw_accel_order1_dps2"] < 1.0


def test_response_is_linear_in_imbalance_with_linear_friction(truck, run28):
    half = simulate_vehicle(truck, model="corner", friction="linear", duration=1.2,
                            nonuniformity={"left": Nonuniformity(rim_mass=0.014)})
    ratio = run28.summary["sw_accel_order1_dps2"] / half.summary["sw_accel_order1_dps2"]
    assert ratio == pytest.approx(2.0, rel=0.01)
    tr = run28.summary["tie_rod_force_order1_N"] / half.summary["tie_rod_force_order1_N"]
    assert tr == pytest.approx(2.0, rel=0.01)
    # The hub force is the rim weight's m R_H Omega^2 plus the tire's response: same order.
    analytic = 0.028 * truck.tire.rim_radius * (run28.speed / truck.tire.rolling_radius) ** 2
    assert 0.5 * analytic < run28.summary["t1h_N"] < 2.0 * analytic


def test_hand_assembled_example_matches_the_builder(run28):
    spec = importlib.util.spec_from_file_location("corner_by_hand",
                                                  ROOT / "examples" / "corner_by_hand.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    out = example.main(["--friction", "linear", "--duration-s", "1.2"])
    # Same physics, two assemblies and the same settle window; they differ only in the
    # integrator's step sequence (the builder advances in chunks), ~0.3% at accuracy 1e-5.
    assert out["sw_accel_order1_dps2"] == pytest.approx(
        run28.summary["sw_accel_order1_dps2"], rel=0.01)
    assert out["tie_rod_force_order1_N"] == pytest.approx(
        run28.summary["tie_rod_force_order1_N"], rel=0.01)


def test_order1_converges_as_accuracy_tightens(truck):
    kw = dict(model="corner", friction="linear", duration=0.6, settle_s=0.3)
    loose = simulate_vehicle(truck, accuracy=1e-5, **kw).summary
    tight = simulate_vehicle(truck, accuracy=1e-7, **kw).summary
    for key in ("sw_accel_order1_dps2", "tie_rod_force_order1_N"):
        assert loose[key] == pytest.approx(tight[key], rel=0.01), key


def test_t1h_drives_more_tie_rod_force_than_r1h(truck):
    """Thesis fig. 6.11: the fore-aft force variation dominates the tie-rod load path."""
    out = {}
    for direction in ("tangential", "radial"):
        hsu = HsuResults(reference_speed=truck.operating.speed, harmonics=[
            ForceVariationHarmonic(direction=direction, order=1, amplitude=50.0)])
        run = simulate_vehicle(truck, model="corner", friction="linear", duration=1.0,
                               force_variation={"left": hsu})
        out[direction] = run.summary["tie_rod_force_order1_N"]
    assert out["tangential"] > 2.0 * out["radial"], out


def test_cosim_converges_towards_the_monolithic_corner(truck):
    T = 0.15
    ref = simulate_vehicle(truck, model="corner", friction="linear", duration=T,
                           settle_s=0.0, accuracy=1e-7)
    errors = {}
    for rate in (250.0, 1000.0):
        cs, h = build_corner_cosim(truck, exchange_rate_hz=rate, friction="linear",
                                   simulator_config=simulator_config(
                                       accuracy=1e-7, max_step_size=1.0 / rate))
        initialize_corner_cosim(cs, h)
        ts, sw = [], []
        cs.advance_to(T, on_exchange=lambda t, cs=cs, ts=ts, sw=sw: (
            ts.append(t), sw.append(cs.output("steering", "sw_angular_acceleration")[0])))
        y = np.interp(ts, ref.time, ref.channels["sw_angular_acceleration"])
        errors[rate] = math.sqrt(np.mean((np.array(sw) - y) ** 2) / np.mean(y ** 2))
    assert errors[1000.0] < errors[250.0] / 2.5, errors


def test_shop_condition_runs(truck):
    run = simulate_vehicle(truck, model="corner", friction="linear", condition="shop",
                           duration=1.0)
    s = run.summary
    assert s["condition"] == "shop" and math.isfinite(s["sw_accel_order1_dps2"])
    # On stands no contact patch holds the tread ring: the hub feels the rim weight's
    # centrifugal force m_w R_H Omega^2 plus the sidewall force of the free ring as it
    # follows the moving hub, here a share taken off (the old "unreduced" 1.0x fails).
    # Independent path: the linearised shop corner's steady order-1 hub force.
    analytic = 0.028 * truck.tire.rim_radius * (run.speed / truck.tire.rolling_radius) ** 2
    from nibble_drake.analysis.linear.vehicle import order1_response

    lin = order1_response(truck, model="corner", friction="linear", condition="shop")
    assert s["sw_accel_order1_dps2"] > 0
    # measured 42.68 N against 42.97 N linearised (-0.7 %, the 1 s run's transient; a 2 s
    # run agrees to 0.002 %) = 0.865 x m_w R_H Omega^2; tolerance 2 %
    assert s["t1h_N"] == pytest.approx(lin["t1h_N"], rel=0.02)
    assert 0.8 * analytic < lin["t1h_N"] < analytic  # measured 0.871 x


@pytest.mark.slow
def test_front_axle_phasing(truck):
    """Equal wheel weights in phase load the rack less than 180 degrees apart."""
    res = {}
    for name, angle in (("in_phase", 0.0), ("opposed", math.pi)):
        nu = {"left": Nonuniformity(rim_mass=0.028),
              "right": Nonuniformity(rim_mass=0.028, rim_angle=angle)}
        res[name] = simulate_vehicle(truck, model="axle", friction="linear", duration=1.2,
                                     nonuniformity=nu).summary
    assert res["opposed"]["rack_force_order1_N"] > 3 * res["in_phase"]["rack_force_order1_N"]
    assert units.mps_to_mph(33.528) == pytest.approx(75.0)


def test_sweep_command_contract_on_the_corner(capsys):
    """sweep --model corner (time domain, two speeds, short runs): the issue-6 keys."""
    import json

    from nibble_drake.cli import main

    argv = ["sweep", "--model", "corner", "--friction", "linear", "--speeds-mph", "70,75",
            "--imbalance-g", "28", "--duration-s", "1.0", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["speeds_mph"] == [70.0, 75.0] and out["threshold_dps2"] == 400.0
    sw = out["sw_accel_order1_dps2"]
    assert len(sw) == 2 and all(v > 0 for v in sw)
    assert len(out["tie_rod_force_order1_N"]) == 2
    assert out["critical_speed_mph"] == [70.0, 75.0][int(np.argmax(sw))]
    assert out["speeds_above_threshold_mph"] == [s for s, v in zip([70.0, 75.0], sw,
                                                                      strict=True) if v > 400]
