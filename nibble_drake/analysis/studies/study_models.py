"""The models a study command can run: the vehicle, or a cheap stand-in for the machinery.

A *speed case* function is called ``fn(*, speed_mph, imbalance_g, vehicle_yaml, **tire)``
(``tire``: ``imbalance_phase_rad``, ``runout_m``, ``runout_phase_rad`` when drawn) and
returns a dict with at least the model's ``response`` key: the first-order steering-wheel
angular acceleration amplitude in deg/s^2.
"""

import dataclasses
import importlib.util

from nibble_drake.errors import InputError


@dataclasses.dataclass(frozen=True)
class StudyModel:
    """A model for the sweep and population commands.

    Attributes:
        name: the ``--model`` value.
        speed_case: importable ``"module:function"`` of its speed case.
        response: the output key of the steering-wheel acceleration (deg/s^2).
        description: one line for ``--help`` and the JSON output.
    """

    name: str
    speed_case: str
    response: str
    description: str
    fixed: tuple = ()  # (key, value) pairs passed to every case


MODELS = {
    "axle": StudyModel(
        "axle", "nibble_drake.analysis.studies.vehicle_case:speed_case", "sw_accel_deg_s2",
        "the front axle (both corners on one rack, as tested)", (("model", "axle"),)),
    "corner": StudyModel(
        "corner", "nibble_drake.analysis.studies.vehicle_case:speed_case", "sw_accel_deg_s2",
        "one corner, the rack's far end held by its equivalent", (("model", "corner"),)),
    "standin-2dof": StudyModel(
        "standin-2dof", "nibble_drake.analysis.studies.standin_cases:torsional_response",
        "sw_accel_deg_s2",
        "a 2-DOF torsional stand-in (not the vehicle) for exercising the study machinery"),
}


def resolve_model(name):
    """The :class:`StudyModel` named ``name`` (``--model``), checked importable."""
    if name not in MODELS:
        raise InputError(f"--model: expected one of {', '.join(MODELS)}, got {name!r}")
    model = MODELS[name]
    module = model.speed_case.split(":")[0]
    if importlib.util.find_spec(module) is None:
        raise InputError(f"--model {name}: {module} is not in this build yet; "
                         "--model standin-2dof runs the study machinery on a stand-in")
    return model
