"""The nonuniform rigid-ring tire (thesis ch. 3 Model 5 and ch. 6 eq. 6.1-6.18).

A planar rigid tread ring on a hub, in the wheel plane of the corner frame
(x forward, z up). The hub (wheel centre) position and velocity are inputs
(the suspension moves it); the wheel turns at the mean speed of the vehicle,
``Omega = v / R``, so the wheel angle is ``Omega t`` plus small perturbations.

Coordinates (all perturbations from the static rolling state, SI):

- ``x_T, z_T`` (m): the ring centre's *absolute* displacement from the hub's
  nominal position (not relative to the hub), so the hub acceleration never
  enters the ring's equations: the ring sees the hub only through the
  sidewall's deflection ``delta = ring - hub`` and its rate. No output has
  direct feedthrough from hub acceleration.
- ``phi_T`` (rad): ring rotation perturbation, positive in the spin direction.
- ``phi_H`` (rad): hub (rim) rotation perturbation, positive in the spin
  direction; a tire-internal DOF when the hub spins freely on its bearing
  (``hub_spin="free"``), absent when the driveline holds it at ``Omega t``
  (``hub_spin="driven"``).

Road (or drum) condition: a no-slip contact (the contact point of the ring has
the road's velocity) gives ``x_T = R phi_T``, so the road generalized
coordinates are ``[phi_T, z_T(, phi_H)]``; a contact-patch spring ``k_T`` and
damper ``c_T`` carry the static load ``W`` and the radial run-out (eq. 6.4-6.6)
and the optional first/second-harmonic stiffness variation of ``k_T``. Shop
condition (wheel in the air on jack stands): no contact; ``[x_T, z_T, phi_T
(, phi_H)]``.

Sidewall (eq. 3.52-3.66): tangential (x), radial (z) and torsional
(``phi_T - phi_H``) elements, each an elastic spring and viscous damper in
parallel with two Maxwell branches, dF_i/dt = -(k_i/c_i) F_i + k_i d(delta)/dt.

Nonuniformities (angles measured in the spin direction from the contact point
at t = 0; a feature at angle ``a`` sits at ``Omega t + a`` from the contact):
tread-ring imbalance mass ``m`` at the ring radius, counterbalance (wheel
weight) ``m_w`` at the rim radius ``R_H``, radial run-out ``A_R cos(Omega t +
phi_T + alpha_RO)`` at the contact, and contact stiffness
``k_T (1 + s1 cos(psi + b1) + s2 cos(2 (psi + b2)))`` with ``psi = Omega t +
phi_T``. Gravity on the ring and the masses is left out (a constant or a
0.3 N first-order force beside ~50 N of centrifugal force), and the wheel
weight's own translational inertia is left to the hub mass of the plant.

Inflation pressure: :mod:`~.pressure` (each front tire at its own pressure by documented
laws: sidewall, contact and cornering stiffness, relaxation length, effective rolling
radius; :func:`~.pressure.side_tire`), imported by its full path.

One concern per module: :mod:`~.ring` (the equations above without Drake:
:class:`RingParameters`, :func:`ring_parameters`, :class:`RingModel`,
:func:`model1_steady_state`) and :mod:`~.nonuniform` (the :class:`NonuniformTire_`
LeafSystem on them, :func:`set_periodic_initial_state`, :func:`make_tire`). ``ring``
imports no other module of this package and ``nonuniform`` imports ``ring``, each by its
full path, never this package (it re-exports them). The package may import the foundation
modules (``errors``, ``params``), never :mod:`nibble_drake.diagrams`, the analysis or the
commands (they use it). The names below are those of the former
``nibble_drake.systems.tire`` module, private ones included.
"""

from nibble_drake.systems.tire.nonuniform import (
    SOURCES,
    NonuniformTire,
    NonuniformTire_,
    make_tire,
    set_periodic_initial_state,
)
from nibble_drake.systems.tire.ring import (
    _MAXWELL,
    ALL_SOURCES,
    CONDITIONS,
    HUB_SPINS,
    MODELS,
    RingModel,
    RingParameters,
    _check_choice,
    _solve,
    model1_steady_state,
    ring_parameters,
)

__all__ = [
    "ALL_SOURCES", "CONDITIONS", "HUB_SPINS", "MODELS", "SOURCES", "NonuniformTire",
    "NonuniformTire_", "RingModel", "RingParameters", "_MAXWELL", "_check_choice", "_solve",
    "make_tire", "model1_steady_state", "ring_parameters", "set_periodic_initial_state",
]
