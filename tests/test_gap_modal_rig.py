"""Modal runs as tested (issue 17): the forward model of a modal run is the rig it describes.

Default ``rig: steering`` (App. D as the steering identification models it: the steering
isolated), ``vehicle_one_knuckle`` (the identification's ``--rig vehicle``) and ``axle``
(both knuckles on the rack, the former forward model) per run in the metadata.
"""

import json
import math

import numpy as np
import pytest

from nibble_drake.analysis.gap.checks.synth import synth_runs, write_synth
from nibble_drake.analysis.gap.fit.diagnose import diagnose
from nibble_drake.analysis.gap.io.runs import Run, RunFileError, Shaker, load_run, load_runs
from nibble_drake.analysis.gap.io.specs import parse_runs
from nibble_drake.analysis.gap.model.forward import ForwardModel, PhaseReference
from nibble_drake.analysis.identification.identify_steering import VehicleRig
from nibble_drake.analysis.identification.rig_response import (
    _linear_receptance,
    _parabolic_peak,
    df_resonance_hz,
    df_response,
)
from nibble_drake.errors import InputError
from nibble_drake.systems.friction import empirical_resonance_hz
from nibble_drake.systems.sensors import CHANNEL_SENSORS
from nibble_drake.units import LBF_TO_N

F15 = 15 * LBF_TO_N  # N, the 15 lbf shaker force of eq. 5.6's 13.97 Hz
SPEC15 = ",".join(f"modal:{f:g}:66.7" for f in np.round(np.linspace(10, 20, 15), 3))
"""15 stepped-sine modal runs at 66.7 N (15 lbf), 10-20 Hz (the issue's acceptance set)."""


@pytest.fixture(scope="module")
def forward(vehicle):
    return ForwardModel(vehicle)


def _modal(freq, force=F15, rig=None):
    return Run(name="m", test="modal", sample_rate_hz=1000.0, time=np.arange(2.0), channels={},
               shaker=Shaker(force, float(freq)), rig=rig)


def _sw_per_force(fm, freqs, rig=None, force=F15, raw=True):
    """|SW acceleration| per unit force (rad/s^2/N) of the forward model; ``raw``: without
    the sensor model (the core's own response at its friction state)."""
    out = []
    for f in freqs:
        run = _modal(f, force, rig)
        ref = PhaseReference(frequency_hz=float(f), side=None, offset_rad=None,
                             shaker_force=complex(force))
        if raw:
            core = fm.core(0.0, "modal", rig=rig)
            u = np.zeros(5, dtype=complex)
            u[2] = force
            core = fm.operating_core(core, u, float(f))
            y = core.frf(float(f))[core.channel_row("sw_angular_acceleration")] @ u
        else:
            y = fm.predict(run, reference=ref,
                           channels=["sw_angular_acceleration"])["sw_angular_acceleration"][1]
        out.append(abs(y) / force)
    return np.array(out)


# ------------------------------------------------------------------ the nominal agrees
def test_steering_rig_core_is_the_identification_rig_when_stuck(vehicle):
    """Friction stuck, the default modal core's shaker -> SW acceleration FRF equals the
    identification's isolated steering (steering_matrices, rack-housing element stuck, Iwan at
    its stuck stiffness) to 1e-8: one model, not two."""
    fm = ForwardModel(vehicle, friction="stuck")
    core = fm.core(0.0, "modal")
    assert core.rig == "steering"
    f = np.arange(8.0, 24.0, 0.5)
    h31, h33 = _linear_receptance(vehicle, f,
                                  rack_housing_stiffness=vehicle.friction.iwan.rack_housing_stiffness)
    k0 = core.vlm.contacts["rack_pinion"].stuck_stiffness
    ref = (2 * np.pi * f) ** 2 * np.abs(h31 / (1 + k0 * h33))
    row = core.channel_row("sw_angular_acceleration")
    got = np.array([abs(core.frf(x)[row, 2]) for x in f])
    np.testing.assert_allclose(got, ref, rtol=1e-8)


def test_forward_modal_resonance_is_the_identification_resonance_at_15_lbf(vehicle, forward):
    """At 15 lbf the forward model's SW acceleration (friction at the identification's
    describing-function amplitude) is the identification's df_response point by point (1e-3:
    df_response interpolates its root on a 700-point amplitude grid; measured 2e-4),
    and its resonance is df_resonance_hz's within 0.05 Hz (measured 14.007 vs 14.029 Hz: the
    flat top of the 15 lbf curve turns that 2e-4 into 0.02 Hz) and eq. 5.6's
    13.97 Hz within 0.3 Hz. With the sensor model (what diagnose compares) the peak moves by
    less than 0.1 Hz."""
    f = np.arange(4.0, 30.025, 0.05)  # df_resonance_hz's grid, around the peak
    f = f[(f > 11.0) & (f < 17.0)]
    got = _sw_per_force(forward, f)
    _, acc = df_response(vehicle, F15, f)
    np.testing.assert_allclose(got, acc[0] / F15, rtol=1e-3)
    peak = _parabolic_peak(f, got)
    ident = float(df_resonance_hz(vehicle, [F15])[0])
    assert peak == pytest.approx(ident, abs=0.05)
    assert peak == pytest.approx(float(empirical_resonance_hz(F15, vehicle.friction.thesis)),
                                 abs=0.3)
    sensed = _parabolic_peak(f, _sw_per_force(forward, f, raw=False))
    assert sensed == pytest.approx(peak, abs=0.1)


def test_vehicle_one_knuckle_is_the_identifications_vehicle_rig(vehicle, forward):
    """``rig: vehicle_one_knuckle`` gives the resonance of the identification's VehicleRig
    (--rig vehicle) at 15 lbf within 0.1 Hz (its own harmonic balance against the rig's
    upper branch; measured 12.40 vs 12.41 Hz); ``axle`` keeps the former model's 11.6 Hz."""
    f = np.arange(10.5, 15.0, 0.05)
    rig = VehicleRig.build(vehicle, f)
    _, acc = rig.response(vehicle.friction.iwan, F15,
                          column_damping=vehicle.steering.column_bearing_damping)
    ident = _parabolic_peak(f, acc[0])
    peak = _parabolic_peak(f, _sw_per_force(forward, f, rig="vehicle_one_knuckle"))
    assert peak == pytest.approx(ident, abs=0.1)
    axle = _parabolic_peak(f, _sw_per_force(forward, f, rig="axle"))
    assert 11.0 < axle < 12.2
    assert peak > axle + 0.4 and peak < 13.0


def test_rig_channels(vehicle, forward):
    """Steering rig: the shaker's (right) tie rod carries the shaker force (compression when
    it pushes the rack to the left), the left tie rod and the corner's instruments see
    nothing; with one knuckle the left tie rod and knuckle move; on the axle both rods."""
    chans = ["tie_rod_force_left", "tie_rod_force_right", "knuckle_yaw_rate",
             "lca_acceleration_x"]
    fm = ForwardModel(vehicle, friction="stuck", sensors=None)
    p = {rig: fm.predict(_modal(14.0, 100.0, rig), channels=chans)
         for rig in ("steering", "vehicle_one_knuckle", "axle")}
    h = fm.sensor_response(CHANNEL_SENSORS["tie_rod_force_right"], fm.sensors, 14.0)
    assert p["steering"]["tie_rod_force_right"][1] == pytest.approx(-100.0 * h, rel=1e-9)
    for c in ("tie_rod_force_left", "knuckle_yaw_rate", "lca_acceleration_x"):
        assert abs(p["steering"][c][1]) < 1e-6
        assert abs(p["vehicle_one_knuckle"][c][1]) > 1e-3
    assert abs(p["axle"]["tie_rod_force_right"][1]) > 1.0
    assert p["axle"]["tie_rod_force_right"][1] != pytest.approx(
        p["steering"]["tie_rod_force_right"][1], rel=0.1)


# ---------------------------------------------------------------- the metadata key
def _written_modal(tmp_path, rig=None, test="modal"):
    runs, truth = synth_runs(effect="none", seed=1, runs="modal:14:66.7",
                             vehicle=_vehicle(), forward=_FORWARD.get("fm"), duration_s=1.0)
    write_synth(runs, truth, tmp_path)
    path = tmp_path / "run00.json"
    meta = json.loads(path.read_text())
    if rig is not None:
        meta["rig"] = rig
    if test != "modal":
        meta.update(test=test, speed_mph=60)
    path.write_text(json.dumps(meta))
    return path


_FORWARD = {}


def _vehicle():
    from nibble_drake.vehicle import load_vehicle

    if "v" not in _FORWARD:
        _FORWARD["v"] = load_vehicle()
        _FORWARD["fm"] = ForwardModel(_FORWARD["v"])
    return _FORWARD["v"]


@pytest.mark.parametrize("rig", ["steering", "vehicle_one_knuckle", "axle", " Axle "])
def test_rig_key_read_and_written(tmp_path, rig):
    run = load_run(_written_modal(tmp_path, rig))
    assert run.rig == rig.strip().lower()
    assert not any("rig" in w for w in run.warnings)
    assert run.metadata()["rig"] == run.rig


def test_rig_key_absent_is_the_default(tmp_path):
    run = load_run(_written_modal(tmp_path))
    assert run.rig is None and "rig" not in json.loads((tmp_path / "run00.json").read_text())


@pytest.mark.parametrize("rig, message", [
    ("bogus", "rig: expected one of steering, vehicle_one_knuckle, axle, got \"bogus\""),
    (3, "rig: expected one of steering, vehicle_one_knuckle, axle, got 3"),
    ("vehicle", "rig: expected one of"),
])
def test_rig_key_bad_value_names_file_and_key(tmp_path, rig, message):
    path = _written_modal(tmp_path, rig)
    with pytest.raises(RunFileError) as e:
        load_run(path)
    assert str(e.value).startswith(str(path) + ": ") or str(path) in str(e.value)
    assert message in str(e.value)


def test_rig_key_on_a_road_run_is_refused(tmp_path):
    path = _written_modal(tmp_path, "axle", test="road")
    with pytest.raises(RunFileError, match=r"run00\.json: rig: only for a modal test"):
        load_run(path)


def test_runs_spec_takes_a_rig(tmp_path):
    specs = parse_runs("modal:14:66.7,modal:15:66.7:axle,modal:13:50:vehicle_one_knuckle")
    assert [s.rig for s in specs] == [None, "axle", "vehicle_one_knuckle"]
    assert specs[1].spec() == "modal:15:66.7:axle"
    with pytest.raises(InputError, match="expected a rig"):
        parse_runs("modal:14:66.7:bench")
    runs, truth = synth_runs(effect="none", seed=2, runs="modal:14:66.7:axle",
                             vehicle=_vehicle(), forward=_FORWARD["fm"], duration_s=1.0)
    write_synth(runs, truth, tmp_path)
    assert json.loads((tmp_path / "run00.json").read_text())["rig"] == "axle"


def test_diagnosis_uses_each_runs_rig(tmp_path, vehicle, forward):
    """Runs synthesised on the axle reading and labelled so are nominal for the diagnosis;
    the same runs with the label removed (read as the steering rig) are not."""
    spec = ",".join(f"modal:{f:g}:66.7:axle" for f in (11, 12, 13, 14, 15, 16))
    runs, truth = synth_runs(effect="none", seed=4, runs=spec, vehicle=vehicle, forward=forward)
    write_synth(runs, truth, tmp_path / "axle")
    res = diagnose(load_runs(tmp_path / "axle"), vehicle=vehicle, forward=forward,
                   effects=["strain_gauge_gain"])
    assert res["gap_before"]["overall"] < 0.08
    for r in runs:
        r.rig = None
    write_synth(runs, truth, tmp_path / "unlabelled")
    res = diagnose(load_runs(tmp_path / "unlabelled"), vehicle=vehicle, forward=forward,
                   effects=["strain_gauge_gain"])
    assert res["gap_before"]["overall"] > 0.3


# ------------------------------------------------------------------ the acceptance
def test_nominal_modal_runs_at_15_lbf_resonance_and_no_gap(tmp_path, vehicle, forward):
    """Issue 17's acceptance: 15 nominal stepped-sine modal runs at 66.7 N, 10-20 Hz, from
    synth-measured's defaults (seed 4; 3 % parameter scatter): the simulated modal resonance
    within 0.3 Hz of eq. 5.6's 13.97 Hz (measured 14.06) and no significant gap. (With the
    former axle reading: 11.7 Hz. Seeds whose scatter draw moves SW inertia or torsion-bar
    stiffness by 4-8 % show a gap to the nominal on these precise runs, not beyond the
    vehicle's tolerance: tests/test_gap_tolerance.py, docs/gap.md.)"""
    runs, truth = synth_runs(effect="none", seed=4, runs=SPEC15, vehicle=vehicle,
                             forward=forward)
    write_synth(runs, truth, tmp_path)
    (tmp_path / "truth.json").unlink()
    res = diagnose(load_runs(tmp_path), vehicle=vehicle, forward=forward)
    target = float(empirical_resonance_hz(F15, vehicle.friction.thesis))
    assert target == pytest.approx(13.97, abs=0.01)
    mr = res["location"]["modal_resonance"]
    assert mr["simulated_hz"] == pytest.approx(target, abs=0.3)
    assert res["significant_gap"] is False
    assert res["effects"] == ["unexplained"]


def test_nominal_modal_runs_without_scatter_have_no_gap(tmp_path, vehicle, forward):
    """Without the parameter scatter (noise, sensor gains and phases only) the default rig
    leaves no gap at the seeds where the scatter draw is large (3, 5)."""
    for seed in (3, 5):
        d = tmp_path / str(seed)
        runs, truth = synth_runs(effect="none", seed=seed, runs=SPEC15, vehicle=vehicle,
                                 forward=forward, scatter=0.0)
        write_synth(runs, truth, d)
        res = diagnose(load_runs(d), vehicle=vehicle, forward=forward,
                       effects=["driver_hands", "steering_dissipation"])
        assert res["significant_gap"] is False, seed
        assert res["gap_before"]["overall"] < 0.05
        assert math.isfinite(res["location"]["modal_resonance"]["simulated_hz"])


@pytest.mark.slow
def test_forward_modal_resonance_matches_the_time_domain_steering_rig(vehicle, forward):
    """The default modal rig's resonance at 15 lbf against ``steering-rig --force-lbf 15``
    (the Drake time domain of the Appendix D rig with the Iwan friction, the same grid):
    within 0.3 Hz (measured: time domain 14.16 Hz, forward model 14.04 Hz on this grid) and
    the SW acceleration amplitude within 5 % (measured 1.5 %); 15 s."""
    from nibble_drake.diagrams.steering_rig import peak_of, sweep

    f = np.arange(13.0, 15.41, 0.2)
    td = sweep(vehicle, f, force_amplitude_n=F15, friction_model="iwan")
    f_td, _ = peak_of(td["frequencies_hz"], td["sw_accel_amplitude"])
    f_fw, _ = peak_of(f, _sw_per_force(forward, f))
    assert f_fw == pytest.approx(f_td, abs=0.3)
    np.testing.assert_allclose(_sw_per_force(forward, f) * F15, td["sw_accel_amplitude"],
                               rtol=0.05)
