"""CLI contract of steering-rig, backbone and steering-identify (keys, --json, bad input)."""

import json
import subprocess
import sys

import pytest

from nibble_drake.cli import main


def _run(args):
    p = subprocess.run([sys.executable, "-m", "nibble_drake.cli", *args], capture_output=True,
                       text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


def test_steering_rig_json_contract(tmp_path):
    # The linear rig: every frequency starts on its exact linear steady state.
    code, out, err = _run(["steering-rig", "--force-lbf", "15", "--freq-hz", "22.5:24:0.5",
                           "--friction", "linear", "--jobs", "1", "--json", "--out",
                           str(tmp_path)])
    assert code == 0, err
    data = json.loads(out)  # exactly one JSON object on stdout
    for key in ("frequencies_hz", "sw_accel_amplitude_dps2", "resonance_hz",
                "peak_sw_accel_dps2", "phase_resonance_hz"):
        assert key in data
    assert data["frequencies_hz"] == [22.5, 23.0, 23.5, 24.0]
    assert len(data["sw_accel_amplitude_dps2"]) == 4
    # Time domain vs the linearised rig on the same (linear) model.
    assert data["resonance_hz"] == pytest.approx(data["linearized_resonance_hz"], abs=0.1)
    assert (tmp_path / "steering_rig.png").exists()


@pytest.mark.parametrize("args,option", [
    (["steering-rig", "--force-lbf", "-3"], "--force-lbf"),
    (["steering-rig", "--freq-hz", "18:10:0.1"], "--freq-hz"),
    (["steering-rig", "--freq-hz", "abc"], "--freq-hz"),
    (["backbone", "--forces-lbf", "0:10:2"], "--forces-lbf"),
    (["backbone", "--jobs", "0"], "--jobs"),
    (["steering-identify", "--rig", "vehicle", "--verify"], "--verify"),
])
def test_bad_input_exits_2_naming_the_option(capsys, args, option):
    assert main(args + ["--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    assert option in cap.err and cap.err.count("\n") == 1


def test_bad_friction_choice_exits_2():
    code, out, err = _run(["backbone", "--friction", "coulomb"])
    assert code == 2 and out == "" and "--friction" in err
