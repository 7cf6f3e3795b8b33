"""Studies: many independent evaluations, run resumably, and the models they run.

This room holds the study machinery: :mod:`~.cases` (hashable cases with stable ids, the
:class:`~.cases.Study`), :mod:`~.executors` (serial, process pool, Dask), :mod:`~.store`
(the atomic, resumable result store) and :mod:`~.sweep` (:func:`~.sweep.run_study`, the
public face re-exporting the three, and the generic ``python -m`` driver); the studies
built on it: :mod:`~.sensitivity` / :mod:`~.vehicle_sensitivity` (generic variations,
gradients, Sobol' indices / the vehicle adapter), :mod:`~.tolerance` /
:mod:`~.vehicle_tolerance` (admissible nonuniformity, generic / vehicle) and
:mod:`~.population` (tire populations); and the model adapters they run:
:mod:`~.study_models` (the ``--model`` table), :mod:`~.vehicle_case` (the vehicle's speed
case) and :mod:`~.standin_cases` (cheap stand-ins for the machinery). It may import the
foundation modules, :mod:`nibble_drake.systems`, :mod:`nibble_drake.diagrams` and the
analysis rooms ``signals``, ``linear``, ``periodic`` and ``time_domain``; never
``identification``, ``gap`` or the commands, and those rooms never import it back except
``gap`` and the commands.
"""
