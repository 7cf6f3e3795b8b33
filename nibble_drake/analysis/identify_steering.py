"""Deprecated alias (moved in issue 19), kept for one release: use the module below."""

from nibble_drake.analysis._deprecated import moved

_module, __getattr__, __dir__, __all__ = moved(
    "nibble_drake.analysis.identify_steering",
    "nibble_drake.analysis.identification.identify_steering",
)

if __name__ == "__main__":
    raise SystemExit(_module.main())
