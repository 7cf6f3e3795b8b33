"""The built-in calibrated F-150 (``--vehicle f150-calibrated``, issue 26): a second
vehicle next to the published one. It changes only the parameters its overlay names, each
inside its plausible range; on the fast paths it is critical where the truck was (75 mph,
13.8 Hz at 28 g) while the published vehicle is not; the published vehicle is untouched;
every command's ``--vehicle`` takes the name. The command reproducing the file and the
time-domain check are slow tests (the calibration's acceptance)."""

import json
import subprocess
import sys

import pytest
import yaml

from nibble_drake.analysis.calibration.evaluate import EvaluationCache, critical_speed
from nibble_drake.analysis.calibration.priors import load_priors
from nibble_drake.analysis.studies.vehicle_sensitivity import parameter_value
from nibble_drake.cli import main
from nibble_drake.vehicle import builtin_vehicle_path, load_vehicle, vehicle_to_dict


def _leaves(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_leaves(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


@pytest.fixture(scope="module")
def both():
    return load_vehicle(), load_vehicle("f150-calibrated")


def test_only_the_overlay_keys_change_each_inside_its_range(both):
    published, calibrated = both
    overlay = _leaves(yaml.safe_load(builtin_vehicle_path("f150-calibrated").read_text()))
    a, b = _leaves(vehicle_to_dict(published)), _leaves(vehicle_to_dict(calibrated))
    changed = {k for k in a if a[k] != b[k]}
    assert changed == set(overlay), changed ^ set(overlay)
    assert load_vehicle("f150") == published  # the published values, by name too
    priors = load_priors("f150", vehicle=published)
    for p in priors:  # every prior parameter (a derived factor too) inside its range
        setting = (parameter_value(calibrated, p.name) if p.kind == "absolute" else
                   parameter_value(calibrated, p.name) / parameter_value(published, p.name))
        assert p.low <= setting <= p.high, (p.name, setting, p.low, p.high)


def test_calibrated_is_critical_where_the_truck_was_and_the_published_is_not(both):
    published, calibrated = both
    cache = EvaluationCache()
    cal = critical_speed(calibrated, 28.0, cache=cache)
    pub = critical_speed(published, 28.0, cache=cache)
    assert abs(cal["critical_speed_mph"] - 75.0) <= 1.5 and not cal["on_edge"]
    assert abs(cal["frequency_hz"] - 13.8) <= 0.4
    assert pub["critical_speed_mph"] > 80.0  # the published model's gap, kept


def test_a_file_named_like_a_builtin_needs_a_directory_part(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "f150-calibrated").write_text("steering:\n  sw_inertia: 0.07\n")
    assert load_vehicle("./f150-calibrated").steering.sw_inertia == 0.07
    builtin = load_vehicle(str(builtin_vehicle_path("f150-calibrated")))
    assert load_vehicle("f150-calibrated").steering.sw_inertia == pytest.approx(
        builtin.steering.sw_inertia)
    assert builtin.steering.sw_inertia != 0.07


def test_vehicle_option_takes_the_name(capsys):
    assert main(["vehicle", "show", "--vehicle", "f150-calibrated", "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["name"].endswith("(calibrated)")
    assert shown["tire"]["relaxation_length"] > 0


@pytest.mark.slow
def test_calibrate_command_reproduces_the_builtin_vehicle(tmp_path):
    """``nibble-drake calibrate --facts thesis --time-domain-rig`` (the acceptance
    command and the time-domain rig step, ~10 min here) writes the overlay the built-in
    vehicle ships, to 5 % (the fit stops at xtol 1e-4 on
    finite differences: another machine's rounding may take another path to the same
    optimum, and the unidentified parameters sit on a flat prior-held valley: two start
    paths gave 0.342 and 0.359 m of relaxation length; the 90 % intervals are wider)."""
    p = subprocess.run([sys.executable, "-m", "nibble_drake.cli", "calibrate", "--facts",
                        "thesis", "--time-domain-rig", "--out", str(tmp_path), "--json"],
                       capture_output=True, text=True, timeout=1800)
    assert p.returncode == 0, p.stderr[-2000:]
    result = json.loads(p.stdout)
    assert result["valid"] and result["facts_met"]
    assert result["time_domain_rig"]["max_abs_error_after_hz"] <= 0.3
    made = _leaves(yaml.safe_load((tmp_path / "vehicle_overlay.yaml").read_text()))
    shipped = _leaves(yaml.safe_load(builtin_vehicle_path("f150-calibrated").read_text()))
    assert set(made) == set(shipped)
    for k in set(made) - {"name"}:
        assert made[k] == pytest.approx(shipped[k], rel=0.05), k




def _cli_json(*argv):
    p = subprocess.run([sys.executable, "-m", "nibble_drake.cli", *argv, "--json"],
                       capture_output=True, text=True, timeout=1800)
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads(p.stdout)


@pytest.mark.slow
def test_calibrated_vehicle_peaks_where_the_truck_did_in_the_time_domain():
    """Issue 26's final check, in the time domain (default iwan friction): the 28 g axle
    sweep peaks at 75 +- 1.5 mph (parabola through 72/75/78 mph; the 1 mph sweep of
    docs/calibration.md peaks at the 75 mph point) at 13.8 +- 0.4 Hz."""
    from nibble_drake import units

    sweep = _cli_json("sweep", "--speeds-mph", "72,75,78", "--imbalance-g", "28",
                      "--method", "time", "--vehicle", "f150-calibrated", "--jobs", "2")
    y0, y1, y2 = sweep["sw_accel_order1_dps2"]
    assert y1 > y0 and y1 > y2
    vertex = 75.0 + 1.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    assert abs(vertex - 75.0) <= 1.5
    radius = load_vehicle("f150-calibrated").tire.rolling_radius
    freq = units.mph_to_mps(vertex) / (2 * 3.141592653589793 * radius)
    assert abs(freq - 13.8) <= 0.4


@pytest.mark.slow
def test_calibrated_vehicle_rig_within_0p3_hz_of_eq_5_6_in_the_time_domain():
    """The other half of the final check: the steering rig's time-domain backbone within
    0.3 Hz of eq. 5.6 over 2-20 lbf (the plain fit missed it by 0.03 Hz at 15 lbf; the
    shipped vehicle is made with --time-domain-rig)."""
    rig = _cli_json("backbone", "--forces-lbf", "2,5,10,15,20", "--vehicle",
                    "f150-calibrated")
    assert rig["all_settled"]
    assert rig["max_abs_error_hz_2_to_20_lbf"] <= 0.3
