"""The fit of the gap: from measured runs and the forward model to a diagnosis.

Holds the order features of a run (:mod:`~.features`), the alignment of a run's unknown
phases (:mod:`~.align`), the per-channel gap and its location (:mod:`~.locate`), the fit's
weights, residual layout and the usable-channel rule (:mod:`~.weights`), the build
tolerance fitted as nuisance (:mod:`~.nuisance`), the parameter screen (:mod:`~.screen`),
the parameter intervals (:mod:`~.intervals`), the fitting problem and the selection of
effects (:mod:`~.problem`, :mod:`~.selection`) and the diagnosis pipeline
(:mod:`~.diagnose`). Third room of ``analysis/gap``: it may import ``io`` and ``model``;
never ``report``, ``plan`` or ``checks`` (they import it).
"""
