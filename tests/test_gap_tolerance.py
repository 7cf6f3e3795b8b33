"""The vehicle's own build tolerance in the diagnosis (issue 17): a gap a nominal vehicle
within its parameter tolerances can produce is not significant and not an effect; blind
checks skip effects that cannot act on their run set."""

import dataclasses as dc

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from nibble_drake.analysis.gap.checks.check import acting_effects, case_list
from nibble_drake.analysis.gap.checks.synth import synth_runs
from nibble_drake.analysis.gap.fit.diagnose import diagnose
from nibble_drake.analysis.gap.fit.nuisance import PRIOR_WEIGHT, fit_nuisance
from nibble_drake.analysis.gap.io.runs import Imbalance, Run
from nibble_drake.analysis.gap.model.effects import EFFECTS
from nibble_drake.analysis.gap.model.forward import ForwardModel
from nibble_drake.analysis.gap.model.tolerance import TOLERANCE_BOX, TOLERANCES, tolerance_hook

SPEC15 = ",".join(f"modal:{f:g}:66.7" for f in np.round(np.linspace(10, 20, 15), 3))
"""Issue 17's acceptance set: 15 stepped-sine modal runs at 66.7 N (15 lbf), 10-20 Hz."""
STEERING = ["driver_hands", "steering_dissipation", "strain_gauge_gain"]


@pytest.fixture(scope="module")
def forward(vehicle):
    return ForwardModel(vehicle)


def _road(speed=66.0):
    return Run(name="r", test="road", sample_rate_hz=1000.0, time=np.arange(2.0), channels={},
               speed_mph=speed, imbalance=[Imbalance("left", 28.0, 0.0)])


@pytest.mark.parametrize(("name", "exact"), [("sw_inertia", True),
                                             ("torsion_bar_stiffness", True),
                                             ("rack_mass", False),
                                             ("hydraulic_damping", False)])
def test_tolerance_hook_is_the_changed_vehicle(vehicle, name, exact):
    """A 5 % deviation of a toleranced steering parameter applied to the linearised core
    against the vehicle file's parameter changed and re-linearised (friction stuck): exact
    (1e-6) for SW inertia and torsion-bar stiffness (the rows they alone enter); for the
    rack row's mass and the hydraulic damping the row transform reproduces the parameter's
    change to within 5 % of its size (the rack row also carries the rack-housing coupling;
    measured 3 % and 0.5 %)."""
    dev = 0.05
    st = vehicle.steering
    changed = dc.replace(vehicle, steering=dc.replace(st, **{name: getattr(st, name)
                                                             * (1 + dev)}))
    a = ForwardModel(vehicle, friction="stuck").predict(_road(),
                                                        core_hook=tolerance_hook({name: dev}))
    b = ForwardModel(changed, friction="stuck").predict(_road())
    p0 = ForwardModel(vehicle, friction="stuck").predict(_road())
    for c in ("sw_angular_acceleration", "rack_acceleration", "tie_rod_force_left"):
        size = abs(p0[c][1] - b[c][1])
        assert size > 1e-4 * abs(b[c][1])  # the parameter does move the prediction
        if exact:
            assert a[c][1] == pytest.approx(b[c][1], rel=1e-6)
        else:
            assert abs(a[c][1] - b[c][1]) < 0.05 * size


def test_fit_nuisance_is_the_box_constrained_minimum():
    """The active-set solution equals scipy's bounded least squares (its objective no larger)
    on random problems, many of them with the ridge solution outside the box."""
    rng = np.random.default_rng(1)
    m = len(TOLERANCES)
    outside = 0
    for _ in range(200):
        G = rng.normal(size=(40, m)) * rng.uniform(0.1, 5)
        r = rng.normal(size=40) * rng.uniform(0.1, 30)
        z = fit_nuisance(r, G)
        A = np.vstack([G, PRIOR_WEIGHT * np.eye(m)])
        ref = lsq_linear(A, np.concatenate([-r, np.zeros(m)]),
                         bounds=(-TOLERANCE_BOX, TOLERANCE_BOX), tol=1e-12).x

        def f(x, G=G, r=r):
            return np.sum((r + G @ x) ** 2) + PRIOR_WEIGHT**2 * np.sum(x**2)

        assert np.all(np.abs(z) <= TOLERANCE_BOX + 1e-12)
        assert f(z) <= f(ref) * (1 + 1e-9) + 1e-12
        outside += bool(np.any(np.abs(ref) >= TOLERANCE_BOX - 1e-9))
    assert outside > 20


def test_a_scatter_draw_within_tolerance_is_not_a_gap(vehicle, forward):
    """Seed 3 of the 15 nominal modal runs draws SW inertia -7.7 % (2.6 sigma) and rack mass
    +6.1 %: on the nominal exactly it is a significant steering gap (0.14) taken up by
    driver_hands (before issue 17's tolerance); within the vehicle's tolerance it is not
    significant and not an effect, and the nuisance fit recovers the drawn SW inertia."""
    runs, truth = synth_runs(effect="none", seed=3, runs=SPEC15, vehicle=vehicle,
                             forward=forward)
    assert truth["scatter"]["sw_inertia"] == pytest.approx(-0.077, abs=0.002)
    exact = diagnose(runs, vehicle=vehicle, forward=forward, effects=STEERING, tolerance=False)
    assert exact["significant_gap"] is True
    assert exact["effects"] == ["driver_hands"]
    res = diagnose(runs, vehicle=vehicle, forward=forward, effects=STEERING)
    assert res["significant_gap"] is False
    assert res["effects"] == ["unexplained"]
    tol = res["tolerance"]
    assert tol["deviations"]["sw_inertia"] == pytest.approx(truth["scatter"]["sw_inertia"],
                                                           abs=0.01)
    assert tol["gap_beyond_tolerance"] < 0.05 < res["gap_before"]["overall"]


@pytest.mark.parametrize("effect", ["driver_hands", "steering_dissipation"])
def test_a_planted_effect_of_typical_size_is_still_found(vehicle, forward, effect):
    """Negative control: the same scatter draw (seed 3) with an effect of typical size on
    top: the tolerance cannot absorb it (box 3 sigma), the effect is named and its gap
    shrinks."""
    runs, _ = synth_runs(effect=effect, seed=3, runs=SPEC15, vehicle=vehicle,
                         forward=forward)
    res = diagnose(runs, vehicle=vehicle, forward=forward, effects=STEERING)
    assert res["significant_gap"] is True
    assert res["effects"] == [effect]
    assert res["shrink_fraction"] > 0.5


def test_checks_skip_effects_that_cannot_act(vehicle, forward):
    """On the modal-only set the road-only effects (and those that need the knuckles or tie
    rods on the rack) cannot act and are skipped with a reason; on the default road set
    nothing is skipped and the case list is the one before issue 17."""
    acting, skipped = acting_effects(vehicle, SPEC15, forward=forward)
    for name in ("tire_lateral_force", "second_order_excitation", "kingpin_friction",
                 "misalignment"):
        assert name in skipped and "gap floor" in skipped[name]
    for name in ("steering_dissipation", "driver_hands", "strain_gauge_gain"):
        assert name in acting
    assert set(acting) | set(skipped) == set(EFFECTS)
    cases = case_list(40, 5, skip=skipped)
    assert not {c["effect"] for c in cases} & set(skipped)
    assert {c["effect"] for c in cases} >= set(acting) | {"none"}
    acting_road, skipped_road = acting_effects(vehicle, "12", forward=forward)
    assert skipped_road == {} and acting_road == list(EFFECTS)
    assert case_list(24, 7, skip=skipped_road) == case_list(24, 7)


def test_refit_truth_and_diagnosis_with_the_same_friction_treatment(vehicle):
    """A truth made with the friction re-solved at the effect (refit_friction=True: extra
    rack damping changes how far the Iwan contacts slip) and diagnosed with the same
    treatment: the damping found to 3 % and the held-out gap left under 0.03 (measured
    6031 vs 6000 N s/m, 0.017); diagnosed with the friction frozen at the nominal's state
    (the mismatch the blind check no longer makes: one forward model per case) at least
    twice that gap is left (measured 0.055, shrink 0.68 instead of 0.90)."""
    from nibble_drake.analysis.gap.checks.check import _forward

    refit = ForwardModel(vehicle, refit_friction=True)
    spec = "road:60:28:0,road:66:28:0,road:72:28:0"
    runs, truth = synth_runs(effect="steering_dissipation", seed=5, runs=spec,
                             vehicle=vehicle, forward=refit, scatter=0.0)
    same = diagnose(runs, vehicle=vehicle, forward=refit, effects=["steering_dissipation"])
    frozen = diagnose(runs, vehicle=vehicle, forward=ForwardModel(vehicle, refit_friction=False),
                      effects=["steering_dissipation"])
    assert same["effects"] == ["steering_dissipation"]
    got = same["parameters"]["steering_dissipation"]["rack_damping_Ns_per_m"]
    assert got == pytest.approx(6000.0, rel=0.03)
    assert same["gap_after"]["overall"] < 0.03
    assert frozen["gap_after"]["overall"] > 2 * same["gap_after"]["overall"]
    assert _forward(vehicle, True).refit_friction is True
    assert _forward(vehicle, False).refit_friction is False
    assert _forward(vehicle).refit_friction is True  # the default: the Iwan vehicle refits


@pytest.mark.slow
def test_a_held_out_run_gets_the_tolerance_exactly_not_linearised_on_the_nominal(vehicle):
    """The tie-rod stiffness halved (the default 12 runs, seed 3): its own effect's held-out
    gap with the build tolerance as nuisance is at the noise (measured 0.042; without the
    nuisance 0.069). The nuisance fitted on one fold reaches the other fold's runs as the
    exact core transform of the changed vehicle; linearised on the nominal, whose
    sensitivities near a sharp nominal resonance the changed vehicle does not have, it gave
    one held-out run a gap of 1.95 and the effect 0.566, so ``driver_hands`` was added to
    it (the slow screen test failed for that once the screen ran again, issue 25)."""
    from nibble_drake.analysis.gap.fit.features import run_features
    from nibble_drake.analysis.gap.fit.locate import GAP_FLOOR
    from nibble_drake.analysis.gap.fit.problem import FitProblem, overall_gap
    from nibble_drake.analysis.gap.fit.selection import crossval, folds_of
    from nibble_drake.analysis.gap.model.param_effects import param_effect
    from nibble_drake.analysis.gap.model.param_forward import ParamForwardModel

    fm = ForwardModel(vehicle)
    runs, _ = synth_runs(effect="param:suspension.tie_rod_stiffness=0.5", seed=3,
                         vehicle=vehicle, forward=fm)
    feats = [run_features(r, vehicle) for r in runs]
    problem = FitProblem(feats, ParamForwardModel.wrap(fm))
    sq, xs = crossval(problem, [(param_effect("param:suspension.tie_rod_stiffness"), {})],
                      folds_of(feats))
    assert all(abs(x[0] - 0.25) < 0.005 for x in xs)  # scale 0.5 on both folds
    per_run = [max(float(np.mean(list(s.values()))), 0.0) ** 0.5 for s in sq]
    assert overall_gap(sq) < GAP_FLOOR and max(per_run) < 0.2, per_run
