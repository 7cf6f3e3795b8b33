"""One mapping of effect parameters to the fits' unit scale (issue 25), and what uses it.

The diagnosis's fit, its parameter intervals, the planner's Jacobians and prior and the
synthesis's magnitude all read a ``param:`` effect's scale in log (0.25-4 -> [0, 1]) and a
library effect's parameters linearly (:mod:`nibble_drake.analysis.gap.model.scaling`).
Before issue 25 the intervals mapped a ``param:`` scale linearly while the fit read it in
log: the interval was evaluated at another scale than the fitted one.
"""

import math

import numpy as np
import pytest
from scipy import stats

from nibble_drake.analysis.gap.fit.intervals import parameter_intervals
from nibble_drake.analysis.gap.fit.problem import FitProblem
from nibble_drake.analysis.gap.fit.screen import screen_parameters
from nibble_drake.analysis.gap.fit.weights import residual_vector
from nibble_drake.analysis.gap.model import scaling
from nibble_drake.analysis.gap.model.effects import EFFECTS
from nibble_drake.analysis.gap.model.param_effects import param_effect
from nibble_drake.errors import SimulationError

SCALE = param_effect("param:suspension.tie_rod_stiffness")


@pytest.mark.parametrize("eff", [SCALE, *EFFECTS.values()], ids=lambda e: e.name)
def test_unit_scale_round_trips_and_is_the_fits_own(eff):
    values = {p: scaling.value_at(eff, p, 0.3 + 0.1 * k) for k, p in enumerate(eff.parameters)}
    u = scaling.to_unit(eff, values)
    assert u == pytest.approx([0.3 + 0.1 * k for k in range(len(eff.parameters))], abs=1e-12)
    assert scaling.from_unit(eff, u) == pytest.approx(values, rel=1e-12)
    assert FitProblem.combo([(eff, {})], u)[0][1] == pytest.approx(values, rel=1e-12)


def test_a_scale_is_log_and_a_library_parameter_linear():
    assert scaling.to_unit(SCALE, {"scale": 1.0}) == pytest.approx([0.5])  # 1 mid-way
    assert scaling.to_unit(SCALE, {"scale": 2.0}) == pytest.approx([0.75])
    gain = EFFECTS["strain_gauge_gain"]
    lo, hi = gain.bounds["gain"]
    assert scaling.to_unit(gain, {"gain": 0.5 * (lo + hi)}) == pytest.approx([0.5])
    # a standard deviation on the unit scale in the parameter's unit, to first order
    du = 1e-6
    for eff, p, v in ((SCALE, "scale", 2.0), (gain, "gain", 1.7)):
        u = scaling.to_unit(eff, {p: v})[0]
        exact = scaling.value_at(eff, p, u + du) - v
        assert scaling.unit_step(eff, p, v, du) == pytest.approx(exact, rel=1e-5)
    # the synthesis's magnitude interpolates in the parameter's own scale
    assert scaling.between(SCALE, "scale", 1.0, 4.0, 0.5) == pytest.approx(2.0)
    assert scaling.between(gain, "gain", 1.0, 2.0, 0.5) == pytest.approx(1.5)


class _LogLinearProblem:
    """A stand-in fitting problem whose one channel's log ratio is ``ln(scale / 2) + e_i``
    (e_i: +-0.01 alternating), so the fit is at 2 and the residual linear in ln scale."""

    features = [None] * 8
    combo = staticmethod(FitProblem.combo)

    def ratios(self, idx, combo):
        s = combo[0][1]["scale"]
        return [{"sw_angular_acceleration": (complex(math.log(s / 2.0) + 0.01 * (-1) ** i, 0.0),
                                             0.01, 0j, 0.01)} for i in idx]


def test_a_scale_interval_is_taken_at_the_fitted_scale_and_symmetric_in_log():
    """With the residual linear in ln scale, the interval of a fitted scale 2 is centred on
    2 in log (geometric mean of its ends) and its half-width is the t quantile x the
    sandwich standard error (the misfit left is the +-0.01 scatter). The linear mapping of
    before issue 25 evaluated it at scale 0.91 and gave [1.239, 2.761]: centred on 2
    arithmetically, geometric mean 1.85, 57 x too wide in ln scale."""
    (lo, hi), = parameter_intervals(_LogLinearProblem(), [SCALE], {SCALE.name: {"scale": 2.0}},
                                    residual_vector, floor=0.0)[SCALE.name].values()
    assert math.sqrt(lo * hi) == pytest.approx(2.0, rel=2e-3)
    # sandwich: sd of ln scale = 0.01 sqrt(8/7) / sqrt(8); x t(0.95, 7) = 0.0072
    assert math.log(hi / lo) / 2 == pytest.approx(stats.t.ppf(0.95, 7) * 0.01 / math.sqrt(7),
                                                  rel=0.05)  # ends to 4 digits


def test_the_screen_skips_and_lists_a_parameter_it_cannot_solve():
    """A parameter whose changed vehicle has no curb equilibrium raises SimulationError in
    the residual: the screen goes on, lists it with the reason, ranks the others."""
    bad = "suspension.lca_bushing_axial_stiffness"

    def residual(combo):
        if combo and combo[0][0].key == bad:
            raise SimulationError("curb equilibrium did not converge")
        s = combo[0][1]["scale"] if combo else 1.0
        return np.array([math.log(s / 0.5), 0.1])

    skipped = []
    ranking = screen_parameters(None, residual, [bad, "suspension.tie_rod_stiffness"],
                                skipped=skipped)
    assert [r["name"] for r in ranking] == ["param:suspension.tie_rod_stiffness"]
    assert ranking[0]["scale"] == pytest.approx(0.5, rel=0.05)
    assert skipped == [{"name": f"param:{bad}",
                        "reason": "SimulationError: curb equilibrium did not converge"}]


@pytest.mark.slow
def test_scale_intervals_contain_the_truth_at_the_documented_rate(vehicle):
    """``param:`` truths (tie rod x0.5, torsion bar x2, kingpin inertia x2; the default 12
    road runs with the synthesis's scatter and noise, seeds 1-4), each diagnosed against its
    own parameter: the 90 % interval of the fitted scale contains the truth in >= 10 of
    the 12 (measured: 12 of 12; before issue 25, with the linear mapping, see docs/gap.md,
    "Parameter intervals")."""
    from nibble_drake.analysis.gap.checks.synth import synth_runs
    from nibble_drake.analysis.gap.fit.diagnose import diagnose
    from nibble_drake.analysis.gap.model.forward import ForwardModel

    forward = ForwardModel(vehicle)
    covered = []
    for name, scale in (("suspension.tie_rod_stiffness", 0.5),
                        ("steering.torsion_bar_stiffness", 2.0),
                        ("suspension.kingpin_inertia", 2.0)):
        eff = f"param:{name}"
        for seed in (1, 2, 3, 4):
            runs, truth = synth_runs(effect=f"{eff}={scale}", seed=seed, vehicle=vehicle,
                                     forward=forward)
            res = diagnose(runs, vehicle=vehicle, forward=forward, effects=[eff], seed=seed)
            lo, hi = res["uncertainty"]["parameters_90"][eff]["scale"]
            covered.append(lo <= truth["parameters"][eff]["scale"] <= hi)
    assert sum(covered) >= 10, covered
