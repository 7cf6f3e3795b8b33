"""The model side of the gap: the fast forward model and what can change it.

Holds the forward model (:mod:`~.forward`: the linearised vehicle's order-1/2 phasors of
every measured channel for a run, with the friction state by harmonic balance), the
friction refit (:mod:`~.refit`), the library of candidate effects (:mod:`~.effects`) and
the ``param:`` effects that scale any vehicle parameter (:mod:`~.param_effects`,
:mod:`~.param_forward`), the build tolerance as a core hook (:mod:`~.tolerance`) and the
unit scale every fit works in (:mod:`~.scaling`). Second room of ``analysis/gap``: it may
import ``io`` (and the layers below the analysis rooms it names in the package text); never
``fit``, ``report``, ``plan`` or ``checks``.
"""
