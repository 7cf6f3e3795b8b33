"""Time domain: runs of the integrated vehicle Diagram and their order-1 summary.

This room holds :mod:`~.vehicle_run` (:func:`~.vehicle_run.simulate_vehicle`: build the
corner or front-axle Diagram, start it at the consistent initial state, integrate it with
an error-controlled integrator, log the Appendix D channels and fit the wheel orders on the
settled part): the reference the linear and periodic responses are checked against. It may
import the foundation modules (``errors``, ``params``, ``units``, ``simulation``),
:mod:`nibble_drake.systems`, :mod:`nibble_drake.diagrams` and
:mod:`nibble_drake.analysis.signals`; the studies, the diagnosis (``gap``), the benchmarks
and the commands use it, never the reverse.
"""
