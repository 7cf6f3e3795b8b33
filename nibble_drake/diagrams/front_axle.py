"""The front axle: left and right corners on one rack, each wheel with its own nonuniformity.

This is how the truck was tested (thesis App. D): wheel weights on one or
both sides, with their relative angle (phasing) set by where the weights sit
and drifting when the rolling radii differ. Both tie rods load the same rack,
so the rack sees the difference of the two corners' tie-rod forces: equal
weights in phase push the knuckles into mirror-image toe motions whose tie-rod
forces act on the rack in opposite senses, and the rack excitation nearly
cancels; 180 degrees apart they add.

The assembly (one MultibodyPlant with both mirrored corners, one tire per
side, one steering system and its friction) is
:func:`nibble_drake.diagrams.corner.build_vehicle_model` with
``sides=("left", "right")``; outputs carry the side as a suffix
(``tie_rod_force_left``, ``tie_rod_force_right``, ...).
"""

from nibble_drake.diagrams.corner import build_vehicle_model


def build_front_axle(vehicle, **kwargs):
    """Both front corners on one rack (see ``build_vehicle_model`` in ``corner``).

    Args:
        vehicle: :class:`~nibble_drake.params.Vehicle`.
        **kwargs: ``speed``, ``condition``, ``friction``, ``nonuniformity`` (dict with
            "left" and "right" :class:`~nibble_drake.params.Nonuniformity`),
            ``force_variation``, ``split_contributions``.

    Returns:
        :class:`~nibble_drake.diagrams.corner.VehicleModel`.
    """
    return build_vehicle_model(vehicle, sides=("left", "right"), **kwargs)
