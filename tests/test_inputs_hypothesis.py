"""Hardened inputs (issue 10): generated bad inputs give clean InputErrors, never a traceback.

Three loaders are attacked: measured runs (``load_run``: corrupted JSON metadata
and CSV data), vehicle files (``load_vehicle``: mutated keys, values and types,
and raw YAML text) and command-line grids (``parse_grid``). Targeted corruptions
must raise an ``InputError``; free-form fuzzing may produce a valid input, in
which case the loader must return a valid result. Either way no other exception
may escape. The examples per test add up to well over a thousand (checked by
the last test of the module when the whole module runs).
"""

import copy
import json
import math
import string

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from nibble_drake.analysis.gap.io.runs import CHANNELS, FORMAT, TESTS, load_run, unit_factor
from nibble_drake.cli import main
from nibble_drake.commands.common import parse_grid, parse_number
from nibble_drake.errors import InputError
from nibble_drake.params import Vehicle
from nibble_drake.vehicle import (
    VehicleFileError,
    default_vehicle_path,
    load_vehicle,
    validation_errors,
)

COUNTS = {}


def _count(name):
    COUNTS[name] = COUNTS.get(name, 0) + 1


def _settings(n):
    return settings(max_examples=n, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])


# Any JSON-ish value, including wrong types.
json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**20, 10**20)
    | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner,
                                                                max_size=3),
    max_leaves=6)
non_numbers = (st.none() | st.booleans() | st.lists(st.integers(), max_size=2)
               | st.dictionaries(st.text(max_size=3), st.integers(), max_size=2)
               | st.text(alphabet=string.ascii_letters + " _-/", min_size=1, max_size=10))


# ------------------------------------------------------------------ measured runs
RATE = 200.0
N_ROWS = 40


def _good_meta():
    return {"format": FORMAT, "test": "road", "speed_mph": 70,
            "imbalance": [{"wheel": "left", "mass_g": 20, "angle_deg": 0}],
            "sample_rate_hz": RATE,
            "channels": {"sw_angular_rate": "deg/s", "tie_rod_force_right": "N",
                         "rack_acceleration": "g"}}


def _good_rows():
    t = np.arange(N_ROWS) / RATE
    return [["time_s", "sw_angular_rate", "tie_rod_force_right", "rack_acceleration"]] + [
        [repr(float(x)) for x in (t[i], np.sin(t[i]), 10 * np.cos(t[i]), 0.1 * t[i])]
        for i in range(N_ROWS)]


def _rows_text(rows):
    return "\n".join(",".join(r) for r in rows) + "\n"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("runs")


def _load(run_dir, meta_text, csv_text):
    (run_dir / "r.json").write_text(meta_text)
    (run_dir / "r.csv").write_text(csv_text)
    return load_run(run_dir / "r.json")


def test_the_uncorrupted_run_loads(run_dir):
    run = _load(run_dir, json.dumps(_good_meta()), _rows_text(_good_rows()))
    assert run.channels["rack_acceleration"][-1] == pytest.approx(
        0.1 * (N_ROWS - 1) / RATE * 9.80665)


@st.composite
def corrupted_meta(draw):
    """A metadata dict with one rule broken (every branch must be rejected)."""
    meta = _good_meta()
    rule = draw(st.sampled_from([
        "drop", "format", "test", "speed", "speed_type", "rate", "rate_type",
        "channels_type", "channel_name", "unit", "unit_type", "wheel", "mass",
        "imbalance_type", "modal_no_shaker", "shaker_value", "vehicle_type"]))
    if rule == "drop":
        meta.pop(draw(st.sampled_from(["format", "test", "speed_mph", "sample_rate_hz",
                                       "channels"])))
    elif rule == "format":
        fmt = draw(json_values)
        assume(not (isinstance(fmt, str) and fmt.strip() == FORMAT))
        meta["format"] = fmt
    elif rule == "test":
        test = draw(json_values)
        assume(not (isinstance(test, str) and test.strip().lower() in TESTS))
        meta["test"] = test
    elif rule == "speed":
        meta["speed_mph"] = draw(st.floats(max_value=0) | st.just(float("inf")))
    elif rule == "speed_type":
        meta["speed_mph"] = draw(non_numbers)
    elif rule == "rate":
        factor = draw(st.floats(0.5, 0.985) | st.floats(1.015, 3.0))
        meta["sample_rate_hz"] = RATE * factor
    elif rule == "rate_type":
        meta["sample_rate_hz"] = draw(non_numbers | st.floats(max_value=0))
    elif rule == "channels_type":
        meta["channels"] = draw(st.lists(st.text(max_size=5), max_size=3) | st.none()
                                | st.just({}) | st.text(max_size=5))
    elif rule == "channel_name":
        name = draw(st.text(min_size=1, max_size=20))
        assume(name not in CHANNELS)
        meta["channels"][name] = "N"
    elif rule == "unit":
        unit = draw(st.text(max_size=8))
        assume(unit_factor(unit, "force") is None)
        meta["channels"]["tie_rod_force_right"] = unit
    elif rule == "unit_type":
        meta["channels"]["sw_angular_rate"] = draw(st.none() | st.integers() | st.booleans()
                                                   | st.lists(st.text(max_size=3)))
    elif rule == "wheel":
        wheel = draw(json_values)
        assume(not (isinstance(wheel, str) and wheel.strip().lower() in ("left", "right")))
        meta["imbalance"][0]["wheel"] = wheel
    elif rule == "mass":
        meta["imbalance"][0]["mass_g"] = draw(st.floats(max_value=-1e-9) | non_numbers)
    elif rule == "imbalance_type":
        meta["imbalance"] = draw(st.text(max_size=4) | st.integers()
                                 | st.lists(st.integers() | st.text(max_size=3), min_size=1,
                                            max_size=2))
    elif rule == "modal_no_shaker":
        meta["test"] = "modal"
    elif rule == "shaker_value":
        meta["test"] = "modal"
        meta["shaker"] = draw(st.fixed_dictionaries(
            {"force_amplitude_N": st.floats(max_value=0) | non_numbers,
             "frequency_hz": st.floats(1, 50)}) | json_values.filter(
                 lambda v: not isinstance(v, dict)))
    elif rule == "vehicle_type":
        meta["vehicle"] = draw(st.integers() | st.floats(allow_nan=False) | st.booleans()
                               | st.lists(st.integers(), max_size=2))
    return meta


@_settings(300)
@given(meta=corrupted_meta())
def test_corrupted_metadata_is_rejected_cleanly(run_dir, meta):
    _count("run_meta")
    with pytest.raises(InputError) as err:
        _load(run_dir, json.dumps(meta), _rows_text(_good_rows()))
    assert "r.json" in str(err.value) or "r.csv" in str(err.value)


@st.composite
def corrupted_rows(draw):
    rows = _good_rows()
    rule = draw(st.sampled_from(["nonfinite", "text", "empty", "time_order", "drop_cell",
                                 "extra_cell", "header_name", "drop_time", "truncate",
                                 "duplicate_header"]))
    i = draw(st.integers(1, N_ROWS))
    j = draw(st.integers(0, 3))
    if rule == "nonfinite":
        rows[i][j] = draw(st.sampled_from(["nan", "NaN", "inf", "-inf", "1e999"]))
    elif rule == "text":
        cell = draw(st.text(alphabet=string.ascii_letters + "#$%", min_size=1, max_size=6))
        assume(cell.strip().lower() not in ("nan", "inf", "infinity", "-inf"))
        rows[i][j] = cell
    elif rule == "empty":
        rows[i][j] = ""
    elif rule == "time_order":
        k = draw(st.integers(1, N_ROWS))
        assume(k != i)
        rows[i][0], rows[k][0] = rows[k][0], rows[i][0]
    elif rule == "drop_cell":
        del rows[i][j]
    elif rule == "extra_cell":
        rows[i].append("1.0")
    elif rule == "header_name":
        name = draw(st.text(alphabet=string.ascii_letters + "_", min_size=1, max_size=12))
        assume(name != rows[0][j] and name.lower() != "time_s")
        rows[0][j] = name
    elif rule == "drop_time":
        for r in rows:
            del r[0]
    elif rule == "truncate":
        rows = rows[:draw(st.integers(0, 2))]
    elif rule == "duplicate_header":
        rows[0][j] = rows[0][(j + 1) % 4]
    return rows


@_settings(250)
@given(rows=corrupted_rows())
def test_corrupted_csv_is_rejected_cleanly(run_dir, rows):
    _count("run_csv")
    with pytest.raises(InputError) as err:
        _load(run_dir, json.dumps(_good_meta()), _rows_text(rows) if rows else "")
    assert "r.csv" in str(err.value) or "r.json" in str(err.value)


@st.composite
def text_edits(draw, text):
    """Random character-level edits of a text (may or may not stay valid)."""
    for _ in range(draw(st.integers(1, 3))):
        pos = draw(st.integers(0, len(text)))
        op = draw(st.sampled_from(["insert", "delete", "replace"]))
        junk = draw(st.text(max_size=4))
        if op == "insert":
            text = text[:pos] + junk + text[pos:]
        elif op == "delete":
            text = text[:pos] + text[pos + draw(st.integers(1, 20)):]
        else:
            text = text[:pos] + junk + text[pos + len(junk):]
    return text


@_settings(150)
@given(data=st.data())
def test_fuzzed_run_files_never_crash(run_dir, data):
    _count("run_fuzz")
    meta = json.dumps(_good_meta(), indent=1)
    csv_text = _rows_text(_good_rows())
    if data.draw(st.booleans()):
        meta = data.draw(text_edits(meta))
    else:
        csv_text = data.draw(text_edits(csv_text))
    try:
        run = _load(run_dir, meta, csv_text)
    except InputError:
        return
    assert run.time.size >= 2 and np.all(np.diff(run.time) > 0)
    assert all(np.all(np.isfinite(v)) for v in run.channels.values())


@_settings(60)
@given(data=st.data())
def test_fuzzed_runs_through_the_cli_exit_0_or_2(run_dir, data):
    _count("run_cli")
    meta = json.dumps(_good_meta(), indent=1)
    csv_text = _rows_text(_good_rows())
    if data.draw(st.booleans()):
        meta = data.draw(text_edits(meta))
    else:
        csv_text = data.draw(text_edits(csv_text))
    (run_dir / "c.json").write_text(meta)
    (run_dir / "c.csv").write_text(csv_text)
    assert main(["runs", "check", str(run_dir / "c.json"), "--json"]) in (0, 2)


# -------------------------------------------------------------------- vehicle
def _leaf_paths(obj, path=()):
    import dataclasses as dc

    for f in dc.fields(obj):
        value = getattr(obj, f.name)
        if dc.is_dataclass(value):
            yield from _leaf_paths(value, (*path, f.name))
        else:
            yield (*path, f.name), value


LEAVES = list(_leaf_paths(Vehicle()))
NUMERIC_LEAVES = [(p, v) for p, v in LEAVES if isinstance(v, int | float)
                  and not isinstance(v, bool)]
SECTIONS = sorted({p[0] for p, _ in LEAVES})


def _nest(path, value):
    doc = value
    for key in reversed(path):
        doc = {key: doc}
    return doc


def _yaml(doc):
    return yaml.safe_dump(doc, allow_unicode=True)


LOADED = {}


def _assert_valid_vehicle(vehicle, name):
    """What a loaded vehicle must be (module docstring: a valid result): a Vehicle, no
    rule broken (vehicle.validation_errors), and, checked here independently of those
    rules, every leaf of the type of the built-in's leaf (a number stays a finite
    number, a list keeps its length, a string stays a string)."""
    LOADED[name] = LOADED.get(name, 0) + 1
    assert isinstance(vehicle, Vehicle)
    assert validation_errors(vehicle) == []
    for path, default in _leaf_paths(load_vehicle()):
        leaf = vehicle
        for key in path:
            leaf = getattr(leaf, key)
        if isinstance(default, bool):
            assert isinstance(leaf, bool), path
        elif isinstance(default, int | float):
            assert isinstance(leaf, int | float) and not isinstance(leaf, bool), path
            assert math.isfinite(leaf), path
        elif isinstance(default, list):
            assert isinstance(leaf, list) and len(leaf) == len(default), path
            assert all(math.isfinite(x) for x in leaf), path
        elif isinstance(default, str):
            assert isinstance(leaf, str), path


@st.composite
def bad_vehicle_docs(draw):
    """A partial vehicle document with one definite error."""
    rule = draw(st.sampled_from(["unknown_key", "wrong_type", "nonfinite", "negative_mass",
                                 "list_length", "not_mapping", "bad_choice"]))
    if rule == "unknown_key":
        path, _ = draw(st.sampled_from(LEAVES))
        depth = draw(st.integers(0, len(path) - 1))
        key = draw(st.text(alphabet=string.ascii_lowercase + "_", min_size=1, max_size=12))
        assume(key not in {p[depth] for p, _ in LEAVES if p[:depth] == path[:depth]})
        return _nest((*path[:depth], key), 1.0)
    if rule == "wrong_type":
        path, _ = draw(st.sampled_from(NUMERIC_LEAVES))
        value = draw(non_numbers.filter(lambda v: not isinstance(v, str) or not _floaty(v)))
        return _nest(path, value)
    if rule == "nonfinite":
        path, value = draw(st.sampled_from([(p, v) for p, v in NUMERIC_LEAVES
                                            if isinstance(v, float)]))
        return _nest(path, draw(st.sampled_from([float("nan"), float("inf"),
                                                 float("-inf")])))
    if rule == "negative_mass":
        path = draw(st.sampled_from([p for p, v in NUMERIC_LEAVES
                                     if p[-1].endswith(("mass", "inertia", "radius"))
                                     and p[0] in ("tire", "suspension", "steering")]))
        return _nest(path, draw(st.floats(-1e6, 0.0)))
    if rule == "list_length":
        path, value = draw(st.sampled_from([(p, v) for p, v in LEAVES if isinstance(v, list)]))
        n = draw(st.integers(0, 8).filter(lambda k: k != len(value)))
        return _nest(path, [0.1] * n)
    if rule == "not_mapping":
        section = draw(st.sampled_from(SECTIONS))
        assume(section != "name")
        return {section: draw(st.integers() | st.text(max_size=5) | st.lists(st.integers()))}
    # bad_choice
    path = draw(st.sampled_from([("friction", "model"), ("friction", "iwan", "location"),
                                 ("operating", "condition")]))
    value = draw(st.text(max_size=8).filter(
        lambda v: v not in ("iwan", "thesis", "linear", "mesh", "column", "rack_housing",
                            "road", "shop")))
    return _nest(path, value)


def _floaty(text):
    try:
        float(text)
    except ValueError:
        return False
    return True


@_settings(250)
@given(doc=bad_vehicle_docs())
@example(doc={"steering": {"pinion_radius": 1e308}})  # once accepted (inf circumference)
@example(doc={"friction": {"iwan": {"n_elements": 10**20}}})  # once accepted
def test_bad_vehicle_documents_are_rejected(doc):
    _count("vehicle_bad")
    with pytest.raises(VehicleFileError):
        load_vehicle(data=_yaml(doc))


@_settings(200)
@given(path_value=st.sampled_from(LEAVES).flatmap(
    lambda pv: st.tuples(st.just(pv[0]), json_values | st.floats() | st.integers())))
def test_random_vehicle_values_load_or_fail_cleanly(path_value):
    _count("vehicle_fuzz")
    path, value = path_value
    try:
        vehicle = load_vehicle(data=_yaml(_nest(path, value)))
    except VehicleFileError:
        return
    leaf = vehicle
    for key in path:
        leaf = getattr(leaf, key)
    if isinstance(leaf, float):
        assert math.isfinite(leaf)


_DEFAULT_RAW = yaml.safe_load(default_vehicle_path().read_text())


@_settings(60)
@given(text=st.sampled_from(LEAVES).flatmap(
    lambda pv: st.builds(lambda v, p=pv[0]: _yaml(_nest(p, v)), json_values)))
def test_vehicle_check_cli_exits_0_or_2(run_dir, text):
    _count("vehicle_cli")
    (run_dir / "v.yaml").write_text(text)
    assert main(["vehicle", "check", str(run_dir / "v.yaml"), "--json"]) in (0, 2)


@_settings(40)
@given(data=st.data())
def test_mutated_full_vehicle_file(data):
    _count("vehicle_full")
    raw = copy.deepcopy(_DEFAULT_RAW)
    path, _ = data.draw(st.sampled_from(LEAVES))
    node = raw
    for key in path[:-1]:
        node = node[key]
    how = data.draw(st.sampled_from(["value", "key", "scale"]))
    if how == "value":
        node[path[-1]] = data.draw(json_values)
    elif how == "key":
        node.pop(path[-1])
        node[data.draw(st.text(min_size=1, max_size=8))] = data.draw(json_values)
    else:  # a plausible edit that may well load: a number scaled by 0.5-2
        value = node.get(path[-1])
        assume(isinstance(value, int | float) and not isinstance(value, bool))
        node[path[-1]] = type(value)(value * data.draw(st.floats(0.5, 2.0)))
    try:
        vehicle = load_vehicle(data=_yaml(raw))
    except VehicleFileError:
        return
    _assert_valid_vehicle(vehicle, "vehicle_full")


@_settings(150)
@given(text=st.text(max_size=80) | st.sampled_from([
    "[1, 2", "{a: [}", "!!python/object:os.system {}", "? [a, b]\n: 1", "tire: &a [*a]",
    "---\n...\n---\ntire: 1", "tire:\n  ring_mass: 1\n ring_mass: 2", "\t- x",
    "tire: {ring_mass: 1e400}", "tire: {ring_mass: .nan}", "operating: {speed: 1e309}",
    "friction: {iwan: {n_elements: 1e30}}", "friction: {iwan: {n_elements: 99999999999999999999}}",
    "name: [1]", "2004: f150", "null: 1", "~: ~", "tire:\n  tangential: [1]",
]))
@example(text="tire:\n  ring_mass: 7.5\n")  # loads: checked to be a valid vehicle
def test_random_yaml_text_fails_cleanly(text):
    _count("vehicle_text")
    try:
        vehicle = load_vehicle(data=text)
    except VehicleFileError:
        return
    _assert_valid_vehicle(vehicle, "vehicle_text")


@_settings(60)
@given(content=st.binary(max_size=200) | st.text(max_size=60).map(
    lambda t: t.encode("utf-16")))
@example(content=b"tire:\n  ring_mass: \xff\xfe\n")  # once an internal UnicodeDecodeError
@example(content=b"steering:\n  sw_inertia: 0.07\n")  # loads: checked to be valid
def test_vehicle_files_of_random_bytes_fail_cleanly(run_dir, content):
    _count("vehicle_bytes")
    path = run_dir / "b.yaml"
    path.write_bytes(content)
    try:
        vehicle = load_vehicle(path)
    except VehicleFileError as e:
        assert str(path) in str(e)
        return
    _assert_valid_vehicle(vehicle, "vehicle_bytes")


# ---------------------------------------------------------------------- grids
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
number_text = (finite.map(repr) | st.integers(-10**6, 10**6).map(str)
               | st.sampled_from(["nan", "inf", "-inf", "1e999", "", " ", "0x10", "1_0"])
               | st.text(alphabet="0123456789.eE+-", max_size=8))


extreme = st.sampled_from([1e308, -1e308, 1.7976931348623157e308, 5e-324, -5e-324, 1e-300,
                           0.0, -0.0, 1e15, 123456.789])
grid_specs = st.one_of(
    st.text(max_size=30),
    st.tuples(number_text, number_text, number_text).map(":".join),
    st.lists(number_text, min_size=1, max_size=4).map(",".join),
    st.lists(number_text, min_size=2, max_size=5).map(":".join),
    st.tuples(extreme | finite, extreme | finite, extreme | finite).map(
        lambda v: ":".join(map(repr, v))),
    st.lists(extreme, min_size=1, max_size=3).map(lambda v: ",".join(map(repr, v))),
)


@_settings(300)
@given(spec=grid_specs, bounded=st.booleans())
@example(spec="0:1.7e308:1e-300", bounded=False)  # once an OverflowError
@example(spec="1e300", bounded=False)  # once rounded to inf
def test_random_grids_parse_or_fail_cleanly(spec, bounded):
    _count("grid_fuzz")
    limits = {"minimum": 0.0, "maximum": 200.0} if bounded else {}
    try:
        values = parse_grid(spec, "--speeds-mph", **limits)
    except InputError as e:
        assert str(e).startswith("--speeds-mph")
        return
    assert values.size >= 1 and np.all(np.isfinite(values))
    if bounded:
        assert np.all(values >= 0.0) and np.all(values <= 200.0)


@_settings(150)
@given(start=extreme | finite, stop=extreme | finite, step=extreme | finite)
def test_bad_ranges_are_rejected(start, stop, step):
    _count("grid_bad")
    with np.errstate(over="ignore"):
        too_many = not (stop - start) / step < 1e5 if step > 0 else False
    assume(step <= 0 or stop < start or too_many)
    with pytest.raises(InputError) as err:
        parse_grid(f"{start!r}:{stop!r}:{step!r}", "--freq-hz")
    # the specific reason, not only the generic "expected start:stop:step"
    reason = "step must be > 0" if step <= 0 else "below start" if stop < start \
        else "too many points"
    assert reason in str(err.value)


@_settings(100)
@given(spec=st.lists(finite, min_size=2, max_size=4).map(lambda v: ",".join(map(repr, v))))
def test_parse_number_rejects_lists(spec):
    _count("grid_number")
    with pytest.raises(InputError):
        parse_number(spec, "--imbalance-g")


def test_at_least_a_thousand_bad_inputs_were_generated():
    expected = {"run_meta", "run_csv", "run_fuzz", "run_cli", "vehicle_cli", "vehicle_bytes",
                "vehicle_bad", "vehicle_fuzz",
                "vehicle_full", "vehicle_text", "grid_fuzz", "grid_bad", "grid_number"}
    if set(COUNTS) != expected:
        pytest.skip("only part of the module ran")
    assert sum(COUNTS.values()) >= 1000, COUNTS
