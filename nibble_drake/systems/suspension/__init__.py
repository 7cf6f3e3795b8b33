"""Double-wishbone front corner(s) as a Drake MultibodyPlant (thesis ch. 4, App. C).

Per corner (corner frame = thesis global frame: x forward, y outboard, z up,
origin on the lower-arm pivot axis midway between its bushings):

- lower and upper control arms, each on a ``PrismaticJoint`` along its pivot
  axis (the axial bushing compliance: ``PrismaticSpring`` + joint damping,
  thesis DX_LCA, DX_UCA), optionally preceded by two radial (y, z) slides
  with ``bushing_radial_to_axial_ratio`` times the axial stiffness and
  damping (``radial_bushing_compliance``), followed by a ``RevoluteJoint`` about that axis
  (alpha_LCA, alpha_UCA, zero at the Table 4.1 design position, positive
  when the outboard end rises);
- the knuckle (spindle) on a ``BallRpyJoint`` at the lower ball joint, whose
  roll-pitch-yaw are zero at the curb configuration (so no gimbal lock);
- the kinematic loop closed at the upper ball joint by a
  ``LinearBushingRollPitchYaw`` with zero torque gains (drake-idioms.md s.1);
- the wheel/tire assembly welded to the knuckle at the wheel centre (the
  wheel's spin is the tire's: no spin DOF);
- gravity.

The strut spring-damper, the tie rods, the hub forces, the lateral tire force
F_y = -C_alpha * toe_in at the contact point (thesis eq. 4.25-4.26) and its
aligning moment are applied by one TemplateSystem, :class:`SuspensionLoads`,
through the plant's applied-spatial-force input. It owns the tie rods because
their inner ends move with the rack, a state of the steering system.

Left and right corners come from one description: the right corner is the
mirror image of the left (y -> -y) about the vehicle centreline, each corner
frame ``corner_lateral_offset`` from it. World frame = vehicle frame: x
forward, y to the vehicle's left, z up.

One concern per module: :mod:`~.kinematics` (the rigid configuration and the alignment,
numpy only), :mod:`~.corner` (one corner's bodies, joints and bushings:
:func:`add_corner`), :mod:`~.lateral` (the lateral tire force, its relaxation and the
aligning moment), :mod:`~.loads` (the :class:`SuspensionLoads` system) and
:mod:`~.assembly` (:func:`add_suspension`, the mirror coordinates, the curb solve
:func:`solve_curb` and :func:`corner_report`). They import downward only: ``kinematics``
and ``lateral`` import no other module of this package, ``corner`` imports ``kinematics``,
``loads`` imports ``lateral``, ``assembly`` imports ``kinematics``, ``corner`` and
``loads``; a module here imports a sibling by its full path, never this package (it
re-exports them). The package may import the foundation modules (``errors``, ``params``,
...) and the other systems, never :mod:`nibble_drake.diagrams`, the analysis or the
commands (they use it). The names below are those of the former
``nibble_drake.systems.suspension`` module, private ones included (``_CURB_CACHE`` is the
curb cache itself, not a copy).

Units: SI throughout (m, rad, N, N m, kg).
"""

from nibble_drake.systems.suspension.assembly import (
    _CURB_CACHE,
    _Q_NAMES,
    _RADIAL_NAMES,
    MIRROR_SIGNS,
    CurbSolution,
    SuspensionModel,
    _curb_key,
    add_suspension,
    corner_report,
    default_static_wheel_load,
    side_coordinates,
    solve_curb,
)
from nibble_drake.systems.suspension.corner import (
    CornerHandles,
    _inertia_about_com,
    add_corner,
    wheel_inertia,
)
from nibble_drake.systems.suspension.kinematics import (
    GRAVITY,
    MIRROR,
    SIDES,
    CornerKinematics,
    _rot_x,
    _rot_y,
    _side_sign,
    alignment,
    kinematic_configuration,
)
from nibble_drake.systems.suspension.loads import (
    SuspensionLoads,
    SuspensionLoads_,
    _loads_constants,
)

__all__ = [
    "GRAVITY", "MIRROR", "MIRROR_SIGNS", "SIDES", "CornerHandles", "CornerKinematics",
    "CurbSolution", "SuspensionLoads", "SuspensionLoads_", "SuspensionModel", "_CURB_CACHE",
    "_Q_NAMES", "_RADIAL_NAMES", "_curb_key", "_inertia_about_com", "_loads_constants",
    "_rot_x", "_rot_y", "_side_sign", "add_corner", "add_suspension", "alignment",
    "corner_report", "default_static_wheel_load", "kinematic_configuration",
    "side_coordinates", "solve_curb", "wheel_inertia",
]
