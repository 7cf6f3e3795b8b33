"""Issue 26's groundwork: the facts and the prior as data, and the fast evaluation of each.

The loaders' round trips and errors (each naming the file, the fact or parameter and the
key), the built-in thesis facts against the thesis's own law (eq. 5.6) and the project's
sensitivity table, the built-in prior against the vehicle, and the evaluation against
independent paths: the ``sweep`` command's per-speed fast path (its own linearisation per
speed) for the critical speed and the tie-rod force, the ``sensitivity`` study's sweep for
a variation, the stuck-friction rig for the friction option. Fast (< 60 s).
"""

import dataclasses as dc
import importlib.util
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from nibble_drake import units
from nibble_drake.analysis.calibration import evaluate as ev
from nibble_drake.analysis.calibration.facts import (
    KINDS,
    dump_facts,
    load_facts,
    parse_facts,
)
from nibble_drake.analysis.calibration.priors import (
    CLASSES,
    dump_priors,
    load_priors,
    parse_priors,
    vehicle_at,
)
from nibble_drake.errors import InputError
from nibble_drake.systems.friction import empirical_resonance_hz

THESIS_FACTS = ("critical_speed_28g", "critical_frequency_28g", "rig_resonance_2lbf",
                "rig_resonance_20lbf", "tie_rod_force_75mph_28g", "variation_column_damping",
                "variation_sw_inertia", "variation_friction_stiffness",
                "variation_torsion_bar")

GOOD_FACT = {"name": "sw_75", "kind": "order1_amplitude", "channel": "sw_accel",
             "conditions": {"speed_mph": 75, "imbalance_g": 28}, "value": 400.0,
             "uncertainty": 40.0, "unit": "deg/s^2", "source": "a test campaign",
             "status": "measured"}


def _text(*facts):
    return yaml.safe_dump({"format": "nibble-facts/1", "facts": list(facts)})


@pytest.fixture(scope="module")
def thesis():
    return load_facts("thesis")


@pytest.fixture(scope="module")
def cache():
    return ev.EvaluationCache()


# ------------------------------------------------------------------ the facts format
def test_thesis_facts_each_have_a_source_and_a_status(thesis):
    assert set(THESIS_FACTS) <= set(thesis.names())
    assert Path(thesis.source).name == "facts_thesis.yaml"
    assert Path(thesis.source).parent.name == "vehicles"  # shipped by vehicles/*.yaml
    for f in thesis:
        assert f.kind in KINDS
        assert f.status in ("measured", "derived")
        # a section of the thesis and a line of its text (thesis.txt)
        assert re.search(r"(?i)\b(ch\. \d|abstract)", f.source) and "l. " in f.source, f.name
        if f.status == "derived":
            assert len(f.note) > 40, f.name
        if f.is_qualitative:
            assert f.value is None and f.variation is not None and f.holdout
        else:
            assert f.value > 0 and f.uncertainty > 0
    assert thesis["tie_rod_force_75mph_28g"].status == "derived"
    assert thesis["critical_speed_28g"].status == "measured"
    assert {f.name for f in thesis.held_out()} == {n for n in THESIS_FACTS if "variation" in n}
    assert "tie_rod_force_75mph_28g" in {f.name for f in thesis.fitted()}


def test_round_trip_through_text_and_a_file(thesis, tmp_path):
    again = parse_facts(dump_facts(thesis), source="dumped")
    assert again.facts == thesis.facts and again.name == "thesis"
    path = tmp_path / "mine.yaml"
    path.write_text(_text(GOOD_FACT, {**GOOD_FACT, "name": "sw_75_gauge", "kind":
                                      "tie_rod_force", "channel": "tie_rod_force",
                                      "gauge": True, "unit": "lbf"}))
    mine = load_facts(path)
    assert mine.names() == ["sw_75", "sw_75_gauge"] and mine["sw_75_gauge"].gauge
    assert load_facts(path).facts == parse_facts(dump_facts(mine)).facts
    f = mine["sw_75"]
    assert f.speed_mps == pytest.approx(75 * units.MPH_TO_MPS)
    assert f.imbalance_kg == pytest.approx(0.028)
    assert f.to_si(f.value) == pytest.approx(math.radians(400.0))


@pytest.mark.parametrize("change, key, expected", [
    ({"kind": "resonance"}, "kind", "expected one of critical_speed"),
    ({"value": None}, "value", "expected a finite number"),
    ({"value": "DROP"}, "value", "missing"),
    ({"uncertainty": "DROP"}, "uncertainty", "missing"),
    ({"uncertainty": 0.0}, "uncertainty", "expected a positive number"),
    ({"unit": "mph"}, "unit", "expected deg/s^2 or rad/s^2"),
    ({"channel": "steering_wheel"}, "channel", "expected one of sw_accel"),
    ({"status": "guessed"}, "status", "expected one of measured, derived"),
    ({"status": "derived"}, "note", "expected a non-empty text"),
    ({"source": ""}, "source", "expected a non-empty text"),
    ({"conditions": {"speed_mph": 75}}, "conditions.imbalance_g", "missing"),
    ({"conditions": {"speed_mph": 75, "imbalance_g": 28, "speed_range": [1, 2]}},
     "speed_range", "unknown key"),
    ({"valeu": 3.0}, "valeu", "did you mean 'value'"),
    ({"expect": "decrease"}, "expect", "only with variation"),
    ({"variation": {"parameter": "steering.no_such_key", "scale": 1.2},
      "change": "relative"}, "variation.parameter", "not a numeric vehicle parameter"),
    ({"variation": {"parameter": "steering.sw_inertia", "scale": 1.2}}, "change",
     "expected one of relative, difference"),
])
def test_bad_facts_name_the_file_the_fact_and_the_key(tmp_path, change, key, expected):
    raw = dict(GOOD_FACT)
    for k, v in change.items():
        if v == "DROP":
            raw.pop(k)
        else:
            raw[k] = v
    path = tmp_path / "bad.yaml"
    path.write_text(_text(raw))
    with pytest.raises(InputError) as e:
        load_facts(path)
    msg = str(e.value)
    assert str(path) in msg and "'sw_75'" in msg and key in msg and expected in msg, msg


def test_bad_files_are_refused(tmp_path):
    with pytest.raises(InputError, match="format: expected nibble-facts/1"):
        parse_facts(yaml.safe_dump({"format": "facts/0", "facts": [GOOD_FACT]}))
    with pytest.raises(InputError, match="used twice"):
        parse_facts(_text(GOOD_FACT, GOOD_FACT))
    with pytest.raises(InputError, match="expected a non-empty list"):
        parse_facts(_text())
    with pytest.raises(InputError, match="no built-in fact set|cannot read"):
        load_facts(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: [")
    with pytest.raises(InputError, match=f"{bad}: not valid YAML"):
        load_facts(bad)


def test_the_rig_facts_are_eq_5_6_and_the_derived_force_is_what_it_needs_at_13_8_hz(
        thesis, vehicle):
    law = vehicle.friction.thesis
    rig = [f for f in thesis if f.kind == "rig_resonance"]
    assert len(rig) >= 4
    forces = sorted(f.conditions["force_lbf"] for f in rig)
    assert forces[0] >= 2 and forces[-1] <= 20 and forces[-1] - forces[0] >= 15
    for f in rig:
        assert f.value == pytest.approx(float(empirical_resonance_hz(f.force_n, law)), abs=6e-4)
    force = thesis["tie_rod_force_75mph_28g"]
    f_crit = thesis["critical_frequency_28g"].value
    assert float(empirical_resonance_hz(force.to_si(force.value), law)) == pytest.approx(
        f_crit, abs=0.01)
    assert force.conditions["speed_mph"] == thesis["critical_speed_28g"].value


def test_the_variations_are_the_thesis_four_of_the_sensitivity_table(thesis):
    from nibble_drake.analysis.studies.vehicle_sensitivity import THESIS_VARIATIONS

    table = {name: (pct, fig) for name, pct, fig, _ in THESIS_VARIATIONS}
    facts = [f for f in thesis if f.variation is not None]
    assert len(facts) == 4 and {f.variation.parameter for f in facts} == set(table)
    for f in facts:
        pct, fig = table[f.variation.parameter]
        assert abs(f.variation.scale - 1) * 100 == pytest.approx(pct)
        assert f"Fig. {fig}" in f.source


# ------------------------------------------------------------------ the prior
def test_builtin_prior_names_the_drivers_with_ranges_classes_and_reasons(vehicle):
    from nibble_drake.analysis.gap.model.param_effects import valid_parameter

    priors = load_priors("f150")
    assert 10 <= len(priors) <= 25
    drivers = {"steering.sw_inertia", "friction.iwan.stiffness_scale",
               "suspension.tie_rod_stiffness", "suspension.kingpin_inertia",
               "tire.cornering_stiffness", "tire.rolling_radius", "tire.aligning_stiffness",
               "tire.relaxation_length", "steering.column_bearing_damping",
               "steering.torsion_bar_stiffness", "sensors.strain_gauge_gain"}
    assert drivers <= set(priors.names())
    for p in priors:
        assert p.uncertainty_class in CLASSES and len(p.reason) > 40 and p.source
        assert p.low < p.high and p.contains(p.nominal)
        if p.kind == "scale" and not p.name.startswith("sensors."):
            assert valid_parameter(p.name, vehicle) == p.name  # the diagnosis's names
    again = parse_priors(dump_priors(priors), source="dumped")
    assert again.priors == priors.priors
    p = priors["suspension.tie_rod_stiffness"]
    assert p.value_at(2.0) == pytest.approx(1.3e6)
    changed = vehicle_at(vehicle, priors, {p.name: 2.0, "tire.aligning_stiffness": 1000.0,
                                           "friction.iwan.stiffness_scale": 1.2})
    assert changed.suspension.tie_rod_stiffness == pytest.approx(1.3e6)
    assert changed.tire.aligning_stiffness == 1000.0
    assert changed.friction.iwan.residual_stiffness == pytest.approx(
        1.2 * vehicle.friction.iwan.residual_stiffness)


@pytest.mark.parametrize("entry, expected", [
    ({"name": "steering.sw_inertai", "scale": [0.8, 1.2]},
     "'steering.sw_inertai' is not a numeric parameter of the vehicle (did you mean "
     "'steering.sw_inertia'?)"),
    ({"name": "steering.sw_inertia", "scale": [1.1, 1.2]}, "scale: expected 0 < low <= 1"),
    ({"name": "tire.aligning_stiffness", "scale": [0.5, 2.0]}, "the published value is 0"),
    ({"name": "steering.sw_inertia", "scale": [0.8, 1.2], "absolute": [0.0, 1.0]},
     "exactly one of scale"),
    ({"name": "steering.sw_inertia", "scale": [0.8, 1.2], "class": "guess"},
     "class: expected one of measured, estimated, tuned"),
    ({"name": "steering.sw_inertia", "scale": [0.8, 1.2], "reason": ""}, "reason"),
    ({"name": "steering.pinion_radius", "scale": [0.5, 1.0]},
     "the low end 0.5 is not a valid vehicle"),
])
def test_bad_priors_name_the_file_the_parameter_and_the_key(tmp_path, entry, expected):
    raw = {"class": "measured", "reason": "a reason", "source": "a source", **entry}
    path = tmp_path / "priors.yaml"
    path.write_text(yaml.safe_dump({"format": "nibble-priors/1", "parameters": [raw]}))
    with pytest.raises(InputError) as e:
        load_priors(path)
    msg = str(e.value)
    assert str(path) in msg and f"'{entry['name']}'" in msg and expected in msg, msg


# ------------------------------------------------------------------ evaluation
def test_critical_speed_is_the_sweep_commands_fast_path_on_the_same_grid(vehicle, thesis,
                                                                          cache):
    """The coarse + refined search equals the vertex of the ``sweep`` command's own
    1 mph periodic sweep over the whole range (its per-speed linearisation)."""
    from nibble_drake.analysis.studies.sensitivity import speed_sweep_metrics
    from nibble_drake.analysis.studies.vehicle_case import speed_case
    from nibble_drake.vehicle import dump_vehicle

    fact = thesis["critical_speed_28g"]
    mph = ev.evaluate_fact(vehicle, fact, cache=cache)
    lo, hi = fact.speed_range_mph
    grid = np.arange(lo, hi + 0.5, 1.0)
    text = dump_vehicle(vehicle)
    sweep = [speed_case(speed_mph=float(s), imbalance_g=fact.imbalance_g, vehicle_yaml=text,
                        model="axle", method="periodic")["sw_accel_deg_s2"] for s in grid]
    m = speed_sweep_metrics(grid, sweep)
    assert mph == pytest.approx(m["critical_speed_mph"], abs=1e-6)
    c = ev.critical_speed(vehicle, fact.imbalance_g, speed_range_mph=(lo, hi), cache=cache)
    assert c["peak_dps2"] == pytest.approx(m["peak"], rel=1e-9) and not c["on_edge"]
    assert len(c["speeds_mph"]) < grid.size  # the refinement computed fewer points
    assert 83.0 < mph < 86.0  # docs/analysis.md: the iwan axle peaks at 84-85 mph
    hz = ev.evaluate_fact(vehicle, thesis["critical_frequency_28g"], cache=cache)
    assert hz == pytest.approx(units.wheel_frequency_hz(units.mph_to_mps(mph),
                                                        vehicle.tire.rolling_radius))


def test_road_amplitudes_agree_with_the_sweep_case_and_the_gauge_scales(vehicle, thesis,
                                                                         cache):
    from nibble_drake.analysis.studies.vehicle_case import speed_case
    from nibble_drake.vehicle import dump_vehicle

    fact = thesis["tie_rod_force_75mph_28g"]
    case = speed_case(speed_mph=75.0, imbalance_g=28.0, vehicle_yaml=dump_vehicle(vehicle),
                      model="axle", method="periodic")
    n = ev.evaluate_fact(vehicle, fact, cache=cache)
    assert n == pytest.approx(case["tie_rod_force_order1_N"], rel=1e-9)
    assert 50.0 < n < 66.0  # docs/analysis.md: 58.2 N, 71-75 % of the needed force
    mine = parse_facts(_text(
        GOOD_FACT,
        {**GOOD_FACT, "name": "gauge_lbf", "kind": "tie_rod_force", "gauge": True,
         "unit": "lbf", "channel": "tie_rod_force"},
        {**GOOD_FACT, "name": "t1h", "channel": "t1h", "unit": "N"},
        {**{k: v for k, v in GOOD_FACT.items() if k != "channel"}, "name": "sw_per_force",
         "kind": "ratio", "numerator": "sw_accel", "denominator": "tie_rod_force",
         "unit": "-", "value": 0.5, "uncertainty": 0.1}))
    sw = ev.evaluate_fact(vehicle, mine["sw_75"], cache=cache)
    assert sw == pytest.approx(case["sw_accel_deg_s2"], rel=1e-9)
    assert ev.evaluate_fact(vehicle, mine["t1h"], cache=cache) == pytest.approx(
        case["t1h_N"], rel=1e-9)
    assert ev.evaluate_fact(vehicle, mine["sw_per_force"], cache=cache) == pytest.approx(
        math.radians(sw) / n, rel=1e-9)
    doubled = dc.replace(vehicle, sensors=dc.replace(vehicle.sensors, strain_gauge_gain=2.0))
    assert ev.evaluate_fact(doubled, mine["gauge_lbf"], cache=cache) == pytest.approx(
        2 * n / units.LBF_TO_N, rel=1e-9)
    assert ev.evaluate_fact(doubled, fact, cache=cache) == pytest.approx(n, rel=1e-9)


def test_rig_resonance_follows_eq_5_6_and_the_friction_option(vehicle, thesis, cache):
    rig = [f for f in thesis if f.kind == "rig_resonance"]
    iwan = [ev.evaluate_fact(vehicle, f, cache=cache) for f in rig]
    assert max(abs(m - f.value) for m, f in zip(iwan, rig, strict=True)) < 0.3
    assert all(np.diff(iwan) < 0)  # softening
    stuck = [ev.evaluate_fact(vehicle, f, cache=cache, friction="linear") for f in rig[:2]]
    assert stuck[0] == pytest.approx(stuck[1], abs=1e-3) and stuck[0] > 22.0  # 23.2 Hz


def test_variation_equals_the_sensitivity_sweep_and_every_fact_evaluates(vehicle, thesis,
                                                                         cache):
    """Torsion bar +20 %: the relative change of the peak equals the ``sensitivity``
    study's sweep metrics (its own 1 mph sweep); then the whole thesis set, timed."""
    import time

    from nibble_drake.analysis.studies.vehicle_sensitivity import sweep_metrics

    fact = thesis["variation_torsion_bar"]
    grid = tuple(float(s) for s in range(60, 91))
    base = sweep_metrics(vehicle, speeds_mph=grid)["peak_sw_accel_dps2"]
    changed = sweep_metrics(ev.changed_vehicle(vehicle, fact.variation),
                            speeds_mph=grid)["peak_sw_accel_dps2"]
    model = ev.evaluate_fact(vehicle, fact, cache=cache)
    assert model == pytest.approx(changed / base - 1, abs=1e-9)
    assert fact.agrees(model) == (abs(model) <= fact.threshold)
    start = time.perf_counter()
    rows = ev.evaluate_facts(vehicle, thesis, cache=ev.EvaluationCache())
    seconds = time.perf_counter() - start
    assert [r["name"] for r in rows] == thesis.names()
    assert all(r["error"] is None and math.isfinite(r["model"]) for r in rows), rows
    assert all((r["residual"] is None) == (r["value"] is None) for r in rows)
    print(f"every thesis fact on the published vehicle: {seconds:.1f} s")


def test_the_calibration_room_imports_only_what_its_docstring_allows():
    spec = importlib.util.spec_from_file_location(
        "import_graph_rules", Path(__file__).with_name("test_import_graph.py"))
    rules = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(rules)
    graph = rules.import_graph()
    allowed = {"signals", "linear", "periodic", "time_domain", "identification", "studies",
               "calibration", ""}
    mods = [m for m in graph if rules.analysis_room(m) == "calibration"]
    assert {f"nibble_drake.analysis.calibration{m}" for m in
            ("", ".facts", ".priors", ".evaluate")} <= set(mods)  # the graph sees them
    for m in mods:
        for dst in graph[m]:
            if rules.layer(dst) == "analysis":
                assert rules.analysis_room(dst) in allowed, (m, dst)
            assert rules.layer(dst) not in ("commands", "cli"), (m, dst)
    for src, deps in graph.items():
        if any(rules.analysis_room(d) == "calibration" for d in deps):
            assert rules.analysis_room(src) == "calibration" or rules.layer(src) in (
                "commands", "cli"), src
