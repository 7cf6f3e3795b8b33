"""The compiled leaf systems against the Python ones they are traced from (the oracle).

Two independent evaluations of the same equations: the Python systems (float, numpy)
and Drake's C++ ``SymbolicVectorSystem`` evaluation of the expressions traced from them.
Every output and every time derivative must agree to rounding at a random state and
time, for each model variant that changes the equations (friction models, the thesis
amplitude estimator, the lateral relaxation state, the shop condition, HSU force
variation in place of the tire), and a run in the time domain must give the same
order-1 results.
"""

import dataclasses as dc

import numpy as np
import pytest

from nibble_drake.analysis.time_domain.vehicle_run import simulate_vehicle
from nibble_drake.diagrams.corner import build_vehicle_model
from nibble_drake.errors import InputError
from nibble_drake.params import ForceVariationHarmonic, HsuResults
from nibble_drake.systems.compiled import check_leaf, compile_leaf

RTOL = 1e-9  # rounding of expression evaluation vs numpy (measured <= 6e-13)


def _randomized(vm, seed=3, t=0.137):
    """A consistent context of a Python model, then a random state near it."""
    ctx = vm.default_context()
    rng = np.random.default_rng(seed)
    x = ctx.get_continuous_state_vector().CopyToVector()
    # positive steps: the thesis estimator's mean square must stay >= 0
    x = x + 1e-4 * np.abs(rng.standard_normal(x.size)) * (1.0 + np.abs(x))
    ctx.SetTime(t)
    ctx.SetContinuousState(x)
    return ctx, x


def _compare(vm, pvm):
    """Max relative differences (outputs, derivatives) between a compiled model and a
    Python one (the default form: the strut and tie-rod forces applied by the loads
    system and the rack a state of the steering, where the compiled form has the rack as a
    body of the plant and the strut and tie rods as its force elements)."""
    pctx, x = _randomized(pvm)
    cctx = vm.diagram.CreateDefaultContext()
    vm.fix_inputs(cctx)
    cctx.SetTime(pctx.get_time())
    vm.set_python_state(cctx, x)
    worst_out = 0.0
    for i in range(pvm.diagram.num_output_ports()):
        port = pvm.diagram.get_output_port(i)
        a = np.asarray(port.Eval(pctx))
        b = np.asarray(vm.diagram.GetOutputPort(port.get_name()).Eval(cctx))
        worst_out = max(worst_out, float(np.max(np.abs(a - b) / (1.0 + np.abs(a)))))
    dp = pvm.diagram.AllocateTimeDerivatives()
    pvm.diagram.CalcTimeDerivatives(pctx, dp)
    dc_ = vm.diagram.AllocateTimeDerivatives()
    vm.diagram.CalcTimeDerivatives(cctx, dc_)
    a = dp.CopyToVector()
    b = dc_.CopyToVector()
    assert np.all(b[a.size:] == 0.0)  # the dummy states never move
    b = vm.to_python_layout(b)
    np.testing.assert_array_equal(vm.python_state(cctx), x)  # the layout maps both ways
    return worst_out, float(np.max(np.abs(a - b) / (1.0 + np.abs(a))))


def _variant(vehicle, name):
    if name == "relaxation":
        return dc.replace(vehicle, tire=dc.replace(vehicle.tire, relaxation_length=0.3)), {}
    if name == "hsu":
        hsu = HsuResults(reference_speed=33.3, harmonics=[
            ForceVariationHarmonic(direction="radial", order=1, amplitude=40.0, phase=0.3,
                                   source="runout"),
            ForceVariationHarmonic(direction="tangential", order=2, amplitude=8.0, phase=1.0,
                                   source="imbalance")])
        return vehicle, {"force_variation": {"left": hsu}}
    return vehicle, {}


@pytest.mark.parametrize("sides,friction,condition,variant", [
    (("left",), "iwan", "road", None),
    (("left", "right"), "thesis", "road", None),
    (("left",), "linear", "shop", None),
    (("left",), "iwan", "road", "relaxation"),
    (("left",), "iwan", "road", "hsu"),
])
def test_compiled_vehicle_equals_python(vehicle, sides, friction, condition, variant):
    v, extra = _variant(vehicle, variant)
    vm = build_vehicle_model(v, sides=sides, friction=friction, condition=condition,
                             leaf="compiled", **extra)
    oracle = build_vehicle_model(v, sides=sides, friction=friction, condition=condition,
                                 **extra)
    assert vm.leaf == "compiled" and vm.python.leaf == "python"
    assert vm.output_names() == oracle.output_names()
    out, der = _compare(vm, oracle)
    assert out < RTOL and der < RTOL, (out, der)


def test_comparison_detects_a_changed_parameter(vehicle):
    """The check bites: a compiled model of a slightly different vehicle disagrees."""
    vm = build_vehicle_model(vehicle, leaf="compiled")
    other = dc.replace(vehicle, suspension=dc.replace(
        vehicle.suspension, tie_rod_stiffness=1.001 * vehicle.suspension.tie_rod_stiffness))
    out, der = _compare(vm, build_vehicle_model(other))
    assert max(out, der) > 1e3 * RTOL


def test_compiled_leaf_tire_is_bit_close(vehicle):
    """One leaf on its own: the tire's derivatives and every output, same ports."""
    vm = build_vehicle_model(vehicle)
    tire = vm.tires["left"]
    comp = compile_leaf(tire)
    pctx, _ = _randomized(vm)
    tctx = tire.GetMyContextFromRoot(pctx)
    cctx = comp.CreateDefaultContext()
    cctx.SetTime(tctx.get_time())
    x = tctx.get_continuous_state_vector().CopyToVector()
    cctx.SetContinuousState(np.concatenate([x, np.zeros(cctx.num_continuous_states()
                                                        - x.size)]))
    hub = np.array([1e-3, -2e-3, 0.05, -0.02])
    own = tire.CreateDefaultContext()
    own.SetTime(tctx.get_time())
    own.SetContinuousState(x)
    tire.GetInputPort("hub_state").FixValue(own, hub)
    comp.GetInputPort("hub_state").FixValue(cctx, hub)
    names = [tire.get_output_port(i).get_name() for i in range(tire.num_output_ports())]
    assert names == [comp.get_output_port(i).get_name()
                     for i in range(comp.num_output_ports())]
    for n in names:
        a = tire.GetOutputPort(n).Eval(own)
        np.testing.assert_allclose(comp.GetOutputPort(n).Eval(cctx), a, rtol=1e-12,
                                   atol=1e-9)
    d1 = tire.AllocateTimeDerivatives()
    tire.CalcTimeDerivatives(own, d1)
    d2 = comp.AllocateTimeDerivatives()
    comp.CalcTimeDerivatives(cctx, d2)
    np.testing.assert_allclose(d2.CopyToVector()[:x.size], d1.CopyToVector(), rtol=1e-12,
                               atol=1e-9)


def test_time_domain_same_orders_both_forms(vehicle):
    """A short run of each form: same steps taken, order-1 results within 0.1 %."""
    kw = {"model": "corner", "duration": 0.3, "settle_s": 0.1, "accuracy": 1e-3}
    py = simulate_vehicle(vehicle, leaf="python", **kw)
    co = simulate_vehicle(vehicle, leaf="compiled", **kw)
    for key in ("sw_accel_order1_dps2", "tie_rod_force_order1_N", "t1h_N"):
        a, b = py.summary[key], co.summary[key]
        assert abs(b - a) <= 1e-3 * abs(a), (key, a, b)  # measured 1e-9 relative
    assert co.summary["leaf"] == "compiled" and py.summary["leaf"] == "python"


def test_leaf_choice_is_checked():
    assert check_leaf("compiled") == "compiled"
    with pytest.raises(InputError, match="--leaf"):
        check_leaf("numba")


def test_steering_rig_sweep_same_on_both_forms(vehicle):
    """The modal-test rig (shaker, steering, iwan friction, projector): the compiled
    steering and friction give the Python rig's steady amplitudes (to the settling
    tolerance, 3e-3; measured <= 1e-4)."""
    from nibble_drake.diagrams.steering_rig import SweepSettings, sweep

    freqs = [12.5, 13.5]
    kw = {"force_amplitude_n": 66.7, "friction_model": "iwan"}
    py = sweep(vehicle, freqs, settings=SweepSettings(leaf="python"), **kw)
    co = sweep(vehicle, freqs, settings=SweepSettings(leaf="compiled"), **kw)
    np.testing.assert_allclose(co["sw_accel_amplitude"], py["sw_accel_amplitude"], rtol=3e-3)
    np.testing.assert_allclose(co["sw_accel_phase"], py["sw_accel_phase"], atol=3e-3)


def test_simulate_cli_leaf_option_same_result():
    """``simulate --leaf python|compiled``: one JSON object each, the form named in it,
    the same order-1 result; a bad choice exits 2."""
    import json
    import subprocess
    import sys

    def run(*argv):
        p = subprocess.run([sys.executable, "-m", "nibble_drake.cli", "simulate", "--model",
                            "corner", "--duration-s", "0.4", "--accuracy", "1e-3", "--json",
                            *argv], capture_output=True, text=True, timeout=300)
        return p.returncode, p.stdout, p.stderr

    out = {}
    for leaf in ("python", "compiled"):
        rc, stdout, stderr = run("--leaf", leaf)
        assert rc == 0, stderr
        out[leaf] = json.loads(stdout)
        assert out[leaf]["leaf"] == leaf
    a, b = (out[k]["sw_accel_order1_dps2"] for k in ("python", "compiled"))
    assert abs(a - b) <= 1e-6 * a  # measured 1e-12 relative
    rc, stdout, stderr = run("--leaf", "numba")
    assert rc == 2 and stdout == "" and "--leaf" in stderr


def test_rack_in_the_plant_is_the_same_model(vehicle):
    """The arrangement the compiled form is traced from (strut and tie rods as plant force
    elements, the rack a plant body, the steering's external_rack), in Python, against the
    default one: same outputs and derivatives at a random state (the rack's coordinate
    mapped from the steering to the plant)."""
    import dataclasses as dc_

    for sides in (("left",), ("left", "right")):
        py = build_vehicle_model(vehicle, sides=sides)
        src = build_vehicle_model(vehicle, sides=sides, strut_element=True, rack_in_plant=True)
        mapped = dc_.replace(src, layout=build_vehicle_model(
            vehicle, sides=sides, leaf="compiled").layout, python=py)
        out, der = _compare(mapped, py)
        assert out < RTOL and der < RTOL, (sides, out, der)
