"""Standalone Meshcat HTML animation of a vehicle mode shape.

The vehicle plant carries no geometry (it is a dynamics model), so the animation draws
its own stand-ins: a sphere at every suspension body's frame (arms, knuckle, slides),
the wheel as a disc on the knuckle, the rack as a bar sliding along the vehicle's y
axis and the steering wheel as a disc turning about its column. Every frame sets the
plant positions to ``q0 + Re(phi_q e^{j theta})`` (the shape scaled so that its largest
position or steering entry is ``amplitude``), reads the body poses from the plant and
records them in a ``MeshcatAnimation``; ``Meshcat.StaticHtml()`` writes one
self-contained file. One cycle lasts ``display_period_s`` whatever the mode frequency.
The page says which mode it shows (index, frequency, damping ratio, label: a caption at its
top left and its title) and its default camera frames the model
(``Meshcat.SetCameraPose``, recorded in the static page).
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
    plant.SetPositions(ctx, q0)
    points = [plant.EvalBodyPoseInWorld(ctx, b).translation() for b in bodies]
    for b in knuckles:  # the wheel disc's extent about its knuckle
        c = plant.EvalBodyPoseInWorld(ctx, b).translation()
        points += [c + np.array(o) for o in ((0.38, 0, 0.38), (-0.38, 0, -0.38))]
    points += [np.array([0.3, y, 0.3]) for y in (-0.6, 0.6)]  # the rack's ends
    points += [np.array([-0.8, 0.4, 0.9])]  # the steering wheel
    camera, target = camera_framing(points)
    mc.SetCameraPose(camera, target)
    mc.SetProperty("/Grid", "visible", False)  # the 10 m floor grid dwarfs a 1 m model
    html = label_page(mc.StaticHtml(), mode_title(mode))
    with open(path, "w") as f:
        f.write(html)
    return path


def mode_title(mode):
    """What the page shows: ``'mode 3: 14.02 Hz, damping ratio 0.052, steering wheel
    torsion'`` (the mode's index in the ``modes`` JSON, damped frequency, label)."""
    text = (f"mode {mode.index}: {mode.frequency_hz:.2f} Hz, damping ratio "
            f"{mode.damping_ratio:.3f}, {mode.label}")
    return text + (" [penalty mode]" if getattr(mode, "is_penalty", False) else "")


def camera_framing(points, *, direction=(1.0, -1.4, 0.8), margin=1.0, fov_deg=75.0):
    """(camera position, target), m in the world frame, that frame ``points``: the target at
    the centre of their bounding box, the camera along ``direction`` at the distance where
    the bounding sphere (radius x ``margin``) fills the vertical field of view
    (``fov_deg``, Meshcat's default perspective camera)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.1) * margin
    d = np.asarray(direction, dtype=float)
    d /= np.linalg.norm(d)
    distance = radius / math.sin(math.radians(fov_deg) / 2)
    return centre + distance * d, centre


def label_page(html, title):
    """The Meshcat page with ``title`` as a fixed caption at its top left (and as the
    page's ``<title>``): plain HTML, no script."""
    import html as html_lib

    text = html_lib.escape(title)
    caption = ('<div id="nibble-mode-title" style="position:fixed;top:8px;left:8px;'
               "z-index:10;background:rgba(255,255,255,0.85);padding:4px 8px;"
               f'font:15px sans-serif;border-radius:4px">{text}</div>')
    html = html.replace("<title>Drake MeshCat</title>", f"<title>{text}</title>", 1)
    return html.replace("<body>", "<body>\n  " + caption, 1)
