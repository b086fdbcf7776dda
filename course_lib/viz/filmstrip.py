"""A filmstrip: rendered frames of a recorded episode in one row, no 3-D viewer needed.

MuJoCo renders offscreen, with the OpenGL backend ``import course_lib`` chose for this computer
(:mod:`course_lib.rendering`); each frame is the model put in the recorded state (``qpos``) and
drawn from one of its cameras. Where MuJoCo cannot render (a machine without a display and
without EGL or OSMesa) both functions raise
:class:`~course_lib.rendering.RenderingUnavailableError`, one line that says what to install.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..rendering import make_renderer

__all__ = ["render_states", "plot_filmstrip"]


def render_states(model: mujoco.MjModel, qpos, camera: str | int = -1, width: int = 320, height: int = 240) -> np.ndarray:
    """``(n, height, width, 3)`` RGB images of the model in each of the ``n`` states of ``qpos``.

    ``camera``: a camera name or id of the model (``-1``: MuJoCo's free camera). A tracking
    camera (``mode="trackcom"``, as the legged robots' ``track``) follows the robot.
    """
    qpos = np.atleast_2d(np.asarray(qpos, dtype=float))
    if qpos.shape[1] != model.nq:
        raise ValueError(f"qpos rows must have the model's {model.nq} entries; got shape {qpos.shape}.")
    if isinstance(camera, str) and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
        raise ValueError(f"the model has no camera {camera!r}.")
    data = mujoco.MjData(model)
    images = np.empty((len(qpos), height, width, 3), dtype=np.uint8)
    with make_renderer(model, height=height, width=width) as renderer:
        for i, q in enumerate(qpos):
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera)
            images[i] = renderer.render()
    return images


def plot_filmstrip(
    model: mujoco.MjModel,
    run: dict,
    frames: int = 6,
    camera: str | int = -1,
    title: str | None = None,
    width: int = 320,
    height: int = 240,
):
    """``frames`` evenly spaced moments of a run recorded with ``record_qpos=True`` (its ``qpos``
    and ``t``), rendered side by side with their times; returns the matplotlib figure."""
    import matplotlib.pyplot as plt

    if "qpos" not in run:
        raise ValueError("the run has no qpos: record it with simulate(..., record_qpos=True) or record_episode().")
    if frames < 1:
        raise ValueError(f"frames must be at least 1, got {frames}.")
    qpos, times = np.asarray(run["qpos"]), np.asarray(run["t"], dtype=float)
    rows = np.unique(np.linspace(0, len(qpos) - 1, frames).round().astype(int))
    images = render_states(model, qpos[rows], camera=camera, width=width, height=height)
    fig, axes = plt.subplots(1, len(rows), figsize=(2.4 * len(rows), 2.4 * height / width + 0.5), constrained_layout=True)
    for ax, image, row in zip(np.atleast_1d(axes), images, rows, strict=True):
        ax.imshow(image)
        ax.set_title(f"t = {times[row]:.1f} s", fontsize=9)
        ax.axis("off")
    if title:
        fig.suptitle(title)
    return fig
