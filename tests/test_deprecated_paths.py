"""The documented module paths that moved (issue 19) stay importable for one release.

Each old path warns (DeprecationWarning) and gives the new module's names, private ones
included; the documented ``python -m`` entry points and ``"module:function"`` case
strings keep working.
"""

import importlib
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from nibble_drake.analysis.studies.cases import import_function

ROOT = Path(__file__).resolve().parents[1]

MOVED = {
    "nibble_drake.analysis.vehicle_linear": "nibble_drake.analysis.linear.vehicle",
    "nibble_drake.analysis.identify_steering":
        "nibble_drake.analysis.identification.identify_steering",
    "nibble_drake.analysis.sweep": "nibble_drake.analysis.studies.sweep",
    "nibble_drake.analysis.standin_cases": "nibble_drake.analysis.studies.standin_cases",
    "nibble_drake.analysis.vehicle_case": "nibble_drake.analysis.studies.vehicle_case",
    "nibble_drake.analysis.gap.runs": "nibble_drake.analysis.gap.io.runs",
}


@pytest.mark.parametrize("old, new", sorted(MOVED.items()))
def test_old_path_warns_and_gives_the_new_names(old, new):
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=new.replace(".", r"\.")):
        shim = importlib.import_module(old)
    target = importlib.import_module(new)
    for name in getattr(target, "__all__", None) or [n for n in dir(target)
                                                      if not n.startswith("__")]:
        assert getattr(shim, name) is getattr(target, name)
    with pytest.raises(AttributeError, match="no attribute"):
        shim.no_such_name  # noqa: B018


def test_old_names_the_code_and_tests_used():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from nibble_drake.analysis.sweep import Study, run_study
        from nibble_drake.analysis.vehicle_linear import MODELS, _respond, linearize_vehicle
    from nibble_drake.analysis.linear.vehicle import balance, model
    from nibble_drake.analysis.linear.vehicle.linearize import linearize_vehicle as new
    from nibble_drake.analysis.studies import sweep

    assert linearize_vehicle is new and _respond is balance._respond
    assert MODELS is model.MODELS and (Study, run_study) == (sweep.Study, sweep.run_study)


def test_old_case_function_strings_import():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        fn = import_function("nibble_drake.analysis.standin_cases:two_dof_response")
        speed_case = import_function("nibble_drake.analysis.vehicle_case:speed_case")
    assert fn.__module__ == "nibble_drake.analysis.studies.standin_cases"
    assert speed_case.__module__ == "nibble_drake.analysis.studies.vehicle_case"


@pytest.mark.parametrize("old", ["nibble_drake.analysis.sweep",
                                 "nibble_drake.analysis.identify_steering"])
def test_old_python_m_entry_points_run_and_warn(old):
    p = subprocess.run([sys.executable, "-m", old, "--help"], cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0 and "usage:" in p.stdout
    assert "DeprecationWarning" in p.stderr and MOVED[old] in p.stderr
