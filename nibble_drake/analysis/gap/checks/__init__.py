"""Blind checks: synthetic truths the diagnosis and the planner never see, and their scores.

Holds the synthesis of measured-like runs from a withheld truth with the forward model
(:mod:`~.synth`) and with the Drake time domain (:mod:`~.truth_time`), the blind check of
the diagnosis (:mod:`~.check`: write, delete the key, reload, diagnose, score) and the
check of the planner's suggestions (:mod:`~.plan_check`). Last room of ``analysis/gap``:
it may import every other room (``io``, ``model``, ``fit``, ``report``, ``plan``); none of
them imports it.
"""
