"""Periodic analysis: periodic steady states by shooting, harmonics, describing functions.

This room holds the periodic (time-periodic, first-harmonic) view of the models, on any
Drake Diagram: :mod:`~.shooting` (:func:`periodic_steady_state`: Newton on the period map
with the monodromy matrix, Floquet multipliers), :mod:`~.harmonics` (:func:`orbit_harmonic`,
:func:`harmonic_fit`), :mod:`~.describing_functions` (equivalent stiffness and damping of
Jenkins, Dahl and cubic force laws) and :mod:`~.balance` (:func:`harmonic_balance` of a
linear model closed by one such element). It may import the foundation modules,
:mod:`nibble_drake.systems`, :mod:`nibble_drake.diagrams`, :mod:`nibble_drake.analysis.signals`
and :mod:`nibble_drake.analysis.linear` (ports, FRFs); never ``studies``,
``identification``, ``gap`` or the commands (they use it). The names below are the public
API of the former ``nibble_drake.analysis.periodic`` module and stay importable from here.
"""

from nibble_drake.analysis.periodic.balance import HarmonicBalanceSolution, harmonic_balance
from nibble_drake.analysis.periodic.describing_functions import (
    DescribingFunction,
    cubic_spring_describing_function,
    dahl_describing_function,
    dahl_force_law,
    describing_function,
    jenkins_describing_function,
    jenkins_force_law,
)
from nibble_drake.analysis.periodic.harmonics import Harmonic, harmonic_fit, orbit_harmonic
from nibble_drake.analysis.periodic.shooting import (
    PeriodicOrbit,
    default_simulator_config,
    periodic_steady_state,
)

__all__ = [
    "DescribingFunction", "Harmonic", "HarmonicBalanceSolution", "PeriodicOrbit",
    "cubic_spring_describing_function", "dahl_describing_function", "dahl_force_law",
    "default_simulator_config", "describing_function", "harmonic_balance", "harmonic_fit",
    "jenkins_describing_function", "jenkins_force_law", "orbit_harmonic",
    "periodic_steady_state",
]
