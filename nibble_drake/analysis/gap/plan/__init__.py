"""Test planning: which runs best separate the explanations a diagnosis leaves open.

Holds the separation of two candidates on planned runs (:mod:`~.separation`: distances in
units of the measurement noise, least-squares terms with refits and nuisance) and the
choice of runs and channels (:mod:`~.suggest`: ``diagnose --suggest N``, ``plan``, the
test plan's grid). It reads a :class:`~nibble_drake.analysis.gap.fit.diagnose.Diagnosis`
through its public fields. Fourth room of ``analysis/gap``, beside ``report``: it may
import ``io``, ``model`` and ``fit``; never ``report`` (they do not import each other) or
``checks``.
"""
