"""Loading, merging and validation of vehicle files."""

import dataclasses as dc
import re

import pytest

from nibble_drake.params import Vehicle
from nibble_drake.vehicle import (
    VehicleFileError,
    default_vehicle_path,
    dump_vehicle,
    get_parameter,
    load_vehicle,
    validation_errors,
    with_parameter,
)


def _leaf_paths(obj, path=""):
    for f in dc.fields(obj):
        value = getattr(obj, f.name)
        where = f"{path}.{f.name}" if path else f.name
        if dc.is_dataclass(value):
            yield from _leaf_paths(value, where)
        else:
            yield where


def test_default_file_equals_dataclass_defaults():
    # The packaged YAML (sourced values) and the dataclass defaults must agree.
    assert load_vehicle() == Vehicle()


def test_default_file_is_complete_and_sourced():
    text = default_vehicle_path().read_text()
    for path in _leaf_paths(Vehicle()):
        key = path.rsplit(".", 1)[-1]
        assert re.search(rf"^\s*{key}:", text, re.M), f"{path} missing from the vehicle file"
    # Every scalar value line of the physical sections carries a comment (its
    # source) on the line or as a block comment right above it.
    # The operating point is a scenario, not a property of the truck: skipped.
    lines = text.split("\noperating:")[0].splitlines()
    for i, line in enumerate(lines):
        m = re.match(r"^\s+(\w+):\s*([-0-9.].*)$", line)
        if not m:
            continue
        above = lines[i - 1].strip()
        assert "#" in line or above.startswith("#"), f"no source for line {i + 1}: {line}"


def test_thesis_values_present():
    v = load_vehicle()
    assert v.tire.ring_mass == 6.96 and v.tire.rolling_radius == 0.38195  # T3.2
    assert v.tire.literature.ring_inertia == 0.408  # T3.1
    assert v.suspension.tie_rod_stiffness == 650000.0  # T4.2
    assert v.steering.sw_inertia == 0.06 and v.steering.pinion_radius == 0.007957  # T5.1
    assert v.friction.thesis.rack_housing_breakaway == 44.48
    assert v.sensors.gyro_filter_order == 3 and v.sensors.accelerometer_filter_order == 2


def test_partial_file_merges_over_defaults(tmp_path):
    f = tmp_path / "v.yaml"
    f.write_text("steering:\n  sw_inertia: 0.075\ntire:\n  radial:\n    k: 300000\n")
    v = load_vehicle(f)
    base = Vehicle()
    assert v.steering.sw_inertia == 0.075
    assert v.tire.radial.k == 300000.0
    assert v.tire.radial.c_v == base.tire.radial.c_v  # sibling keys kept
    assert v.steering.pinion_radius == base.steering.pinion_radius
    assert v.suspension == base.suspension


def test_text_merges_after_file(tmp_path):
    f = tmp_path / "v.yaml"
    f.write_text("steering:\n  sw_inertia: 0.075\n")
    v = load_vehicle(f, data="steering: {sw_inertia: 0.08}")
    assert v.steering.sw_inertia == 0.08


def test_dump_round_trips(tmp_path):
    v = with_parameter(load_vehicle(), "steering.column_damping", 0.3)
    f = tmp_path / "v.yaml"
    f.write_text(dump_vehicle(v))
    assert load_vehicle(f) == v


def test_empty_file_is_the_default(tmp_path):
    f = tmp_path / "v.yaml"
    f.write_text("")
    assert load_vehicle(f) == Vehicle()


@pytest.mark.parametrize("text,key,what", [
    ("tire:\n  ring_mas: 3\n", "tire.ring_mas", "unknown key (did you mean 'ring_mass'?)"),
    ("tyre:\n  ring_mass: 3\n", "tyre", "unknown key"),
    ("steering:\n  sw_inertia: heavy\n", "steering.sw_inertia", "expected a number"),
    ("steering:\n  sw_inertia: .nan\n", "steering.sw_inertia", "expected a finite number"),
    ("steering:\n  sw_inertia: .inf\n", "steering.sw_inertia", "expected a finite number"),
    ("tire:\n  ring_mass: -3\n", "tire.ring_mass", "expected a positive value"),
    ("suspension:\n  knuckle_mass: 0\n", "suspension.knuckle_mass", "expected a positive"),
    ("suspension:\n  tie_rod_stiffness: -1\n", "suspension.tie_rod_stiffness", "positive"),
    ("steering:\n  hydraulic_damping: -5\n", "steering.hydraulic_damping", ">= 0"),
    ("tire:\n  radial:\n    k: -5\n", "tire.radial.k", "positive stiffness"),
    ("tire:\n  radial: 5\n", "tire.radial", "expected a mapping"),
    ("suspension:\n  geometry:\n    wheel_centre: [0, 1]\n",
     "suspension.geometry.wheel_centre", "expected 3 numbers"),
    ("suspension:\n  geometry:\n    wheel_centre: [0, a, 1]\n",
     "suspension.geometry.wheel_centre", "expected a list of numbers"),
    ("friction:\n  model: coulomb\n", "friction.model", "expected one of iwan, thesis, linear"),
    ("friction:\n  iwan:\n    n_elements: 2.5\n", "friction.iwan.n_elements",
     "expected an integer"),
    ("friction:\n  iwan:\n    n_elements: 0\n", "friction.iwan.n_elements", ">= 1"),
    ("operating:\n  condition: track\n", "operating.condition", "expected one of road, shop"),
    ("operating:\n  left:\n    rim_mass: -0.01\n", "operating.left.rim_mass", ">= 0"),
    ("name: 3\n", "name", "expected a string"),
])
def test_bad_values_name_the_key(tmp_path, text, key, what):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(VehicleFileError) as e:
        load_vehicle(f)
    msg = str(e.value)
    assert "\n" not in msg
    assert msg.startswith(f"{f}: {key}:"), msg
    assert what in msg


def test_geometry_rules():
    v = Vehicle()
    v.tire.rolling_radius = 0.2
    assert any(e.startswith("tire.rolling_radius") for e in validation_errors(v))
    v = Vehicle()
    v.suspension.geometry.knuckle_upper_joint = [0.0, 0.0, 0.9]  # arms cannot reach
    assert any("ball-joint span" in e for e in validation_errors(v))
    v = Vehicle()
    v.suspension.tie_rod_free_length = 1.0
    assert any(e.startswith("suspension.tie_rod_free_length") for e in validation_errors(v))
    v = Vehicle()
    v.steering.rack_travel_per_rev = 0.07  # 2 pi r_p = 0.050 m
    assert any(e.startswith("steering.rack_travel_per_rev") for e in validation_errors(v))
    v = Vehicle()
    v.suspension.knuckle_inertia = [0.09, 0.15, 0.09, 0.2, 0.0, 0.0]  # not PD
    assert any(e.startswith("suspension.knuckle_inertia") for e in validation_errors(v))
    v = Vehicle()
    v.suspension.knuckle_inertia = [0.01, 0.01, 0.5, 0.0, 0.0, 0.0]  # triangle
    assert any("triangle" in e for e in validation_errors(v))
    v = Vehicle()
    v.sensors.bandwidth_hz = 600.0
    assert any(e.startswith("sensors.bandwidth_hz") for e in validation_errors(v))
    assert validation_errors(Vehicle()) == []


def test_invalid_yaml_and_missing_file(tmp_path):
    f = tmp_path / "broken.yaml"
    f.write_text("tire: {ring_mass: 3\n")
    with pytest.raises(VehicleFileError, match="not valid YAML"):
        load_vehicle(f)
    with pytest.raises(VehicleFileError, match="cannot read"):
        load_vehicle(tmp_path / "missing.yaml")
    f.write_text("- 1\n- 2\n")
    with pytest.raises(VehicleFileError, match="top level: expected a mapping"):
        load_vehicle(f)


def test_parameter_access():
    v = load_vehicle()
    assert get_parameter(v, "steering.sw_inertia") == 0.06
    w = with_parameter(v, "steering.sw_inertia", 0.075)
    assert w.steering.sw_inertia == 0.075 and v.steering.sw_inertia == 0.06
    with pytest.raises(VehicleFileError, match="no such key"):
        get_parameter(v, "steering.sw_inertja")
    with pytest.raises(VehicleFileError, match="steering.sw_inertia"):
        with_parameter(v, "steering.sw_inertia", -1.0)
