"""The integrated vehicle's linear analysis: linearisation, modes, FRFs, Campbell, order 1.

This room applies the generic tools of :mod:`nibble_drake.analysis.linear` to the corner /
front-axle Diagram, one concern per module: :mod:`~.friction` (the friction contacts and
their describing functions), :mod:`~.model` (:class:`VehicleLinearModel`, its named
inputs and outputs, FRFs and labelled modes), :mod:`~.linearize`
(:func:`linearize_vehicle`), :mod:`~.excitation` (the blocked hub force of a
nonuniformity), :mod:`~.balance` (the order-1 response and its first-harmonic balance
with the friction's describing functions), :mod:`~.campbell` (modes tracked over speed),
:mod:`~.response` (the fast order-1 speed sweep the design studies run) and
:mod:`~.animation` (a mode shape as HTML). It may import the generic linear tools, the
foundation modules, :mod:`nibble_drake.systems` and :mod:`nibble_drake.diagrams`; the
studies, the identification, the diagnosis (``gap``) and the commands use it, never the
reverse. The names below are those of the former ``nibble_drake.analysis.linear.vehicle``
module (``_respond`` included: the tests drive it directly).

Units: SI inside; phasors ``y(t) = Re(Y e^{j Omega t})``, t = 0 the wheel-angle origin.
"""

__all__ = [
    "CONTACTS", "CONTACT_UNITS", "FRICTION_MODELS", "FrictionContact", "GROUPS", "INPUTS",
    "MODELS", "OUTPUTS", "PLANT_LABELS", "STEERING_LABEL", "STEERING_LABELS", "TIRE_LABELS",
    "ThesisMeshStiffness", "VehicleLinearModel", "_respond", "blocked_hub_force",
    "campbell_vehicle", "excitation_vector", "linearize_vehicle", "mac",
    "nonzero_eigenvalues", "operating_friction_model", "order1_response",
    "quasi_floquet_multipliers", "solve_friction_amplitudes", "steering_mode",
]

from nibble_drake.analysis.linear import mac
from nibble_drake.analysis.linear.vehicle.balance import (
    _respond,
    nonzero_eigenvalues,
    operating_friction_model,
    order1_response,
    quasi_floquet_multipliers,
    solve_friction_amplitudes,
)
from nibble_drake.analysis.linear.vehicle.campbell import (
    STEERING_LABEL,
    campbell_vehicle,
    steering_mode,
)
from nibble_drake.analysis.linear.vehicle.excitation import blocked_hub_force, excitation_vector
from nibble_drake.analysis.linear.vehicle.friction import (
    CONTACT_UNITS,
    CONTACTS,
    FRICTION_MODELS,
    FrictionContact,
    ThesisMeshStiffness,
)
from nibble_drake.analysis.linear.vehicle.linearize import (
    PLANT_LABELS,
    STEERING_LABELS,
    TIRE_LABELS,
    linearize_vehicle,
)
from nibble_drake.analysis.linear.vehicle.model import (
    GROUPS,
    INPUTS,
    MODELS,
    OUTPUTS,
    VehicleLinearModel,
)
