"""Measured runs and planned runs: what a campaign logged and what a test would be.

Holds the documented run format ``nibble-run/1`` (:mod:`~.runs`: metadata JSON beside a
CSV or MATLAB file, loading, writing and checking), its channel vocabulary and accepted
units (:mod:`~.channels`), the metadata's checked values and the modal shaker
(:mod:`~.metadata_values`), the file readers (:mod:`~.readers`), the logger files MDF4,
MDF 3 and TDMS (:mod:`~.loggers`, the optional ``mdf`` extra) read through a campaign's
channel map (:mod:`~.mapping`, ``nibble-map/1``) and converted to the run format
(:mod:`~.convert`, ``runs convert``), the model-free data-quality checks
(:mod:`~.quality`), the rule that one directory is one data set (:mod:`~.data_sets`) and
the ``--runs`` grammar of planned and synthetic runs (:mod:`~.specs`). SI inside; the
units a file declares are converted on reading. First room of ``analysis/gap``: it may
import the foundation modules and :mod:`nibble_drake.systems` only, and no other room of
``gap`` (they all import it).
"""
