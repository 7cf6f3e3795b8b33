"""Deprecated alias of :mod:`nibble_drake.analysis.gap.io.runs` (moved in issue 25)."""

from nibble_drake.analysis._deprecated import moved

_module, __getattr__, __dir__, __all__ = moved(__name__, "nibble_drake.analysis.gap.io.runs")
