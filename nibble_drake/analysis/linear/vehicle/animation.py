"""Standalone Meshcat HTML animation of a vehicle mode shape.

The vehicle plant carries no geometry (it is a dynamics model), so the animation draws
its own stand-ins: a sphere at every suspension body's frame (arms, knuckle, slides),
the wheel as a disc on the knuckle, the rack as a bar sliding along the vehicle's y
axis and the steering wheel as a disc turning about its column. Every frame sets the
plant positions to ``q0 + Re(phi_q e^{j theta})`` (the shape scaled so that its largest
position or steering entry is ``amplitude``), reads the body poses from the plant and
records them in a ``MeshcatAnimation``; ``Meshcat.StaticHtml()`` writes one
self-contained file. One cycle lasts ``display_period_s`` whatever the mode frequency.
"""

import math

import numpy as np


def animate_vehicle_mode(vlm, mode, path, *, amplitude=0.05, cycles=2, frames_per_cycle=32,
                         display_period_s=1.5, meshcat=None):
    """Write ``path`` (HTML) animating ``mode`` of a :class:`VehicleLinearModel`.

    Args:
        vlm: the :class:`~nibble_drake.analysis.linear.vehicle.VehicleLinearModel`.
        mode: a :class:`~nibble_drake.analysis.linear.Mode` of ``vlm.modes()``.
        path: output file.
        amplitude: largest coordinate excursion drawn (m or rad; exaggerated).

    Returns:
        ``path``.
    """
    from pydrake.geometry import Box, Cylinder, Meshcat, MeshcatAnimation, Rgba, Sphere
    from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
    from pydrake.multibody.tree import BodyIndex

    vm = vlm.vehicle_model
    plant = vm.plant
    lin = vlm.base
    idx = lin.state_layout["plant"]
    nq = plant.num_positions()
    q0 = lin.x0[idx[:nq]]
    phi = np.asarray(mode.shape, dtype=complex)
    steer = lin.state_layout["steering"]
    moving = np.concatenate([phi[idx[:nq]], phi[steer[:3]]])
    peak = np.max(np.abs(moving))
    if peak == 0:
        raise ValueError("the mode does not move the suspension or the steering")
    phi = phi / peak * amplitude
    mc = meshcat if meshcat is not None else Meshcat()
    mc.Delete()
    ctx = plant.CreateDefaultContext()
    bodies = [plant.get_body(BodyIndex(i)) for i in range(1, plant.num_bodies())]
    for b in bodies:
        mc.SetObject(f"/mode/{b.name()}", Sphere(0.03), Rgba(0.2, 0.4, 0.8, 1.0))
    knuckles = [b for b in bodies if "knuckle" in b.name()]
    for b in knuckles:
        mc.SetObject(f"/mode/{b.name()}/wheel", Cylinder(0.38, 0.25), Rgba(0.1, 0.1, 0.1, 0.6))
    mc.SetObject("/mode/rack", Box(0.05, 1.2, 0.05), Rgba(0.8, 0.3, 0.2, 1.0))
    mc.SetObject("/mode/steering_wheel", Cylinder(0.19, 0.03), Rgba(0.3, 0.7, 0.3, 1.0))
    mc.SetObject("/mode/steering_wheel/spoke", Box(0.36, 0.03, 0.04), Rgba(0.9, 0.9, 0.9, 1))
    fps = frames_per_cycle / display_period_s
    anim = MeshcatAnimation(frames_per_second=fps)
    n_frames = int(cycles * frames_per_cycle) + 1
    spin_axis = RotationMatrix(RollPitchYaw(math.pi / 2, 0.0, 0.0))
    for k in range(n_frames):
        th = 2 * math.pi * k / frames_per_cycle
        e = np.exp(1j * th)
        q = q0 + np.real(phi[idx[:nq]] * e)
        plant.SetPositions(ctx, q)
        for b in bodies:
            X = plant.EvalBodyPoseInWorld(ctx, b)
            anim.SetTransform(k, f"/mode/{b.name()}", X)
        for b in knuckles:
            anim.SetTransform(k, f"/mode/{b.name()}/wheel", RigidTransform(spin_axis,
                                                                           [0, 0, 0]))
        s = np.real(phi[steer[:3]] * e)
        anim.SetTransform(k, "/mode/rack", RigidTransform([0.3, s[0], 0.3]))
        anim.SetTransform(k, "/mode/steering_wheel", RigidTransform(
            RotationMatrix(RollPitchYaw(0.0, -math.radians(65.0), 0.0)).multiply(
                RotationMatrix.MakeZRotation(float(s[2]))), [-0.8, 0.4, 0.9]))
    mc.SetAnimation(anim)
    html = mc.StaticHtml()
    with open(path, "w") as f:
        f.write(html)
    return path
