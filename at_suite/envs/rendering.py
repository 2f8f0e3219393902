"""Offscreen frames with line segments drawn into the scene (rays, paths, coordinate axes).

Each segment is ``(start, end, width, rgba)``: world-frame end points (m), the width of the capsule
drawn between them (m) and its colour (four floats in [0, 1]). They are added to robosuite's offscreen
render context's scene as user geoms after :func:`mujoco.mjv_updateScene`, so they are depth-tested
against the scene like any geom, and are not part of the model.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

__all__ = ["Segment", "render_with_segments"]

Segment = tuple[Any, Any, float, Sequence[float]]
"""``(start xyz, end xyz, width m, rgba)``."""


def render_with_segments(env: Any, width: int, height: int, camera: str,
                         segments: Sequence[Segment]) -> np.ndarray:
    """RGB frame (H, W, 3, uint8, top row first) of robosuite env ``env`` (built with
    ``has_offscreen_renderer=True``) from its fixed camera ``camera``, with ``segments`` drawn in
    (those beyond the scene's free geom slots are left out)."""
    from robosuite.utils.binding_utils import _MjSim_render_lock

    model, data = env.sim.model._model, env.sim.data._data
    ctx = env.sim._render_context_offscreen
    with _MjSim_render_lock:  # as robosuite's MjRenderContext.render, the segments added to its scene
        if width > ctx.con.offWidth or height > ctx.con.offHeight:
            ctx.update_offscreen_size(max(width, model.vis.global_.offwidth),
                                      max(height, model.vis.global_.offheight))
        ctx.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        ctx.cam.fixedcamid = env.sim.model.camera_name2id(camera)
        scn = ctx.scn
        mujoco.mjv_updateScene(model, data, ctx.vopt, ctx.pert, ctx.cam, mujoco.mjtCatBit.mjCAT_ALL, scn)
        for a, b, w, rgba in list(segments)[:max(0, scn.maxgeom - scn.ngeom)]:
            g = scn.geoms[scn.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.zeros(9),
                                np.array(rgba, dtype=np.float32))
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, w / 2, np.asarray(a, dtype=float),
                                 np.asarray(b, dtype=float))
            scn.ngeom += 1
        mujoco.mjr_render(mujoco.MjrRect(0, 0, width, height), scn, ctx.con)
        img = ctx.read_pixels(width, height)
    return np.ascontiguousarray(img[::-1])
