"""Lateral tire force with a relaxation length (``tire.relaxation_length`` > 0).

The first-order (stretched-string) law (sigma / V) dF_y/dt + F_y = -C_alpha (psi + v_cp / V)
checked exactly on the linearised suspension rig at speed and standing, its static limit
(the thesis's F_y = -C_alpha psi), and what it does to the toe mode.
"""

import dataclasses as dc
import math

import numpy as np
import pytest

from nibble_drake import units
from nibble_drake.analysis.linear import linearize
from nibble_drake.diagrams.suspension_rig import (
    build_suspension_rig,
    rig_modes,
    solve_static,
)
from nibble_drake.vehicle import load_vehicle

SIGMA = 0.45  # m, a truck tire's lateral relaxation length (order of magnitude)
FREQS = (0.5, 4.0, 13.8, 16.0, 25.0)


def _vehicle(sigma, speed):
    v = load_vehicle()
    return dc.replace(v, tire=dc.replace(v.tire, relaxation_length=sigma),
                      operating=dc.replace(v.operating, speed=speed))


def _frf(vehicle, dc_point=True):
    rig = build_suspension_rig(vehicle)
    ctx = solve_static(rig)
    lin = linearize(rig.diagram, ctx, input_ports=["hub_force"], output_ports=[
        "suspension_loads/left_tire_lateral", "suspension_loads/left_toe_angle"])
    out = {}
    # standing (V = 0) the lag is a pure memory of where the contact sat down: a zero
    # eigenvalue, so no static (DC) response there
    for f in FREQS + ((0.0,) if dc_point else ()):
        s = 2j * math.pi * f
        H = lin.C @ np.linalg.solve(s * np.eye(lin.A.shape[0]) - lin.A, lin.B) + lin.D
        out[f] = H[:, 0]  # fore-aft hub force: [F_y, v_cp, toe] per N
    return out, lin


@pytest.mark.parametrize("mph", [75.0, 0.0])
def test_lateral_force_obeys_the_first_order_law(mph):
    speed = units.mph_to_mps(mph)
    vehicle = _vehicle(SIGMA, speed)
    c_alpha = vehicle.tire.cornering_stiffness
    H, _ = _frf(vehicle, dc_point=speed > 0)
    for f in FREQS:
        F, v_cp, toe = H[f]
        w = 2 * math.pi * f
        residual = F * (speed + 1j * w * SIGMA) + c_alpha * (speed * toe + v_cp)
        scale = c_alpha * (speed * abs(toe) + abs(v_cp))
        assert abs(residual) < 1e-7 * scale, (mph, f)
    if mph == 0.0:  # standing: a lateral spring C_alpha / sigma on the contact point
        F, v_cp, _ = H[4.0]
        y_cp = v_cp / (2j * math.pi * 4.0)
        assert F == pytest.approx(-c_alpha / SIGMA * y_cp, rel=1e-7)


def test_without_relaxation_the_force_is_the_thesis_one_and_adds_no_state():
    speed = units.mph_to_mps(75.0)
    H0, lin0 = _frf(_vehicle(0.0, speed))
    H1, lin1 = _frf(_vehicle(SIGMA, speed))
    c_alpha = load_vehicle().tire.cornering_stiffness
    for f in FREQS:
        assert H0[f][0] == pytest.approx(-c_alpha * H0[f][2], rel=1e-9)
    assert lin1.A.shape[0] == lin0.A.shape[0] + 1
    # static (DC) response: the relaxed force has settled on the same value
    for k in (0, 2):
        assert H1[0.0][k] == pytest.approx(H0[0.0][k], rel=1e-7)


def test_relaxation_softens_the_toe_mode_at_speed():
    # The lag takes part of C_alpha's toe stiffness away at the toe frequency: the mode
    # lies between the steady-force rig (16.2 Hz) and the rig without lateral force.
    def toe_hz(vehicle, **kw):
        return min(m["frequency_hz"] for m in rig_modes(vehicle, **kw)
                   if m["label"] == "toe about kingpin" and not m["overdamped"])

    speed = units.mph_to_mps(75.0)
    steady = toe_hz(_vehicle(0.0, speed))
    relaxed = toe_hz(_vehicle(SIGMA, speed))
    slow = toe_hz(_vehicle(SIGMA, units.mph_to_mps(20.0)))
    assert relaxed < steady
    assert slow < relaxed  # a longer lag (sigma / V) at lower speed
    no_lateral = load_vehicle()
    no_lateral = dc.replace(no_lateral, tire=dc.replace(no_lateral.tire,
                                                        cornering_stiffness=0.0))
    assert toe_hz(no_lateral) < slow


def test_lagging_lateral_force_destabilises_the_stuck_axle_and_friction_holds_it():
    # Shimmy: with the friction stuck (no hysteresis) the in-phase knuckle-steer mode
    # of the front axle gains energy from the lagging force; the Iwan friction at the
    # 28 g operating amplitude damps it (all describing-function eigenvalues stable).
    from nibble_drake.analysis.linear import vehicle as vl

    speed = units.mph_to_mps(60.0)
    vehicle = _vehicle(SIGMA, speed)
    stuck = vl.linearize_vehicle(vehicle, model="axle", speed=speed, friction_model="linear")
    lam = np.linalg.eigvals(stuck.base.A)
    growing = lam[lam.real > 1e-6]
    assert growing.size == 2  # one oscillatory pair
    assert 11.0 < abs(growing[0].imag) / (2 * math.pi) < 14.0
    steady = vl.linearize_vehicle(_vehicle(0.0, speed), model="axle", speed=speed,
                                  friction_model="linear")
    assert np.max(np.linalg.eigvals(steady.base.A).real) < 1e-6
    op, info = vl.operating_friction_model(vehicle, model="axle", speed=speed,
                                           friction_model="iwan")
    assert info["converged"]
    assert np.max(np.linalg.eigvals(op.linear_model().A).real) < 1e-6


def test_sweep_flags_the_self_excited_speeds(tmp_path, capsys):
    import json

    from nibble_drake.cli import main

    path = tmp_path / "relaxed.yaml"
    path.write_text(f"tire:\n  relaxation_length: {SIGMA}\n")
    runs = {}
    for name, extra in (("relaxed", ["--vehicle", str(path)]), ("steady", [])):
        assert main(["sweep", "--method", "linear", "--model", "axle", "--friction", "linear",
                     "--speeds-mph", "60", "--imbalance-g", "28", "--json", *extra]) == 0
        runs[name] = json.loads(capsys.readouterr().out)
    assert runs["relaxed"]["unstable_speeds_mph"] == [60.0]
    assert runs["relaxed"]["results"][0]["growth_rate_per_s"] > 0.1
    assert runs["steady"]["unstable_speeds_mph"] == []
    assert runs["steady"]["results"][0]["stable"] is True
