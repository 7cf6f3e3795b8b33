"""Standalone Meshcat HTML animation of a mode shape of a MultibodyPlant Diagram.

The plant's positions are set to ``q0 + amplitude * Re(phi_q e^{i theta})`` for
``theta`` over whole cycles, each frame published through the Diagram's
``MeshcatVisualizer`` while it records; the recording is then written with
``Meshcat.StaticHtml()`` as one self-contained HTML file that opens without a server.
The animation runs slowed down: one cycle takes ``display_period_s`` seconds whatever
the mode's real frequency.
"""

import numpy as np


def _find_visualizer(diagram):
    from pydrake.geometry import MeshcatVisualizer

    for sub in diagram.GetSystems():
        if isinstance(sub, MeshcatVisualizer):
            return sub
    raise ValueError("the diagram has no MeshcatVisualizer; add one with "
                     "MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)")


def animate_mode_html(*, diagram, context, plant, meshcat, mode_shape, path,
                      amplitude=0.05, position_indices=None, cycles=2,
                      frames_per_cycle=32, display_period_s=1.0, visualizer=None):
    """Write an HTML animation of one mode shape.

    Args:
        diagram: the Diagram holding ``plant``, its SceneGraph and a MeshcatVisualizer.
        context: the Diagram's context at the operating point (restored afterwards).
        plant: the MultibodyPlant whose positions the mode moves.
        meshcat: the ``Meshcat`` instance the visualizer publishes to.
        mode_shape: complex shape, either over the plant's positions (length nq) or
            over the Diagram state with ``position_indices`` picking the plant's q.
        path: output HTML file.
        amplitude: largest displacement of any position coordinate (m or rad).
        cycles, frames_per_cycle, display_period_s: animation timing.
        visualizer: the MeshcatVisualizer (found in ``diagram`` when omitted).

    Returns:
        ``path``.
    """
    vis = visualizer if visualizer is not None else _find_visualizer(diagram)
    phi = np.asarray(mode_shape, dtype=complex)
    if position_indices is not None:
        phi = phi[np.asarray(position_indices, int)]
    nq = plant.num_positions()
    if phi.size != nq:
        raise ValueError(f"mode_shape has {phi.size} position entries; the plant has {nq}")
    peak = np.max(np.abs(phi))
    if peak == 0:
        raise ValueError("mode_shape is zero")
    phi = phi / peak * amplitude
    ctx = context.Clone()
    plant_ctx = plant.GetMyMutableContextFromRoot(ctx)
    q0 = plant.GetPositions(plant_ctx).copy()
    n_frames = int(cycles * frames_per_cycle) + 1
    dt = display_period_s / frames_per_cycle
    vis.DeleteRecording()
    vis.StartRecording(set_transforms_while_recording=False)
    for k in range(n_frames):
        theta = 2.0 * np.pi * k / frames_per_cycle
        ctx.SetTime(k * dt)
        plant.SetPositions(plant_ctx, q0 + np.real(phi * np.exp(1j * theta)))
        diagram.ForcedPublish(ctx)
    vis.StopRecording()
    vis.PublishRecording()
    with open(path, "w", encoding="utf-8") as f:
        f.write(meshcat.StaticHtml())
    return path
