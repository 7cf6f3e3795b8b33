"""The LeafSystem steering rig against the independent scipy oracle (tests/oracles)."""

import numpy as np
import pytest
from oracles.steering_scipy import linear_case, sine_response, state_matrix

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


@pytest.mark.parametrize("freq", [10.0, 14.0])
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
