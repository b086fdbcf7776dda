"""What the MuJoCo lessons share: loading a model from ``models/``, an agent step made of
several physics steps, action, keyword and stability checks, name lookups and offscreen rendering."""

from __future__ import annotations

import math
import pathlib

import gymnasium as gym
import mujoco
import numpy as np

from ..rendering import make_renderer
from ._checks import ActionChecker, int_keyword

__all__ = ["MODELS_DIR", "model_path", "rpy_from_matrix", "MujocoLessonEnv"]

#: The repository's ``models/`` folder (one folder per robot, MuJoCo Menagerie layout).
MODELS_DIR = pathlib.Path(__file__).resolve().parent.parent.parent / "models"

_BAD_QACC = int(mujoco.mjtWarning.mjWARN_BADQACC)  # index of MuJoCo's bad-acceleration warning counter


def model_path(relative: str) -> pathlib.Path:
    """Absolute path of a model file under ``models/``, with a clear error when it is missing."""
    path = MODELS_DIR / relative
    if not path.is_file():
        raise FileNotFoundError(f"Model file {path} is missing; the course's models/ folder must sit beside course_lib/.")
    return path


def rpy_from_matrix(r) -> np.ndarray:
    """Roll, pitch, yaw (rad): z-y-x Euler angles of a rotation matrix (3 x 3, or its 9 entries row by row)."""
    return np.array(_rpy(np.asarray(r, dtype=float).reshape(-1).tolist()))


def _rpy(r: list[float]) -> tuple[float, float, float]:
    """:func:`rpy_from_matrix` of a matrix given as its 9 entries (a list, row by row)."""
    return math.atan2(r[7], r[8]), math.asin(max(-1.0, min(1.0, -r[6]))), math.atan2(r[3], r[0])


def index_of(addresses) -> slice | np.ndarray:
    """A slice for consecutive ascending addresses (indexing with it is a view), else the array."""
    a = np.asarray(addresses, dtype=int).reshape(-1)
    if a.size and np.array_equal(a, np.arange(a[0], a[0] + a.size)):
        return slice(int(a[0]), int(a[0]) + a.size)
    return a


class MujocoLessonEnv(gym.Env):
    """Base of the MuJoCo lesson envs.

    A subclass sets ``MODEL_FILE`` (relative to ``models/``), ``SAMPLE_TIME`` (the agent step, s,
    a whole number of the model's timesteps), ``MAX_STEPS`` (the time limit it is registered with,
    in agent steps) and ``REWARD_TERMS`` (the ``info`` keys of the reward's terms: each is what it
    adds to the reward, so that they sum to it). ``FINAL_TIME`` (the episode's length, s) follows:
    ``MAX_STEPS * SAMPLE_TIME`` (rounded to 1e-10 s), set on every subclass when it is created; a
    subclass need not set it, and one that sets another value is a ``TypeError`` at its ``class``
    statement. It implements Gymnasium's ``reset`` and ``step`` with these pieces:

    * ``_edit_spec(spec)``: change the model before it is compiled (default: nothing);
    * ``_checked(action)``: the action as a float64 array; ``ValueError`` for a wrong shape, values
      that are not real numbers (complex, say), NaN or a value outside the action space;
    * ``_simulate()``: one agent step of physics. It calls ``_advance()`` (``frame_skip`` calls
      of ``mj_step``; a subclass that reads something after each physics step overrides it),
      then recomputes the positions, frames and velocities of the new state (``mj_step`` leaves
      them at the state before its last integration) and raises ``RuntimeError`` if the
      simulation became unstable;
    * ``_id(kind, name)``: a model element's id, or a ``ValueError`` that names what is missing.

    The keywords are checked at construction, each with one line that names it and what it accepts:
    ``render_mode`` (``None`` or ``"rgb_array"``), ``width`` and ``height`` (whole numbers of
    pixels, at least 1) and ``camera`` (``None``, a camera name of the model, or a camera id,
    ``-1`` for MuJoCo's free camera). A subclass checks its own with the helpers of
    :mod:`course_lib.envs._checks` (``real_keyword``, ``bool_keyword``, ...).

    Time, in Gymnasium's MuJoCo names: ``dt`` (s per agent step, ``model.opt.timestep *
    frame_skip``), ``frame_skip`` (physics steps per agent step) and ``time`` (s since the reset,
    ``data.time``). The episode's time limit is the registration's (Gymnasium's ``TimeLimit``
    truncates after ``MAX_STEPS`` steps, ``FINAL_TIME`` s); the env itself never truncates.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}
    MODEL_FILE: str = ""
    SAMPLE_TIME: float = 0.01
    MAX_STEPS: int = 0
    FINAL_TIME: float = 0.0  # s, MAX_STEPS * SAMPLE_TIME (set on each subclass by __init_subclass__)
    REWARD_TERMS: tuple[str, ...] = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        final_time = round(cls.MAX_STEPS * cls.SAMPLE_TIME, 10)
        declared = cls.__dict__.get("FINAL_TIME", final_time)
        if not math.isclose(declared, final_time, rel_tol=1e-9, abs_tol=1e-12):
            raise TypeError(
                f"{cls.__name__}: FINAL_TIME = {declared!r} contradicts MAX_STEPS * SAMPLE_TIME = "
                f"{cls.MAX_STEPS} * {cls.SAMPLE_TIME} = {final_time} s; leave FINAL_TIME out (it follows)."
            )
        cls.FINAL_TIME = final_time

    def __init__(self, render_mode: str | None = None, width: int = 640, height: int = 480, camera: str | int | None = None):
        name = type(self).__name__
        if render_mode is not None and not (isinstance(render_mode, str) and render_mode == "rgb_array"):
            raise ValueError(f"{name}: render_mode must be None or 'rgb_array', got {render_mode!r}.")
        width, height = int_keyword(name, "width", width, 1, unit="pixels"), int_keyword(name, "height", height, 1, unit="pixels")
        if camera is not None and not isinstance(camera, str):
            camera = int_keyword(name, "camera", camera, -1, unit="(a camera id, -1 for the free camera) or a camera name")
        spec = mujoco.MjSpec.from_file(str(model_path(self.MODEL_FILE)))
        self._edit_spec(spec)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.frame_skip = round(self.SAMPLE_TIME / self.model.opt.timestep)
        if abs(self.frame_skip * self.model.opt.timestep - self.SAMPLE_TIME) > 1e-9:
            raise ValueError(
                f"{self.MODEL_FILE}: timestep {self.model.opt.timestep} does not divide the sample time {self.SAMPLE_TIME}."
            )
        if isinstance(camera, str):
            self._id(mujoco.mjtObj.mjOBJ_CAMERA, camera)  # a ValueError that names the camera the model lacks
        elif camera is not None and camera >= self.model.ncam:
            raise ValueError(f"{name}: camera must be -1 (the free camera) or a camera id below {self.model.ncam}, got {camera}.")
        self.render_mode = render_mode
        self._render_size = (height, width)
        self._camera = camera
        self._renderer = None
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.SAMPLE_TIME)}
        self._checker = None
        self._warnings = self.data.warning.number  # set again by _bind_views, which subclasses call

    def _bind_views(self) -> None:
        """The views into ``self.data`` that the env reads at every step (MjData's arrays keep their
        memory). Called at construction and after unpickling or ``copy.deepcopy``, which copy the
        data; a subclass that keeps views of its own extends it."""
        self._warnings = self.data.warning.number  # MuJoCo's warning counters

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._bind_views()

    @property
    def dt(self) -> float:
        """Seconds per agent step: ``model.opt.timestep * frame_skip`` (``SAMPLE_TIME``)."""
        return self.model.opt.timestep * self.frame_skip

    @property
    def time(self) -> float:
        """Simulated seconds since the reset."""
        return float(self.data.time)

    def _edit_spec(self, spec: mujoco.MjSpec) -> None:
        """Change the model before it is compiled (e.g. gravity compensation); default: none."""

    def _id(self, kind: mujoco.mjtObj, name: str) -> int:
        """Id of the model element ``name`` of type ``kind``; ``ValueError`` when the model lacks it."""
        i = mujoco.mj_name2id(self.model, kind, name)
        if i < 0:
            what = kind.name.removeprefix("mjOBJ_").lower()
            raise ValueError(f"{self.MODEL_FILE} has no {what} named {name!r}, which {type(self).__name__} needs.")
        return i

    # ------------------------------------------------------------------ shared mechanics
    def _checked(self, action) -> np.ndarray:
        checker = self._checker
        if checker is None or checker.space is not self.action_space:  # made at the first step
            checker = self._checker = ActionChecker(self.action_space, type(self).__name__)
        return checker(action)

    def _advance(self) -> None:
        """``frame_skip`` physics steps."""
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)

    def _simulate(self) -> None:
        """Advance the physics by one agent step; fail loudly if MuJoCo became unstable.

        After ``mj_step`` the positions, frames and velocities (``xpos``, ``xmat``, ``site_xpos``,
        ``cvel``, ...) are those of the state before the last integration; they are recomputed
        here for the new state (kinematics, centre-of-mass quantities and velocities: what the
        observation, reward and termination read). Contacts, constraint forces and accelerations
        stay those of the last physics step; ``mj_forward`` gives them for the new state.
        """
        m, d = self.model, self.data
        self._advance()
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        # a qpos sum that is not finite: NaN or inf in qpos
        if not math.isfinite(np.add.reduce(d.qpos)) or self._warnings[_BAD_QACC]:
            raise RuntimeError(f"{type(self).__name__}: the simulation became unstable (NaN or bad acceleration). Reset the env.")

    def render(self):
        """The current state as an RGB image (``height x width x 3``, uint8) with ``render_mode="rgb_array"``
        (``None`` otherwise), from ``camera`` (MuJoCo's free camera when it is ``None``). Offscreen:
        where MuJoCo cannot render (a machine without a display and without EGL or OSMesa) it raises
        :class:`~course_lib.rendering.RenderingUnavailableError`, one line that says what to install."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            height, width = self._render_size
            self._renderer = make_renderer(self.model, height=height, width=width)
        mujoco.mj_camlight(self.model, self.data)  # cameras and lights of the current state
        cam = self._camera if self._camera is not None else -1
        self._renderer.update_scene(self.data, camera=cam)
        return self._renderer.render()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
