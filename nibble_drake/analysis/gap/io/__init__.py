"""Measured runs and planned runs: what a campaign logged and what a test would be.

Holds the documented run format ``nibble-run/1`` (:mod:`~.runs`: metadata JSON beside a
CSV or MATLAB file, loading, writing and checking), its channel vocabulary and accepted
units (:mod:`~.channels`), the file readers (:mod:`~.readers`), the rule that one
directory is one data set (:mod:`~.data_sets`) and the ``--runs`` grammar of planned and
synthetic runs (:mod:`~.specs`). SI inside; the units a file declares are converted on
reading. First room of ``analysis/gap``: it may import the foundation modules and
:mod:`nibble_drake.systems` only, and no other room of ``gap`` (they all import it).
"""
