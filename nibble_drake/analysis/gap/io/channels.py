"""The vocabulary of the measured-run format: channels, units, and its error type.

See docs/measured-data.md. Units are matched after :func:`normalise_unit`
(case-insensitive, ``²`` = ``^2``, ``°`` = ``deg`` ...).
"""

import difflib
import math
import re

from nibble_drake.errors import InputError

__all__ = ["CHANNELS", "SI_UNITS", "UNITS", "RunFileError", "accepted_units",
           "normalise_unit", "unit_factor", "unknown_channel"]

# Channel name -> physical dimension (keys of UNITS).
CHANNELS = {
    "sw_angular_acceleration": "angular_acceleration",
    "sw_angular_rate": "angular_rate",
    "pinion_angular_rate": "angular_rate",
    "tie_rod_force_left": "force",
    "tie_rod_force_right": "force",
    "rack_acceleration": "acceleration",
    "rack_housing_acceleration": "acceleration",
    "uca_acceleration_x": "acceleration",
    "uca_acceleration_y": "acceleration",
    "lca_acceleration_x": "acceleration",
    "lca_acceleration_y": "acceleration",
    "knuckle_yaw_rate": "angular_rate",
    "wheel_angle_left": "angle",
    "wheel_angle_right": "angle",
    "shaker_force": "force",
}
"""Known channel names and the physical dimension of each."""

_DEG = math.pi / 180.0
_G0 = 9.80665  # m/s^2, standard gravity
_LBF = 4.4482216152605  # N

# Dimension -> {unit spelling: factor to SI}; the first entry is the SI unit.
UNITS = {
    "angular_acceleration": {"rad/s^2": 1.0, "deg/s^2": _DEG, "rev/s^2": 2 * math.pi},
    "angular_rate": {"rad/s": 1.0, "deg/s": _DEG, "dps": _DEG, "rev/s": 2 * math.pi,
                     "rpm": 2 * math.pi / 60.0, "rev/min": 2 * math.pi / 60.0},
    "angle": {"rad": 1.0, "deg": _DEG, "rev": 2 * math.pi},
    "force": {"N": 1.0, "kN": 1e3, "daN": 10.0, "lbf": _LBF},
    "acceleration": {"m/s^2": 1.0, "g": _G0, "mm/s^2": 1e-3, "ft/s^2": 0.3048},
    "length": {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "in": 0.0254},
}
"""Accepted units per dimension (any spelling that normalises to one of these)."""

SI_UNITS = {"angular_acceleration": "rad/s^2", "angular_rate": "rad/s", "angle": "rad",
            "force": "N", "acceleration": "m/s^2", "length": "m"}
"""The SI unit of each dimension, as written for SI data."""


class RunFileError(InputError):
    """A measured run that cannot be used; the message names the file and the problem."""


# -------------------------------------------------------------------- units
def normalise_unit(text):
    """Canonical lower-case spelling of a unit: ``'Deg/Sec²'`` -> ``'deg/s^2'``."""
    u = str(text).strip().lower()
    for a, b in (("²", "^2"), ("**", "^"), ("°", "deg"), ("·", ""), (" ", ""),
                 ("degrees", "deg"), ("degree", "deg"), ("radians", "rad"),
                 ("radian", "rad"), ("newtons", "n"), ("newton", "n"), ("sec", "s"),
                 ("/s/s", "/s^2"), ("s^-2", "/s^2"), ("s^-1", "/s")):
        u = u.replace(a, b)
    u = re.sub(r"/s2$", "/s^2", u)
    return u.replace("//", "/")


_LOOKUP = {dim: {normalise_unit(u): f for u, f in table.items()}
           for dim, table in UNITS.items()}


def unit_factor(unit, dimension):
    """Factor converting a value in ``unit`` to SI for ``dimension`` (None if unknown)."""
    return _LOOKUP.get(dimension, {}).get(normalise_unit(unit))


def accepted_units(dimension):
    """The accepted units of a dimension, as a comma list for messages."""
    return ", ".join(UNITS[dimension])



def unknown_channel(name):
    """'unknown channel 'X' (did you mean 'Y'?)'."""
    close = difflib.get_close_matches(str(name), CHANNELS, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return f"unknown channel {str(name)[:60]!r}{hint}"
