"""Linear analysis: linearise a Drake Diagram, its modes, FRFs and Campbell diagram.

This room holds the frequency-domain view of the models. The generic tools work on any
Drake System and a Context holding the operating point, with ports named as in
:mod:`~nibble_drake.analysis.linear.ports` (``"hub_force[0]"`` a component,
``"steering/sw_accel"`` an internal output): :mod:`~.state_space` (:func:`linearize`, the
:class:`LinearModel`), :mod:`~.modal` (:func:`modes`: frequencies, damping, shapes, energy
fractions, labels, penalty flags), :mod:`~.tracking` (:func:`mac`, :func:`track_modes`),
:mod:`~.frequency_response` (:func:`frf`), :mod:`~.campbell_diagram` (:func:`campbell`,
:func:`plot_campbell`) and :mod:`~.mode_animation`; the integrated vehicle's linear model
and its describing-function response are in :mod:`nibble_drake.analysis.linear.vehicle`.
It may import the foundation modules (``errors``, ``params``, ``units``, ``vehicle``),
:mod:`nibble_drake.systems`, :mod:`nibble_drake.diagrams` and
:mod:`nibble_drake.analysis.signals`; never ``periodic``, ``time_domain``, ``studies``,
``identification``, ``gap`` or the commands (they use it). The names below are the public
API of the former ``nibble_drake.analysis.linear`` module and stay importable from here.

Units: SI throughout; frequencies in Hz at the interfaces, rad/s inside.
"""

from nibble_drake.analysis.linear.campbell_diagram import Crossing, campbell, plot_campbell
from nibble_drake.analysis.linear.frequency_response import (
    FrequencyResponse,
    frf,
    frf_matrix,
    frf_units,
)
from nibble_drake.analysis.linear.modal import (
    ModalResult,
    Mode,
    RealPole,
    default_state_groups,
    modes,
    multibody_coordinates,
    state_groups_matching,
)
from nibble_drake.analysis.linear.ports import PortSelection
from nibble_drake.analysis.linear.state_space import TWO_PI, LinearModel, linearize
from nibble_drake.analysis.linear.tracking import ModeTrack, mac, track_modes

__all__ = [
    "Crossing", "FrequencyResponse", "LinearModel", "Mode", "ModalResult", "ModeTrack",
    "PortSelection", "RealPole", "TWO_PI", "campbell", "default_state_groups", "frf",
    "frf_matrix", "frf_units", "linearize", "mac", "modes", "multibody_coordinates",
    "plot_campbell", "state_groups_matching", "track_modes",
]
