"""The LeafSystem steering rig against the independent scipy oracle (tests/oracles)."""

import dataclasses as dc

import numpy as np
import pytest
from oracles.steering_scipy import linear_case, sine_response, state_matrix, thesis_case

from benchmarks.peer import relative_error, rig_sine_response
from nibble_drake.diagrams.steering_rig import linearize_rig
from nibble_drake.vehicle import load_vehicle


@pytest.fixture(scope="module")
def truck():
    return load_vehicle()


def _modes(a):
    ev = np.linalg.eigvals(a)
    return np.sort_complex(ev[np.abs(ev) > 1e-6])


def test_linearised_rig_has_the_oracles_eigenvalues(truck):
    a_rig = linearize_rig(truck, friction_model="linear")[0]
    a_orc = state_matrix(linear_case(truck))
    rig, orc = _modes(a_rig), _modes(a_orc)
    assert rig.size == orc.size == 6
    np.testing.assert_allclose(rig, orc, rtol=1e-6)
    # The other reading of C_sc (on the wheel rate) is distinguishable.
    wrong = _modes(state_matrix(dc.replace(linear_case(truck), c_sc_on="wheel")))
    assert np.max(np.abs(wrong - rig) / np.abs(rig)) > 1e-3


@pytest.mark.parametrize("freq", [14.0])
def test_rig_time_history_matches_oracle_to_1e4(truck, freq):
    """15 lbf sine on the tie rod from rest, linear friction: rack, housing, wheel, SW accel.

    The housing's fast motion (465 Hz bushing mode) reaches 1e-4 only at tight accuracy
    (measured: 9e-5 at 1e-8, 9e-6 at 1e-9).
    """
    dur, amp = 0.25, 66.723
    rig = rig_sine_response(truck, amplitude_n=amp, frequency_hz=freq, duration_s=dur,
                            accuracy=1e-9)
    orc = sine_response(linear_case(truck), amplitude_n=amp, frequency_hz=freq,
                        duration_s=dur, t_eval=rig["t"])
    for key in ("x", "y", "theta_sw", "sw_angular_acceleration"):
        assert relative_error(rig[key], orc[key]) < 1e-4, key


@pytest.mark.parametrize("force_lbf", [20.0])
def test_rig_with_thesis_friction_matches_oracle(truck, force_lbf):
    """Thesis friction at a given F_TR: k_mesh2 from eq. 5.6/5.7, Jenkins rack-housing."""
    amp = force_lbf * 4.4482216152605
    v = dc.replace(truck, friction=dc.replace(truck.friction, thesis=dc.replace(
        truck.friction.thesis, amplitude_source="parameter", force_amplitude=amp)))
    rig = rig_sine_response(v, amplitude_n=amp, frequency_hz=14.0, duration_s=0.25,
                            accuracy=1e-9, friction_model="thesis")
    orc = sine_response(thesis_case(v, force_amplitude_n=amp), amplitude_n=amp,
                        frequency_hz=14.0, duration_s=0.25, t_eval=rig["t"])
    for key in ("x", "y", "theta_sw", "sw_angular_acceleration"):
        assert relative_error(rig[key], orc[key]) < 1e-4, key
    # The two forces give different wheel springs, so the check can tell them apart.
    other = thesis_case(v, force_amplitude_n=amp * 1.5)
    off = sine_response(other, amplitude_n=amp, frequency_hz=14.0, duration_s=0.25,
                        t_eval=rig["t"])
    assert relative_error(rig["sw_angular_acceleration"], off["sw_angular_acceleration"]) > 1e-2
