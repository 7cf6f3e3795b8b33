"""Analysis of the Diagrams, in rooms by concern; the direction of use is written down.

- :mod:`~.signals`: order tracking and spectra of sampled signals (numpy/scipy only; the
  one analysis module the sensor models of :mod:`nibble_drake.systems` may use).
- :mod:`~.linear`: linearise, modes, FRFs, Campbell; :mod:`~.linear.vehicle` the
  integrated vehicle's linear model and its describing-function order-1 response.
- :mod:`~.periodic`: periodic steady states (shooting), harmonics, describing functions,
  harmonic balance on any Diagram.
- :mod:`~.time_domain`: the vehicle's time-domain run and its order summary.
- :mod:`~.identification`: the steering friction fit and the backbone.
- :mod:`~.studies`: cases, executors, the result store, sweeps, sensitivity, tolerance,
  populations and the model adapters they run.
- :mod:`~.gap`: sim-to-real diagnosis on measured runs.
- :mod:`~.calibration`: vehicle parameters calibrated to measured facts (issue 26: the
  facts, the prior and their fast evaluation so far).

Direction: systems -> diagrams -> analysis -> commands (a module imports only from its own
layer or the ones before it). Within analysis: ``signals`` first; ``linear`` and
``time_domain`` use only ``signals``; ``periodic`` may use ``linear``; ``identification``
and ``studies`` may use those four; ``gap`` may also use ``identification`` (its forward
model of a modal run is the identification's rig) and ``studies``; ``calibration`` the same
rooms as ``gap``, and not ``gap``. Never the reverse, and
no circle (``tests/test_import_graph.py`` checks both from the source). The few modules left
directly here besides ``signals`` are deprecated aliases of moved modules, kept for one
release; nothing in the package imports them.
"""
