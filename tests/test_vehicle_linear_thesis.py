"""The thesis friction (eq. 5.6/5.7) in the linear / harmonic-balance path of the vehicle.

The rack-pinion contact is the spring k_mesh2(F_TR) = (2 pi f_n(F_TR))^2 I_sw plus the extra
column damping, F_TR the first-harmonic amplitude of the net tie-rod force on the rack
(``rack_force``, what the time-domain element's estimator listens to); the rack-housing
contact is the smoothed Jenkins element. Checks: the harmonic balance is self-consistent,
equals the linearisation of the time-domain thesis Diagram (the ThesisMeshFriction system
itself) at the computed F_TR, reduces to a linear model when eq. 5.6 has no decay, and the
estimator's states do not enter the small-signal dynamics.
"""

import dataclasses as dc
import math

import numpy as np
import pytest

from nibble_drake import units
from nibble_drake.analysis.linear import frf_matrix, linearize
from nibble_drake.analysis.linear import vehicle as vl
from nibble_drake.params import Nonuniformity

SPEED = units.mph_to_mps(75.0)
LBF = 4.4482216152605


@pytest.fixture(scope="module")
def thesis(vehicle):
    return vl.linearize_vehicle(vehicle, model="corner", speed=SPEED, friction_model="thesis")


@pytest.fixture(scope="module")
def periodic(vehicle, thesis):
    return vl.order1_response(vehicle, model="corner", speed=SPEED, method="periodic",
                              friction_model="thesis", linear_model=thesis)


def _eq57(force_n, vehicle):
    """Eq. 5.6 + 5.7 by hand: (2 pi 21.286 exp(-0.0281 F/lbf))^2 I_sw."""
    th = vehicle.friction.thesis
    f_n = th.empirical_f0_hz * math.exp(-th.empirical_decay_per_lbf * force_n / LBF)
    return (2 * math.pi * f_n) ** 2 * vehicle.steering.sw_inertia


def test_harmonic_balance_is_self_consistent(vehicle, thesis, periodic):
    """The stiffness used is k_mesh2 at the tie-rod force amplitude the response produces."""
    F = periodic["rack_force_order1_N"]
    tm = periodic["thesis_mesh"]
    assert periodic["harmonic_balance"]["converged"]
    assert tm["tie_rod_force_amplitude_N"] == pytest.approx(F, rel=1e-8)
    assert tm["stiffness_nm_per_rad"] == pytest.approx(_eq57(F, vehicle), rel=1e-12)
    # The thesis option's extra damping: T5.1's 0.89 less the vehicle's residual C_b2.
    assert tm["extra_damping_nm_s_per_rad"] == pytest.approx(
        0.89 - vehicle.steering.column_bearing_damping, rel=1e-12)
    # The element softens from its zero-force value (21.3 Hz on the rig, 1073 N m/rad)
    # into the nibble band at the operating force.
    assert 12.0 < tm["resonance_hz"] < 16.0
    assert tm["stiffness_nm_per_rad"] < 0.6 * _eq57(0.0, vehicle)
    # Re-evaluating the linear model at the solution reproduces F (one first harmonic).
    model = thesis.with_amplitudes({"rack_pinion": F,
                                    "rack_housing": periodic["friction_amplitudes"][
                                        "rack_housing"]},
                                   reference_frequency_hz=thesis.wheel_hz)
    u = vl.excitation_vector(model, {"left": vehicle.operating.left})
    _, y = vl._respond(model, u, thesis.wheel_hz)
    assert abs(y[model.base.output_index("rack_force")]) == pytest.approx(F, rel=1e-8)
    assert periodic["floquet_multipliers_abs_max"] < 1.0
    # one branch at 28 g / 75 mph (no jump region)
    assert len(periodic["harmonic_balance"]["roots"]) == 1


def test_equals_linearised_thesis_diagram_at_the_computed_force(vehicle, periodic):
    """Independent path: the time-domain thesis Diagram (ThesisMeshFriction with its F_TR
    given as a parameter) linearised by AutoDiff and driven by the same blocked hub force
    gives the harmonic-balance response (the rack-housing element is far from slipping:
    48 um against its 1.09 mm slip displacement)."""
    from nibble_drake.diagrams.corner import build_vehicle_model

    F = periodic["thesis_mesh"]["tie_rod_force_amplitude_N"]
    fr = vehicle.friction
    v2 = dc.replace(vehicle, friction=dc.replace(fr, thesis=dc.replace(
        fr.thesis, amplitude_source="parameter", force_amplitude=F)))
    vm = build_vehicle_model(v2, sides=("left",), speed=SPEED, friction="thesis",
                             nonuniformity={"left": Nonuniformity()})
    lin = linearize(vm.diagram, vm.default_context(),
                    input_ports=["hub_force_input_left[0]", "hub_force_input_left[1]"],
                    output_ports=["sw_angular_acceleration", "rack_force"])
    f = vm.wheel_hz
    H = frf_matrix(lin.A, lin.B, lin.C, lin.D, np.array([f]))[0]
    stuck = vl.linearize_vehicle(vehicle, model="corner", speed=SPEED, friction_model="thesis")
    u = vl.excitation_vector(stuck, {"left": vehicle.operating.left})
    ih = [stuck.base.input_index(n) for n in ("hub_fore_aft_force", "hub_vertical_force")]
    y = H @ u[ih]
    assert math.degrees(abs(y[0])) == pytest.approx(periodic["sw_accel_order1_dps2"], rel=1e-5)
    assert abs(y[1]) == pytest.approx(F, rel=1e-5)


def test_estimator_states_do_not_enter_the_small_signal_dynamics(vehicle, thesis):
    """The estimator build (two filter states on the tie-rod force) linearised at rest has
    the FRFs of the substituted model at its F_TR: the filters are driven by the force but
    feed back only through dk/dF_TR times the spring's deflection, which is zero at the
    operating point."""
    from nibble_drake.diagrams.corner import build_vehicle_model

    assert vehicle.friction.thesis.amplitude_source == "estimator"
    vm = build_vehicle_model(vehicle, sides=("left",), speed=SPEED, friction="thesis",
                             nonuniformity={"left": Nonuniformity()})
    lin = linearize(vm.diagram, vm.default_context(),
                    input_ports=["hub_force_input_left[0]", "rack_force_input"],
                    output_ports=["sw_angular_acceleration", "tie_rod_force_left"])
    assert lin.A.shape[0] == thesis.base.A.shape[0] + 2  # the estimator's m and s
    freqs = np.array([3.0, 8.0, 13.0, 14.5, 19.0, 30.0])
    H = frf_matrix(lin.A, lin.B, lin.C, lin.D, freqs)
    # At rest the estimator reads F_TR = sqrt(2 s + 1e-6) = 1e-3 N (its sqrt floor).
    at_floor = thesis.with_amplitudes({"rack_pinion": 1e-3})
    Hs, _ = at_floor.response_matrix(freqs, ["hub_fore_aft_force", "tie_rod_force"],
                                     ["sw_accel", "tie_rod_force"])
    assert np.max(np.abs(H - Hs) / np.abs(Hs)) < 1e-6
    # stuck (F_TR = 0): eq. 5.6's 21.3 Hz element, not the Iwan's 1279 N m/rad
    K = thesis.contact_stiffness()["rack_pinion"]
    assert K.real == pytest.approx(_eq57(0.0, vehicle), rel=1e-12)


def test_reduces_to_linear_when_eq56_has_no_decay(vehicle):
    """With eq. 5.6's decay zero, k_mesh2 is the constant (2 pi 21.286)^2 I_sw: the harmonic
    balance then equals the stuck-spring ``linear`` model with that stiffness and the
    column damping raised to the thesis option's total 0.89 N m s/rad (a rebuilt Diagram,
    not a substitution)."""
    fr = vehicle.friction
    v0 = dc.replace(vehicle, friction=dc.replace(fr, thesis=dc.replace(
        fr.thesis, empirical_decay_per_lbf=0.0)))
    per = vl.order1_response(v0, model="corner", speed=SPEED, method="periodic",
                             friction_model="thesis")
    k0 = _eq57(0.0, vehicle)
    assert per["thesis_mesh"]["stiffness_nm_per_rad"] == pytest.approx(k0, rel=1e-12)
    v_lin = dc.replace(vehicle, friction=dc.replace(fr, iwan=dc.replace(
        fr.iwan, stiffness=k0, residual_stiffness=0.0)), steering=dc.replace(
        vehicle.steering, column_bearing_damping=fr.thesis.total_column_damping))
    lin = vl.order1_response(v_lin, model="corner", speed=SPEED, method="linear",
                             friction_model="linear")
    for key in ("sw_accel_order1_dps2", "tie_rod_force_order1_N", "t1h_N", "r1h_N"):
        assert per[key] == pytest.approx(lin[key], rel=1e-6), key
    # ... and differs from the decaying law by a lot (the decay is what softens it)
    dec = vl.order1_response(vehicle, model="corner", speed=SPEED, method="periodic",
                             friction_model="thesis")
    assert abs(dec["sw_accel_order1_dps2"] / per["sw_accel_order1_dps2"] - 1.0) > 0.3


def test_axle_estimator_listens_to_the_net_rack_force(vehicle):
    """On the axle the element's F_TR is the net tie-rod force on the rack (both sides),
    as in the time domain (``rack_force`` of the suspension loads), not one tie rod."""
    per = vl.order1_response(vehicle, model="axle", speed=SPEED, method="periodic",
                             friction_model="thesis")
    F = per["thesis_mesh"]["tie_rod_force_amplitude_N"]
    assert F == pytest.approx(per["rack_force_order1_N"], rel=1e-8)
    assert abs(F - per["tie_rod_force_order1_left_N"]) > 0.05 * F
    assert per["thesis_mesh"]["stiffness_nm_per_rad"] == pytest.approx(_eq57(F, vehicle),
                                                                       rel=1e-12)


def test_breakaway_applied_is_refused(vehicle):
    from nibble_drake.errors import InputError

    fr = vehicle.friction
    v2 = dc.replace(vehicle, friction=dc.replace(fr, thesis=dc.replace(
        fr.thesis, apply_rack_pinion_breakaway=True)))
    with pytest.raises(InputError, match="apply_rack_pinion_breakaway"):
        vl.linearize_vehicle(v2, model="corner", speed=SPEED, friction_model="thesis")


def test_with_friction_model_equals_a_fresh_linearisation(vehicle, periodic):
    """Swapping the contacts on one linearised build is the same as linearising anew."""
    base = vl.linearize_vehicle(vehicle, model="corner", speed=SPEED, friction_model="linear")
    swapped = base.with_friction_model("thesis")
    per = vl.order1_response(vehicle, model="corner", speed=SPEED, method="periodic",
                             friction_model="thesis", linear_model=swapped)
    assert per["sw_accel_order1_dps2"] == pytest.approx(periodic["sw_accel_order1_dps2"],
                                                        rel=1e-12)
    assert per["friction"] == "thesis"


def _cli(*argv):
    import json
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "nibble_drake.cli", *argv, "--json"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_cli_modes_and_periodic_sweep_with_thesis_friction(tmp_path, vehicle, periodic):
    """``modes --friction thesis`` (operating state: F_TR in N) and ``sweep --method
    periodic --friction thesis`` give the library's numbers."""
    data = _cli("modes", "--speed-mph", "75", "--model", "corner", "--friction", "thesis")
    assert data["friction"] == "thesis" and data["friction_state"] == "operating"
    assert data["friction_amplitude_units"]["rack_pinion"] == "N"
    assert data["friction_amplitudes"]["rack_pinion"] == pytest.approx(
        periodic["thesis_mesh"]["tie_rod_force_amplitude_N"], rel=1e-6)
    # stuck = eq. 5.6 at zero force; softened at the operating force
    assert data["stuck_steering_mode"]["frequency_hz"] > data["steering_mode"]["frequency_hz"]
    # 75 mph (the library's case) and three speeds around the peak: with the thesis
    # friction the softening response climbs to 81 mph and drops at 82 (the branch ends).
    sw = _cli("sweep", "--speeds-mph", "75,80,81,82", "--method", "periodic", "--friction",
              "thesis", "--model", "corner", "--out", str(tmp_path / "sweep"))
    assert sw["sw_accel_order1_dps2"][0] == pytest.approx(periodic["sw_accel_order1_dps2"],
                                                          rel=1e-6)
    # Independent path: the study sweep (vehicle_response.speed_sweep, one shared
    # linearisation) on a 1 mph grid 76-84 mph peaks at the same grid speed; measured
    # 2294.7 / 2347.6 / 1571.7 deg/s^2 at 80 / 81 / 82 mph by both paths (1e-12 apart).
    from nibble_drake.analysis.linear.vehicle.response import speed_sweep

    grid = np.arange(76.0, 85.0, 1.0)
    lib = speed_sweep(vehicle, grid, imbalance_g=28.0, model="corner", method="periodic",
                      friction_model="thesis")
    assert 0 < np.argmax(lib.sw_accel_dps2) < grid.size - 1  # an interior peak
    assert sw["critical_speed_mph"] == grid[np.argmax(lib.sw_accel_dps2)] == 81.0
    assert sw["sw_accel_order1_dps2"][1:] == pytest.approx(lib.sw_accel_dps2[4:7], rel=1e-6)
