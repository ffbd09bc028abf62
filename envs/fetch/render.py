"""RGB frames of Fetch states with MuJoCo's offscreen renderer (host side, one state at a time).

Needs an offscreen OpenGL: `envs` sets MUJOCO_GL=egl when it is unset and there is no display (MuJoCo
reads it once, when it is first imported). Without one, `render` raises `RenderingUnavailable` with the
reason, and the tests skip with it.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from envs.video import write_video

# gymnasium's DEFAULT_CAMERA_CONFIG
CAMERA = {"distance": 2.5, "azimuth": 132.0, "elevation": -14.0, "lookat": (1.3, 0.75, 0.55)}
_RENDERERS: dict = {}


class RenderingUnavailable(RuntimeError):
    """No offscreen OpenGL context could be made."""


def _renderer(model: mujoco.MjModel, width: int, height: int):
    key = (id(model), width, height)
    if key not in _RENDERERS:
        try:
            _RENDERERS[key] = mujoco.Renderer(model, height, width)
        except Exception as err:  # noqa: BLE001 - GL failures come as many types
            raise RenderingUnavailable(
                f"MuJoCo could not open an offscreen OpenGL context (MUJOCO_GL="
                f"{__import__('os').environ.get('MUJOCO_GL', '')!r}): {type(err).__name__}: {err}. "
                "Install EGL or OSMesa and set MUJOCO_GL=egl or osmesa before importing mujoco.") from err
    return _RENDERERS[key]


def render(env, state, width: int = 480, height: int = 480, camera: str | int = -1) -> np.ndarray:
    """(height, width, 3) uint8 frame of one unbatched env state; the goal is drawn as the red target site."""
    model = env.model
    pipeline = state.pipeline_state
    data = mujoco.MjData(model)
    data.qpos[:] = np.asarray(pipeline.physics.qpos, np.float64)
    data.qvel[:] = np.asarray(pipeline.physics.qvel, np.float64)
    target = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "target0")
    saved = model.site_pos[target].copy()
    mujoco.mj_forward(model, data)
    # as gymnasium's _render_callback: place the target site at the goal
    offset = data.site_xpos[target] - model.site_pos[target]
    model.site_pos[target] = np.asarray(pipeline.goal, np.float64) - offset
    mujoco.mj_forward(model, data)
    renderer = _renderer(model, width, height)
    if camera == -1:
        cam = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(model, cam)
        cam.distance, cam.azimuth, cam.elevation = CAMERA["distance"], CAMERA["azimuth"], CAMERA["elevation"]
        cam.lookat[:] = CAMERA["lookat"]
        renderer.update_scene(data, cam)
    else:
        renderer.update_scene(data, camera)
    frame = renderer.render().copy()
    model.site_pos[target] = saved
    return frame


def save_video(env, states, path: str | Path, width: int = 320, height: int = 320, fps: int = 25) -> Path:
    """Render a rollout (env states stacked over time, unbatched) and write it as .mp4 or .gif."""
    import jax

    n = int(np.asarray(states.pipeline_state.t).shape[0])
    frames = [render(env, jax.tree.map(lambda x, i=i: x[i], states), width, height) for i in range(n)]
    return write_video(np.stack(frames), path, fps=fps)
