"""``--pressure-kpa-left/right`` (issue 29): kPa at the edge, one-line errors (exit 2) naming
the option, the locked-axle methods refused with unequal pressures."""

import json

import pytest

from nibble_drake.cli import main


@pytest.mark.parametrize("argv, option", [
    (["simulate", "--pressure-kpa-right", "20"], "--pressure-kpa-right"),
    (["simulate", "--pressure-kpa-left", "900"], "--pressure-kpa-left"),
    (["simulate", "--pressure-kpa-left", "-5"], "--pressure-kpa-left"),
    (["simulate", "--pressure-kpa-right", "soft"], "--pressure-kpa-right"),
    (["simulate", "--model", "corner", "--pressure-kpa-right", "200"], "--pressure-kpa-right"),
    (["sweep", "--speeds-mph", "75", "--method", "periodic", "--pressure-kpa-right", "170"],
     "--method periodic"),
    (["sweep", "--speeds-mph", "75", "--model", "standin-2dof", "--pressure-kpa-left", "200"],
     "--pressure-kpa-left"),
    (["population", "--imbalance-mean-g", "20", "--imbalance-sd-g", "5", "--n", "4",
      "--speeds-mph", "75", "--pressure-kpa-right", "170"], "--method periodic"),
])
def test_bad_pressure_options_exit_2_naming_the_option(capsys, argv, option):
    assert main([*argv, "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and option in lines[0] and "Traceback" not in captured.err


def test_equal_pressures_run_the_locked_axle_fast_path(capsys):
    """Both tires at 70 %: one rate for both wheels (a locked axle at a new speed/rate); the
    linear sweep runs and differs from the nominal tires'."""
    argv = ["sweep", "--speeds-mph", "75", "--method", "linear", "--json"]
    assert main(argv) == 0
    nominal = json.loads(capsys.readouterr().out)
    assert main([*argv, "--pressure-kpa-left", "168.92", "--pressure-kpa-right", "168.92"]) == 0
    soft = json.loads(capsys.readouterr().out)  # one JSON object
    a, b = nominal["sw_accel_order1_dps2"][0], soft["sw_accel_order1_dps2"][0]
    assert a > 0 and b > 0 and abs(b - a) > 1e-3 * a
