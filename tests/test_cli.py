"""The command line: JSON contract, one-line errors, exit codes."""

import json
import subprocess
import sys

import pytest

from nibble_drake.cli import main
from nibble_drake.commands.common import parse_grid
from nibble_drake.errors import InputError


def run(*argv):
    """Run the CLI in a subprocess (as a user would); return (rc, stdout, stderr)."""
    p = subprocess.run([sys.executable, "-m", "nibble_drake.cli", *argv],
                       capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


def test_vehicle_show_json_has_sections_in_si():
    rc, out, _ = run("vehicle", "show", "--json")
    assert rc == 0
    data = json.loads(out)  # exactly one JSON object
    for key in ("tire", "suspension", "steering", "friction", "sensors"):
        assert isinstance(data[key], dict)
    assert data["steering"]["pinion_radius"] == pytest.approx(0.007957)  # m, not mm
    assert data["suspension"]["geometry"]["lca_ball_joint"] == [-0.065, 0.412, 0.0]
    assert data["operating"]["speed"] == pytest.approx(33.528)  # m/s


@pytest.mark.parametrize("text,key", [
    ("steering:\n  sw_inertja: 0.06\n", "steering.sw_inertja"),
    ("suspension:\n  lca_mass: -8.3\n", "suspension.lca_mass"),
    ("tire:\n  contact_stiffness: .nan\n", "tire.contact_stiffness"),
    ("steering:\n  rack_mass: five\n", "steering.rack_mass"),
])
def test_vehicle_check_bad_file_exits_2_with_one_line(tmp_path, text, key):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    rc, out, err = run("vehicle", "check", str(f))
    assert rc == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and str(f) in lines[0]
    assert "Traceback" not in err


def test_vehicle_check_good_file(tmp_path, capsys):
    f = tmp_path / "good.yaml"
    f.write_text("steering:\n  sw_inertia: 0.07\n")
    assert main(["vehicle", "check", str(f), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["ok"] is True


def test_usage_error_is_one_line(capsys):
    assert main(["vehicle", "show", "--no-such-option"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1


def test_help_reads_well():
    rc, out, _ = run("--help")
    assert rc == 0 and "vehicle" in out and "--speed-mph" in out


def test_parse_grid():
    assert parse_grid("10:18:0.1", "--freq-hz").size == 81
    assert parse_grid("60:85:1", "--speeds-mph")[-1] == 85.0
    assert list(parse_grid("65,70,75", "--speeds-mph")) == [65.0, 70.0, 75.0]
    for bad in ("10:5:1", "1:2:0", "a:b:c", "1:2", "", "nan", "1,inf"):
        with pytest.raises(InputError, match="--freq-hz"):
            parse_grid(bad, "--freq-hz")
    with pytest.raises(InputError, match=">= 0"):
        parse_grid("-5", "--speeds-mph", minimum=0)
