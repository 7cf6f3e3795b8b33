"""The command line as a user meets it (issue 20): each item of the issue's "Why" as a test.

Errors come before any work (each refusal below is timed by a watchdog), options the
chosen model ignores are errors, exit codes are honest (docs/cli.md: 0 success, 1 internal
error, 2 bad input, 3 the work ran and failed), ``--version`` and bare ``nibble-drake``.
"""

import json
import signal
import time

import pytest

from nibble_drake import __version__
from nibble_drake.cli import EXIT_BAD_INPUT, EXIT_FAILED, main

LIMIT_S = 5.0


class _TooSlow(BaseException):
    pass


def _alarm(signum, frame):
    raise _TooSlow()


def refused(argv, capsys, needle, *, limit_s=LIMIT_S):
    """``main(argv)`` exits 2 within ``limit_s`` with one line naming ``needle``."""
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, limit_s)
    start = time.monotonic()
    try:
        rc = main([*argv, "--json"])
    except _TooSlow:
        pytest.fail(f"{argv!r}: still working after {limit_s:g} s instead of refusing")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    assert time.monotonic() - start < limit_s
    captured = capsys.readouterr()
    assert rc == EXIT_BAD_INPUT, captured.err
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], captured.err
    assert "Traceback" not in captured.err and "internal error" not in captured.err
    return lines[0]


# --------------------------------------------------------------- errors before the work
def test_simulate_speed_zero_is_refused_before_simulating(capsys):
    refused(["simulate", "--speed-mph", "0"], capsys, "--speed-mph")


def test_simulate_too_short_for_two_revolutions_is_refused_before_simulating(capsys):
    # 0.5 mph: the wheel turns at 0.29 Hz; 4 s hold fewer than two revolutions.
    refused(["simulate", "--speed-mph", "0.5"], capsys, "--duration-s")


def test_sensitivity_sobol_n_3_is_refused_before_the_variations(capsys):
    refused(["sensitivity", "--sobol-n", "3"], capsys, "--sobol-n")


@pytest.mark.parametrize("argv", [
    ["population", "--model", "standin-2dof", "--imbalance-mean-g", "15", "--imbalance-sd-g",
     "6", "--n", "5", "--seed", "-1"],
    ["steering-identify", "--seed", "-1"],
])
def test_negative_seed_is_bad_input_not_an_internal_error(argv, capsys):
    refused(argv, capsys, "--seed")


def test_diagnose_check_fractional_cases_is_refused(capsys):
    refused(["diagnose-check", "--cases", "2.5", "--seed", "0"], capsys, "--cases")


# ------------------------------------------------------ options the run would ignore
def test_sensitivity_params_with_all_params_is_refused(capsys):
    refused(["sensitivity", "--params", "steering.sw_inertia", "--all-params"], capsys,
            "--all-params")


def test_modes_animate_mode_without_out_is_refused(capsys):
    refused(["modes", "--animate-mode", "1"], capsys, "--animate-mode")


@pytest.mark.parametrize("option", ["--right-imbalance-g", "--right-imbalance-angle-deg"])
def test_simulate_corner_with_a_right_wheel_option_is_refused(option, capsys):
    refused(["simulate", "--model", "corner", option, "20"], capsys, option)


def test_sweep_standin_with_a_right_wheel_weight_is_refused(capsys):
    refused(["sweep", "--model", "standin-2dof", "--speeds-mph", "75",
             "--right-imbalance-g", "20"], capsys, "--right-imbalance-g")


@pytest.mark.parametrize("option,value", [("--round-trip-duration-s", "2"),
                                          ("--round-trip-friction", "linear")])
def test_tolerance_round_trip_options_without_round_trip_are_refused(option, value, capsys):
    refused(["tolerance", option, value], capsys, option)


# ------------------------------------------------------------------------- exit codes
def test_sweep_whose_every_case_failed_exits_3_with_its_json(capsys):
    rc = main(["sweep", "--model", "standin-2dof", "--speeds-mph", "70,75",
               "--standin-delay-s", "0.5", "--case-timeout-s", "0.05", "--json"])
    captured = capsys.readouterr()
    assert rc == EXIT_FAILED == 3
    data = json.loads(captured.out)  # the result is still one JSON object
    assert data["n_done"] == 0 and data["n_failed"] == 2
    assert "every case failed" in captured.err


# ---------------------------------------------------------------- --version, bare call
def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"nibble-drake {__version__}"


def test_bare_command_prints_the_help_and_exits_0(capsys):
    assert main([]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith("usage: nibble-drake") and "simulate" in captured.out
    assert captured.err == ""


@pytest.mark.parametrize("group", ["runs", "vehicle"])
def test_bare_command_group_prints_its_help_and_exits_0(group, capsys):
    assert main([group]) == 0
    assert capsys.readouterr().out.startswith(f"usage: nibble-drake {group}")


# ------------------------------------------------------- README's command table vs --help
def _readme_rows():
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = text.split("## Commands", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| `nibble-drake ")]
    out = []
    for row in rows:
        first = row.split("` |", 1)[0].lstrip("| `")
        out.append((first, set(re.findall(r"(?<![\w-])--[A-Za-z][\w-]*", row))))
    return out


def _command_of(usage):
    """The leaf command named at the start of a README usage line, and its parser."""
    import argparse

    from nibble_drake.cli import build_parser

    node, path = build_parser(), []
    for word in usage.split()[1:]:
        subs = [a for a in node._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs or word not in subs[0].choices:
            break
        node = subs[0].choices[word]
        path.append(word)
    return tuple(path), node


def test_readme_command_table_agrees_with_help(capsys):
    from cli_helpers import leaf_parsers

    from nibble_drake.cli import build_parser

    rows = _readme_rows()
    documented = {}
    for usage, options in rows:
        path, _ = _command_of(usage)
        assert path, f"README row names no command: {usage!r}"
        documented[path] = options
    assert set(documented) == {path for path, _ in leaf_parsers(build_parser())}, \
        "the README's command table and the parser list different commands"
    for path, options in documented.items():
        assert main([*path, "--help"]) == 0, path
        text = capsys.readouterr().out
        missing = sorted(o for o in options if o not in text)
        assert not missing, f"README row of {' '.join(path)} names options its --help " \
                            f"does not have: {missing}"


# ------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("grams,rc,verdict", [(5, 0, True), (28, EXIT_FAILED, False)])
def test_tire_hsu_json_round_trips_into_tolerance_hsu(grams, rc, verdict, tmp_path, capsys):
    # The case: tire-hsu over a grid, its JSON fed to tolerance --hsu. A 28 g
    # wheel weight fails the 400 deg/s^2 line (the admissible weight is ~20 g), 5 g passes;
    # a FAIL exits 3 and still prints the JSON.
    assert main(["tire-hsu", "--speeds-mph", "70:80:5", "--imbalance-g", str(grams),
                 "--json"]) == 0
    hsu = json.loads(capsys.readouterr().out)
    assert hsu["speeds_mph"] == [70.0, 75.0, 80.0]
    path = tmp_path / "hsu.json"
    path.write_text(json.dumps(hsu))
    assert main(["tolerance", "--speeds-mph", "70:80:5", "--method", "linear", "--hsu",
                 str(path), "--json"]) == rc
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert result["hsu"]["pass"] is verdict
    assert ("FAIL" in captured.err) is (not verdict)


# ---------------------------------------------------------------------- vehicle check
@pytest.mark.parametrize("text,key", [
    ("", "empty"),
    ("# only a comment\n", "empty"),
    # The upper ball joint on the lower one (ua_origin + uca_ball_joint = lca_ball_joint).
    ("suspension:\n  geometry:\n    uca_ball_joint: [-0.014, 0.313, -0.434]\n",
     "suspension.geometry.uca_ball_joint"),
    ("suspension:\n  geometry:\n    knuckle_upper_joint: [0.0, 0.0, 0.0]\n",
     "suspension.geometry.knuckle_upper_joint"),
    # A "kingpin" lying flat: the upper joint beside the lower one, not above it.
    ("suspension:\n  geometry:\n    ua_origin: [-0.051, 0.099, 0.0]\n"
     "    uca_ball_joint: [-0.3, 0.313, 0.0]\n", "kingpin"),
])
def test_vehicle_check_rejects_empty_and_degenerate_files(text, key, tmp_path, capsys):
    f = tmp_path / "v.yaml"
    f.write_text(text)
    line = refused(["vehicle", "check", str(f)], capsys, key)
    assert str(f) in line


# ------------------------------------------------------------------- text of the gap
def test_diagnose_check_text_says_why_a_rate_is_absent_and_prints_the_confusion():
    from nibble_drake.commands.gap import check_text

    text = check_text({"accuracy": 0.5, "false_alarm_rate": None, "n_cases": 2,
                       "confusion": {"tire_radius": {"tire_radius": 1},
                                     "rack_friction": {"unexplained": 1}}, "cases": []})
    assert "None" not in text
    assert "false_alarm_rate: n/a" in text
    assert "tire_radius -> tire_radius: 1" in text and "rack_friction -> unexplained: 1" in text


def test_diagnose_text_of_a_set_without_gap_has_no_empty_brackets():
    from nibble_drake.commands.gap import location_text

    text = location_text({"subsystem": "none", "channels": [], "speeds_mph": []})
    assert "(;" not in text and "[]" not in text
    assert location_text({"subsystem": "tire", "channels": ["a", "b"],
                          "speeds_mph": [60.0, 70.0]}) == \
        "location: tire (channels a, b; speeds 60, 70 mph)"


# ------------------------------------------------------------------------ vocabulary
@pytest.mark.parametrize("new,old,argv", [
    ("--force-n", "--force-N", ["suspension-rig", "--direction", "vertical", "--freq-hz",
                                "12"]),
    ("--threshold-dps2", "--threshold-deg-s2",
     ["population", "--model", "standin-2dof", "--imbalance-mean-g", "15",
      "--imbalance-sd-g", "6", "--n", "20", "--speeds-mph", "74:76:1"]),
])
def test_one_vocabulary_with_the_old_spelling_kept_for_one_release(new, old, argv, capsys):
    assert main([*argv, new, "300", "--json"]) == 0
    captured = capsys.readouterr()
    current = json.loads(captured.out)
    assert "deprecated" not in captured.err
    assert main([*argv, old, "300", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out) == current or argv[0] == "population"
    warning = [line for line in captured.err.splitlines() if "deprecated" in line]
    assert len(warning) == 1 and old in warning[0] and new in warning[0]
    if argv[0] == "population":
        assert current["threshold_dps2"] == 300.0


def test_backbone_keys_carry_si_unit_symbols_and_the_old_keys_for_one_release():
    from nibble_drake.commands.steering import DEPRECATED_KEYS, with_deprecated_keys

    new = {n: float(i) for i, n in enumerate(DEPRECATED_KEYS.values())}
    out = with_deprecated_keys(new)
    assert all(out[old] == out[n] for old, n in DEPRECATED_KEYS.items())
    assert out["deprecated_keys"] == DEPRECATED_KEYS
    assert not any(k.endswith(("_nm_per_rad", "_nm", "_j")) for k in new)


# --------------------------------------------------------------- no silently mixed data
def test_synth_measured_refuses_a_directory_holding_another_data_set(tmp_path, capsys):
    d = tmp_path / "D"
    base = ["synth-measured", "--effect", "none", "--out", str(d), "--json"]
    assert main([*base, "--seed", "1", "--runs", "4"]) == 0
    first = json.loads(capsys.readouterr().out)
    truth = (d / "truth.json").read_text()
    # A second truth into the same directory: refused before any work, nothing touched.
    line = refused([*base[:-1], "--seed", "2", "--runs", "2"], capsys, "--force")
    assert str(d) in line
    assert (d / "truth.json").read_text() == truth and len(list(d.glob("run*.json"))) == 4
    # --force replaces the data set whole: only the new runs and the new truth remain.
    assert main([*base, "--seed", "2", "--runs", "2", "--force"]) == 0
    second = json.loads(capsys.readouterr().out)
    assert sorted(p.name for p in d.iterdir()) == sorted(
        [*(f"{n}{ext}" for n in ("run00", "run01") for ext in (".json", ".csv")), "truth.json"])
    assert second["count"] == 2 and first["count"] == 4
    assert (d / "truth.json").read_text() != truth


def test_synth_measured_never_deletes_files_that_are_not_its_own(tmp_path, capsys):
    d = tmp_path / "D"
    d.mkdir()
    (d / "notes.txt").write_text("mine")
    refused(["synth-measured", "--effect", "none", "--seed", "1", "--runs", "2", "--out",
             str(d), "--force"], capsys, "notes.txt")
    assert (d / "notes.txt").read_text() == "mine"


# ---------------------------------------------------------------------------- resume
def test_sweep_resume_alone_resumes_and_a_mismatch_names_the_option(tmp_path, capsys):
    d = tmp_path / "D"
    assert main(["sweep", "--model", "standin-2dof", "--speeds-mph", "60:85:1",
                 "--imbalance-g", "10,20", "--out", str(d), "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    for case in sorted((d / "cases").glob("*.json"))[:5]:  # as if killed before them
        case.unlink()
    assert main(["sweep", "--resume", str(d), "--json"]) == 0
    resumed = json.loads(capsys.readouterr().out)
    assert resumed["n_computed"] == 5 and resumed["n_done"] == 52
    assert resumed["peaks"] == first["peaks"] and resumed["model"] == "standin-2dof"
    line = refused(["sweep", "--resume", str(d), "--speeds-mph", "60:80:1"], capsys,
                   "--speeds-mph")
    assert "60:85:1" in line
    refused(["sweep", "--resume", str(d), "--imbalance-g", "30"], capsys, "--imbalance-g")
    # An option restated at its default value is given: it differs from the stored one.
    line = refused(["sweep", "--resume", str(d), "--model", "axle"], capsys, "--model")
    assert "standin-2dof" in line


def test_sweep_resume_of_a_study_made_before_options_json_takes_its_grid_from_the_manifest(
        tmp_path, capsys):
    d = tmp_path / "D"
    assert main(["sweep", "--model", "standin-2dof", "--speeds-mph", "60:64:2",
                 "--imbalance-g", "10,20", "--out", str(d), "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    (d / "options.json").unlink()  # as an older version left it
    for case in sorted((d / "cases").glob("*.json"))[:2]:
        case.unlink()
    assert main(["sweep", "--resume", str(d), "--json"]) == 0
    resumed = json.loads(capsys.readouterr().out)
    assert resumed["n_computed"] == 2 and resumed["speeds_mph"] == [60.0, 62.0, 64.0]
    assert resumed["peaks"] == first["peaks"]
    # What the manifest does not hold by name is still checked (by its hash of them).
    refused(["sweep", "--resume", str(d), "--standin-delay-s", "0.01"], capsys, "--resume")


def test_sweep_without_speeds_and_without_resume_is_refused(capsys):
    refused(["sweep"], capsys, "--speeds-mph")


# -------------------------------------------------------------- optima on the grid's end
def test_sweep_critical_speed_on_the_grid_end_carries_a_caveat(capsys):
    # The stand-in peaks near 75 mph: on 70:74:2 the maximum is the last speed.
    assert main(["sweep", "--model", "standin-2dof", "--speeds-mph", "70:74:2",
                 "--json"]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert data["critical_speed_mph"] == 74.0
    assert len(data["caveats"]) == 1 and "grid end" in data["caveats"][0]
    assert "widen --speeds-mph" in captured.err
    assert main(["sweep", "--model", "standin-2dof", "--speeds-mph", "70:80:1",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["caveats"] == []


def test_sensitivity_optima_on_the_grid_end_carry_caveats(capsys):
    assert main(["sensitivity", "--params", "steering.sw_inertia", "--speeds-mph", "70:76:3",
                 "--method", "linear", "--gradients", "varied", "--json"]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert data["base_on_edge"] is True
    assert all(r["critical_speed_at_grid_end"] for r in data["parameters"])
    assert len(data["caveats"]) == 2 and all("grid end" in c for c in data["caveats"])
    assert "caveat" in captured.err


def test_simulate_window_inside_the_start_up_transient_carries_a_caveat():
    # The window rule that decides the caveat (the text is added by simulate when the
    # window starts before TRANSIENT_S; a run is not repeated here to keep the suite fast).
    from nibble_drake.commands.simulate import TRANSIENT_S, analysis_window
    from nibble_drake.vehicle import load_vehicle

    truck = load_vehicle()
    assert analysis_window(truck, 75.0, 0.5) == 0.0 < TRANSIENT_S  # the case
    assert analysis_window(truck, 75.0, 4.0) >= TRANSIENT_S  # the default run


def test_every_logged_channel_has_its_si_unit_in_the_csv_column_name():
    from nibble_drake.analysis.time_domain.vehicle_run import LOGGED, PER_SIDE
    from nibble_drake.commands.simulate import channel_unit

    units = {n: channel_unit(n) for n in (*LOGGED, *PER_SIDE)}
    assert units["sw_angular_acceleration"] == "rad_per_s2"
    assert units["tie_rod_force"] == units["hub_force"] == units["rack_force"] == "N"
    assert units["toe_angle"] == units["wheel_angle"] == "rad"
    assert units["knuckle_yaw_rate"] == units["pinion_angular_rate"] == "rad_per_s"
    assert units["rack_acceleration"] == units["uca_acceleration"] == "m_per_s2"


# ------------------------------------------------------- --out: the data behind each plot
def _csv_header(path):
    from pathlib import Path

    return Path(path).read_text().splitlines()[0].split(",")


@pytest.mark.parametrize("argv,csv_names", [
    (["suspension-rig", "--direction", "vertical", "--freq-hz", "5,12"],
     ["suspension_rig_vertical_free.csv", "suspension_camber_toe_travel.csv"]),
    (["tolerance", "--speeds-mph", "70:80:5", "--method", "linear"], ["tolerance.csv"]),
    (["campbell", "--speeds-mph", "70,80"], ["campbell.csv"]),
])
def test_out_writes_the_data_behind_every_plot_with_units_in_the_columns(argv, csv_names,
                                                                          tmp_path, capsys):
    assert main([*argv, "--out", str(tmp_path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    files = data.get("files", []) + data.get("plots", [])
    for name in csv_names:
        path = tmp_path / name
        assert str(path) in files
        header = _csv_header(path)
        # every column but a mode's label carries its unit: a suffix like _hz, _N, _deg
        assert all("_" in h for h in header), header
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert pngs and all(str(tmp_path / p) in files for p in pngs)


def test_out_says_where_it_wrote(tmp_path, capsys):
    assert main(["tolerance", "--speeds-mph", "70:80:5", "--method", "linear", "--out",
                 str(tmp_path), "--json"]) == 0
    captured = capsys.readouterr()
    said = [line for line in captured.err.splitlines() if " wrote " in line]
    assert len(said) == 1 and str(tmp_path) in said[0]
    assert "tolerance.csv" in said[0] and "tolerance.png" in said[0]
    json.loads(captured.out)  # stdout: still exactly the one JSON object


# ------------------------------------------------------------------ file permissions
def _modes(directory):
    import stat

    return {p.relative_to(directory).as_posix(): stat.S_IMODE(p.stat().st_mode)
            for p in directory.rglob("*") if p.is_file() and not p.name.startswith(".")}


@pytest.mark.parametrize("argv", [
    ["sweep", "--model", "standin-2dof", "--speeds-mph", "70,75"],
    ["synth-measured", "--effect", "none", "--seed", "1", "--runs", "2"],
])
def test_written_files_all_have_the_same_permissions(argv, tmp_path, capsys):
    d = tmp_path / "D"
    assert main([*argv, "--out", str(d), "--json"]) == 0
    capsys.readouterr()
    modes = _modes(d)
    assert len(modes) >= 4 and len(set(modes.values())) == 1, modes


def test_steering_identify_output_round_trips_into_vehicle_check(tmp_path, capsys):
    # The fit itself takes a minute; its output format is what must round-trip: the fitted
    # sections (here the F-150's own values) as the vehicle file the JSON carries.
    from nibble_drake.commands.steering import vehicle_file_text
    from nibble_drake.vehicle import load_vehicle

    truck = load_vehicle()
    iw = truck.friction.iwan
    fitted = {"friction.iwan": {"element_stiffness": list(iw.element_stiffness),
                                "stiffness": iw.stiffness, "breakaway": iw.breakaway,
                                "residual_stiffness": iw.residual_stiffness},
              "steering": {"column_bearing_damping":
                           truck.steering.column_bearing_damping * 1.1}}
    f = tmp_path / "fitted.yaml"
    f.write_text(vehicle_file_text(fitted))
    assert main(["vehicle", "check", str(f), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["ok"] is True
    loaded = load_vehicle(f)
    assert loaded.steering.column_bearing_damping == \
        truck.steering.column_bearing_damping * 1.1
    assert list(loaded.friction.iwan.element_stiffness) == list(iw.element_stiffness)


def test_population_resume_alone_resumes_and_a_mismatch_names_the_option(tmp_path, capsys):
    d = tmp_path / "P"
    assert main(["population", "--model", "standin-2dof", "--imbalance-mean-g", "15",
                 "--imbalance-sd-g", "6", "--n", "30", "--speeds-mph", "70:80:1",
                 "--out", str(d), "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    for case in sorted((d / "cases").glob("*.json"))[:4]:
        case.unlink()
    assert main(["population", "--resume", str(d), "--json"]) == 0
    resumed = json.loads(capsys.readouterr().out)
    assert resumed["n_computed"] == 4 and resumed["n"] == 30
    assert resumed["percentiles"] == first["percentiles"]
    refused(["population", "--resume", str(d), "--n", "40"], capsys, "--n")


def test_population_without_its_required_options_is_refused(capsys):
    refused(["population", "--n", "5", "--imbalance-sd-g", "2"], capsys, "--imbalance-mean-g")


def test_tire_hsu_json_round_trips_into_simulate_hsu(tmp_path, capsys):
    # The 28 g wheel weight measured on the HSU rig, then driving the corner: the same
    # order-1 steering-wheel acceleration as the weight itself (1.2 % apart: the HSU force
    # is the blocked force, the tire on the car moves with its hub).
    assert main(["tire-hsu", "--speed-mph", "75", "--imbalance-g", "28", "--json"]) == 0
    path = tmp_path / "hsu.json"
    path.write_text(capsys.readouterr().out)
    run = ["simulate", "--model", "corner", "--duration-s", "1.5", "--json"]
    assert main([*run, "--hsu", str(path)]) == 0
    via_hsu = json.loads(capsys.readouterr().out)
    assert main([*run, "--imbalance-g", "28"]) == 0
    direct = json.loads(capsys.readouterr().out)
    assert via_hsu["hsu"] == str(path)
    assert via_hsu["sw_accel_order1_dps2"] == pytest.approx(direct["sw_accel_order1_dps2"],
                                                            rel=0.05)
    refused([*run[:-1], "--hsu", str(path), "--imbalance-g", "28"], capsys, "--imbalance-g")


@pytest.mark.parametrize("argv,option", [
    (["sweep", "--model", "corner", "--method", "periodic", "--speeds-mph", "75",
      "--duration-s", "2"], "--duration-s"),
    (["sweep", "--model", "standin-2dof", "--speeds-mph", "75", "--leaf", "python"], "--leaf"),
    (["sweep", "--model", "standin-2dof", "--speeds-mph", "75", "--friction", "iwan"],
     "--friction"),
    (["population", "--imbalance-mean-g", "15", "--imbalance-sd-g", "6", "--n", "5",
      "--accuracy", "1e-4"], "--accuracy"),  # population's default method is periodic
])
def test_options_the_chosen_model_or_method_ignores_are_refused(argv, option, capsys):
    refused(argv, capsys, option)


@pytest.mark.parametrize("argv,option", [
    (["frf", "--input", "tie_rod_force", "--output", "sw_accel", "--imbalance-g", "20"],
     "--imbalance-g"),  # frf's friction is stuck by default
    (["campbell", "--imbalance-g", "20"], "--imbalance-g"),
    (["modes", "--friction-state", "stuck", "--imbalance-g", "20"], "--imbalance-g"),
    (["modes", "--speed-mph", "0", "--friction-state", "operating"], "--friction-state"),
])
def test_linear_commands_refuse_what_the_friction_state_ignores(argv, option, capsys):
    refused(argv, capsys, option)


@pytest.mark.parametrize("argv,option", [
    (["sweep", "--model", "standin-2dof", "--speeds-mph", "75", "--method", "time"],
     "--method"),  # its default value, restated: still an option the stand-in ignores
    (["sweep", "--model", "standin-2dof", "--speeds-mph", "75", "--condition=road"],
     "--condition"),
    (["sweep", "--model", "standin-2dof", "--speeds-mph", "75", "--imbalance-angle", "0"],
     "--imbalance-angle-deg"),  # an abbreviation argparse accepts counts as given
    (["population", "--model", "standin-2dof", "--imbalance-mean-g", "15",
      "--imbalance-sd-g", "6", "--n", "5", "--method", "periodic"], "--method"),
])
def test_an_ignored_option_restated_at_its_default_is_still_refused(argv, option, capsys):
    refused(argv, capsys, option)


# ----------------------------------------------------------- no silently mixed data sets
def _synth(d, seed, runs, capsys, effect="none"):
    assert main(["synth-measured", "--effect", effect, "--seed", str(seed), "--runs",
                 str(runs), "--out", str(d), "--json"]) == 0
    capsys.readouterr()


@pytest.mark.parametrize("command", [["runs", "check"], ["diagnose"]])
def test_a_directory_mixing_two_data_sets_is_refused(command, tmp_path, capsys):
    a, b = tmp_path / "A", tmp_path / "B"
    _synth(a, 1, 3, capsys)
    _synth(b, 2, 2, capsys, effect="driver_hands")
    ids = {json.loads((d / "run00.json").read_text())["data_set"] for d in (a, b)}
    assert len(ids) == 2  # one id per data set, on every run and in its key
    assert json.loads((a / "truth.json").read_text())["data_set"] in ids
    # Copied by hand over the first set's run00 (the 6 + 2 runs of two truths):
    for ext in (".json", ".csv"):
        (a / f"run00{ext}").write_bytes((b / f"run00{ext}").read_bytes())
    line = refused([*command, str(a)], capsys, "more than one data set")
    assert str(a) in line and "run00.json" in line
    # The runs of one data set, or runs given one by one, are the user's choice: accepted.
    assert main(["runs", "check", str(b), "--json"]) == 0
    assert main(["runs", "check", str(a / "run00.json"), str(a / "run01.json"),
                 "--json"]) == 0
    capsys.readouterr()


def test_run_files_written_anywhere_have_the_mode_of_a_plain_file(tmp_path):
    import stat

    from nibble_drake.analysis.gap.checks.synth import synth_runs
    from nibble_drake.analysis.gap.io.runs import load_run, write_run
    from nibble_drake.files import default_file_mode
    from nibble_drake.vehicle import load_vehicle

    runs, _ = synth_runs(effect="none", seed=1, runs="2", vehicle=load_vehicle(None))
    path = write_run(runs[0], tmp_path / "r")
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    for p in (path, path.with_suffix(".csv"), plain):
        assert stat.S_IMODE(p.stat().st_mode) == default_file_mode() != 0o600, p
    assert load_run(path).name == "r"


def test_a_diagnosis_whose_numerics_fail_exits_3_not_internal_error(tmp_path, capsys,
                                                                   monkeypatch):
    import numpy as np

    import nibble_drake.analysis.gap.fit.diagnose as diagnose_module

    _synth(tmp_path / "D", 1, 2, capsys)

    def singular(*_a, **_k):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(diagnose_module, "diagnosis_of", singular)
    rc = main(["diagnose", str(tmp_path / "D"), "--json"])
    captured = capsys.readouterr()
    assert rc == EXIT_FAILED, captured.err
    assert captured.out == "" and "internal error" not in captured.err
    assert "could not run" in captured.err and "Singular matrix" in captured.err
    # A programming error stays an internal error (exit 1): only numerics are "failed".
    monkeypatch.setattr(diagnose_module, "diagnosis_of", lambda *a, **k: {}["missing"])
    assert main(["diagnose", str(tmp_path / "D"), "--json"]) == 1
    capsys.readouterr()
