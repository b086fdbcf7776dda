"""What the MuJoCo lessons share: loading a model from ``models/``, an agent step made of
several physics steps, the previous action, warnings checks and headless rendering."""

from __future__ import annotations

import math
import pathlib

import gymnasium as gym
import mujoco
import numpy as np

from ._checks import check_action

__all__ = ["MODELS_DIR", "model_path", "rpy_from_matrix", "MujocoLessonEnv"]

#: The repository's ``models/`` folder (one folder per robot, MuJoCo Menagerie layout).
MODELS_DIR = pathlib.Path(__file__).resolve().parent.parent.parent / "models"


def model_path(relative: str) -> pathlib.Path:
    """Absolute path of a model file under ``models/``, with a clear error when it is missing."""
    path = MODELS_DIR / relative
    if not path.is_file():
        raise FileNotFoundError(f"Model file {path} is missing; the course's models/ folder must sit beside course_lib/.")
    return path


def rpy_from_matrix(r: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (rad): z-y-x Euler angles of a rotation matrix."""
    roll = math.atan2(r[2, 1], r[2, 2])
    pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    yaw = math.atan2(r[1, 0], r[0, 0])
    return np.array([roll, pitch, yaw])


class MujocoLessonEnv(gym.Env):
    """Base of the MuJoCo lesson envs.

    Subclasses set ``MODEL_FILE`` (relative to ``models/``), ``SAMPLE_TIME`` (agent step, s)
    and implement ``_observation()``, ``_apply_action(action)`` (write ``data.ctrl`` /
    ``qfrc_applied`` from a checked action), ``_reward() -> (reward, terms)``,
    ``_terminated()`` and ``_reset_state(options)``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}
    MODEL_FILE: str = ""
    SAMPLE_TIME: float = 0.01

    def __init__(self, render_mode: str | None = None, width: int = 640, height: int = 480, camera: str | int | None = None):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}.")
        spec = mujoco.MjSpec.from_file(str(model_path(self.MODEL_FILE)))
        self._edit_spec(spec)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.frame_skip = round(self.SAMPLE_TIME / self.model.opt.timestep)
        if abs(self.frame_skip * self.model.opt.timestep - self.SAMPLE_TIME) > 1e-9:
            raise ValueError(
                f"{self.MODEL_FILE}: timestep {self.model.opt.timestep} does not divide the sample time {self.SAMPLE_TIME}."
            )
        self.render_mode = render_mode
        self._render_size = (height, width)
        self._camera = camera
        self._renderer = None
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.SAMPLE_TIME)}

    def _edit_spec(self, spec: mujoco.MjSpec) -> None:
        """Change the model before it is compiled (e.g. gravity compensation); default: none."""

    # ------------------------------------------------------------------ shared mechanics
    def _checked(self, action) -> np.ndarray:
        return check_action(self.action_space, action, type(self).__name__)

    def _simulate(self) -> None:
        """Advance the physics by one agent step; fail loudly if MuJoCo became unstable."""
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        mujoco.mj_forward(self.model, self.data)  # positions, velocities, contacts of the new state
        if not np.all(np.isfinite(self.data.qpos)) or self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            raise RuntimeError(f"{type(self).__name__}: the simulation became unstable (NaN or bad acceleration). Reset the env.")

    @property
    def time(self) -> float:
        return float(self.data.time)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            height, width = self._render_size
            self._renderer = mujoco.Renderer(self.model, height=height, width=width)
        cam = self._camera if self._camera is not None else -1
        self._renderer.update_scene(self.data, camera=cam)
        return self._renderer.render()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
