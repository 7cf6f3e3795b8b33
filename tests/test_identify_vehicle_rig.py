"""The modal test modelled on the vehicle (far knuckle on its tie rod): `VehicleRig`.

Two independent paths agree (the rank-one reduction against the harmonic balance of the
full linearised corner), and the physics the reading hinges on: with a knuckle on the
rack, the steering-wheel acceleration peak cannot lie in the knuckle-steer band, which
eq. 5.6 crosses at 4-14 lbf (docs/decisions.md "Which modal test eq. 5.6 describes").
"""

import dataclasses as dc
import math

import numpy as np
import pytest

from nibble_drake.analysis.identification.identify_steering import (
    FREE_RACK_END,
    VehicleRig,
    identify,
)
from nibble_drake.analysis.identification.rig_response import _parabolic_peak, df_resonance_hz
from nibble_drake.analysis.linear import vehicle as vl
from nibble_drake.errors import InputError
from nibble_drake.units import LBF_TO_N

FREQS = np.arange(4.0, 30.0, 0.02)


@pytest.fixture(scope="module")
def rig(vehicle):
    return VehicleRig.build(vehicle, FREQS)


def test_rank_one_rig_matches_the_harmonic_balance_of_the_corner(vehicle, rig):
    # Full path: the corner linearised with the far rack end free, the column-bearing
    # damping in the linear model and the Iwan describing function solved by Newton.
    free = dc.replace(vehicle, steering=dc.replace(vehicle.steering,
                                                   other_side_stiffness=FREE_RACK_END))
    vlm = vl.linearize_vehicle(free, model="corner", speed=0.0, condition="road",
                               friction_model="iwan")
    u = np.zeros(len(vlm.base.input_names), dtype=complex)
    iu = vlm.base.input_index("shaker_force")
    checked = 0
    for lbf in (2.0, 14.0):
        F = lbf * LBF_TO_N
        u[:] = 0.0
        u[iu] = F
        theta, acc = rig.response(vehicle.friction.iwan, F, amplitudes=np.geomspace(
            1e-7, 0.2, 4000), column_damping=vehicle.steering.column_bearing_damping)
        for f in (9.0, 21.0, 26.0):
            k = int(np.argmin(np.abs(FREQS - f)))
            model, info = vl.solve_friction_amplitudes(vlm, u, FREQS[k])
            assert info["converged"]
            _, y = vl._respond(model, u, FREQS[k])
            a_hb = abs(y[model.base.output_index("sw_accel")])
            z_hb = info["amplitudes"]["rack_pinion"]
            if abs(theta[0, k] - z_hb) > 0.05 * z_hb:  # another branch of the balance
                continue
            assert acc[0, k] == pytest.approx(a_hb, rel=2e-3)
            assert theta[0, k] == pytest.approx(z_hb, rel=2e-3)
            checked += 1
    assert checked >= 4


def test_no_steering_wheel_peak_in_the_knuckle_steer_band(vehicle, rig):
    # Any linear rack-pinion stiffness 100-1300 N m/rad, loss factor 0-0.3: the peak
    # jumps across ~14-17.5 Hz, where eq. 5.6 puts the measured resonance at 4-14 lbf.
    w = 2 * math.pi * FREQS
    peaks = []
    for eta in (0.0, 0.3):
        for k in np.arange(100.0, 1301.0, 25.0):
            dk = k * (1 + 1j * eta) + 1j * w * vehicle.steering.column_bearing_damping - rig.k0
            z = rig.z0 / (1 - rig.g * dk)
            peaks.append(_parabolic_peak(FREQS, np.abs(rig.y0 + rig.h * dk * z)))
    peaks = np.array(peaks)
    assert not np.any((peaks > 14.2) & (peaks < 17.2)), sorted(peaks)
    # the isolated steering (the default fit's rig) passes through the band
    iso = df_resonance_hz(vehicle, np.array([6.0, 8.0, 10.0, 12.0]) * LBF_TO_N)
    assert np.all((iso > 14.2) & (iso < 19.5)) and np.any(iso < 17.2)


def test_identify_rejects_an_unknown_rig(vehicle):
    with pytest.raises(InputError, match="--rig"):
        identify(vehicle, rig="bench")
