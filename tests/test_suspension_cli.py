"""``suspension-static`` and ``suspension-rig``: the JSON contract and bad input."""

import json
import math
import subprocess
import sys

import pytest

from nibble_drake.cli import main

STATIC_KEYS = {"camber_deg", "caster_deg", "kpi_deg", "toe_deg", "scrub_mm", "trail_mm",
               "tie_rod_force_N", "upper_joint_gap_mm", "strut_force_N"}
RIG_KEYS = {"frequencies_hz", "tie_rod_force_amplitude_N", "knuckle_yaw_amplitude_deg"}


def run(*argv):
    p = subprocess.run([sys.executable, "-m", "nibble_drake.cli", *argv],
                       capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


def test_suspension_static_json(capsys):
    assert main(["suspension-static", "--json"]) == 0
    out = capsys.readouterr().out
    data = json.loads(out)
    assert out.count("\n") == 1  # exactly one JSON object
    assert STATIC_KEYS <= set(data)
    assert all(math.isfinite(data[k]) for k in STATIC_KEYS)
    assert data["upper_joint_gap_mm"] < 0.1
    assert data["strut_force_N"] > 0  # the spring carries the corner
    labels = {m["label"] for m in data["modes"]}
    assert "loop closure (penalty)" in labels


def test_suspension_rig_json_and_plots(tmp_path):
    rc, out, err = run("suspension-rig", "--direction", "fore_aft", "--force-N", "200",
                       "--freq-hz", "1:20:0.5", "--toe", "free", "--json", "--out",
                       str(tmp_path))
    assert rc == 0, err
    data = json.loads(out)
    assert RIG_KEYS <= set(data)
    assert data["frequencies_hz"][0] == 1.0 and data["frequencies_hz"][-1] == 20.0
    assert len(data["frequencies_hz"]) == 39
    assert len(data["tie_rod_force_amplitude_N"]) == 39
    assert len(data["knuckle_yaw_amplitude_deg"]) == 39
    assert (tmp_path / "suspension_camber_toe_travel.png").stat().st_size > 1000
    assert (tmp_path / "suspension_rig_fore_aft_free.png").stat().st_size > 1000
    # the in-band toe mode is shown with the parameters that place it
    toe = [m for m in data["in_band_modes"] if m["label"] == "toe about kingpin"]
    assert toe and "suspension.tie_rod_stiffness" in toe[0]["sensitivities"]


def test_suspension_rig_amplitudes_scale_with_force(capsys):
    res = []
    for force in ("100", "300"):
        assert main(["suspension-rig", "--direction", "vertical", "--force-N", force,
                     "--freq-hz", "5,12", "--json"]) == 0
        res.append(json.loads(capsys.readouterr().out))
    for a, b in zip(res[0]["tie_rod_force_amplitude_N"], res[1]["tie_rod_force_amplitude_N"],
                    strict=True):
        assert b == pytest.approx(3 * a, rel=1e-9)


@pytest.mark.parametrize("argv,option", [
    (["--direction", "fore_aft", "--force-N", "-5"], "--force-N"),
    (["--direction", "fore_aft", "--freq-hz", "20:1:0.5"], "--freq-hz"),
    (["--direction", "fore_aft", "--freq-hz", "a:b:c"], "--freq-hz"),
    (["--direction", "sideways"], "--direction"),
    (["--direction", "vertical", "--toe", "welded"], "--toe"),
])
def test_suspension_rig_bad_input_exits_2(capsys, argv, option):
    with pytest.raises(SystemExit) as e:
        code = main(["suspension-rig", *argv])
        raise SystemExit(code)
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and option in err[0]
