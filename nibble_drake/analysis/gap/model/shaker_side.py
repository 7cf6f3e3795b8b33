"""A modal test with the shaker on the left tie rod: the right-side rig model, mirrored.

The rig models of the forward model (``model.forward.linearise_rig_core``) put the shaker
on the **right** tie rod: on the ``steering`` rig both tie rods are off their knuckles, on
``vehicle_one_knuckle`` only the right one (the left knuckle stays on the rack); the
shaker's rod gauge reads minus the shaker force (a force pushing the rack toward the
vehicle's left compresses the right rod). A test with the shaker on the **left** rod
(``shaker.side: left``, docs/measured-data.md) is the mirror image of that rig about the
vehicle's centre plane, with the shaker force reversed (a lateral force changes sign in
the mirror). For a model symmetric left to right (the built-in vehicles are) that gives,
for the same shaker force F along +x_rack:

* the steering channels (SW, pinion, rack, rack housing: odd in the mirror, and the force
  reversed) unchanged;
* ``tie_rod_force_left`` = minus the model's right rod (the shaker's rod, now in tension:
  +F on the steering rig), ``tie_rod_force_right`` = minus the model's left rod (the right
  knuckle on the rack on ``vehicle_one_knuckle``, nothing on ``steering``);
* the left corner's instruments (arm accelerometers, knuckle gyro) on a knuckle off the
  rack: nothing (predicted zero, so the diagnosis does not use them).

On the ``axle`` rig (both knuckles on the rack, the shaker force on the rack) the side
changes nothing the model predicts.
"""

__all__ = ["LEFT_CORNER", "MIRRORED_RIGS", "mirrored_side", "on_shaker_side"]

MIRRORED_RIGS = ("steering", "vehicle_one_knuckle")
"""The rigs whose shaker tie rod is off its knuckle, so the side matters."""

LEFT_CORNER = ("uca_acceleration_x", "uca_acceleration_y", "lca_acceleration_x",
               "lca_acceleration_y", "knuckle_yaw_rate")
"""The left corner's instrument channels (the thesis's instrumented corner)."""


def mirrored_side(run):
    """The shaker side of a modal run whose rig model must be mirrored (``"left"`` on a
    rig of :data:`MIRRORED_RIGS`), else None."""
    shaker = getattr(run, "shaker", None)
    side = getattr(shaker, "side", None) if run.test == "modal" else None
    rig = getattr(run, "rig", None) or MIRRORED_RIGS[0]  # runs.DEFAULT_RIG
    return side if side == "left" and rig in MIRRORED_RIGS else None


def on_shaker_side(phasors, side, rig):
    """Predicted phasors ``{channel: {order: complex}}`` of the right-side rig model turned
    into those of a test with the shaker on ``side`` (see the module text); the same dict
    when ``side`` is ``"right"`` (or None) or the rig is not mirrored."""
    if side in (None, "right") or rig not in MIRRORED_RIGS:
        return phasors
    out = dict(phasors)
    zero = {1: 0j, 2: 0j}
    left, right = phasors.get("tie_rod_force_left"), phasors.get("tie_rod_force_right")
    if "tie_rod_force_left" in phasors:
        out["tie_rod_force_left"] = {k: -v for k, v in (right or zero).items()}
    if "tie_rod_force_right" in phasors:
        out["tie_rod_force_right"] = {k: -v for k, v in (left or zero).items()}
    for c in LEFT_CORNER:
        if c in out:
            out[c] = dict(zero)
    return out
