"""Viewer-independent episode data for the 3-D viewers.

Two things, both free of any viewer dependency so that they can be used (and tested) without
meshcat or rerun installed:

* :class:`Trajectory` (here) — one recorded episode of *any* MuJoCo model: the time of every step, the
  ``qpos`` of every step (plus mocap poses where the model has mocap bodies), optional named time
  series (observations, actions, reward terms, ...) and optional named 3-D paths (e.g. the path of a
  ball).  :class:`TrajectoryRecorder` fills one step by step from an ``MjData``; :func:`rollout`
  simulates and records in one call; :func:`body_poses` turns the ``qpos`` rows back into world poses
  of every body with ``mj_kinematics`` on a scratch ``MjData``.  Trajectories round-trip through
  ``.npz`` files.
* :class:`GeomSpec` / :func:`visual_geoms` (in :mod:`course_lib.viz.geometry`, importable from
  here) — the visible geoms of a model (type, size, local pose, colour, triangles for meshes and
  height fields) in the form both viewers consume, with :func:`triangle_mesh` for shapes a viewer
  has no primitive for.

Conventions: positions in metres, world frame; quaternions in MuJoCo order ``(w, x, y, z)``.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from .geometry import GeomSpec, body_names, triangle_mesh, visual_geoms

__all__ = [
    "Trajectory",
    "TrajectoryRecorder",
    "rollout",
    "body_poses",
    "body_names",
    "GeomSpec",
    "visual_geoms",
    "triangle_mesh",
]


# ----------------------------------------------------------------------------------------------
# Trajectories
# ----------------------------------------------------------------------------------------------


def _as_series(name: str, values, length: int) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 0 or arr.shape[0] != length:
        raise ValueError(f"time series {name!r} has shape {arr.shape}; expected {length} rows (one per time step)")
    return arr


def _as_path(name: str, points) -> np.ndarray:
    try:
        return np.asarray(points, dtype=float).reshape(-1, 3)
    except ValueError as exc:
        raise ValueError(f"path {name!r} must be an (N, 3) array of points, got shape {np.shape(points)}") from exc


@dataclass
class Trajectory:
    """One recorded episode of a MuJoCo model.

    Attributes
    ----------
    times:
        ``(T,)`` simulation time of every recorded step, in seconds.
    qpos:
        ``(T, nq)`` generalised positions, one row per step.
    series:
        Named time series aligned with ``times``: ``(T,)`` or ``(T, k)`` arrays.  Names may contain
        ``/`` to group them, e.g. ``"obs/ball_x"``, ``"action/tau1"``, ``"reward/ball_reward"``.
    paths:
        Named 3-D paths, ``(N, 3)`` arrays of world points (``N`` need not equal ``T``; when it does,
        viewers may animate the current point).
    mocap_pos, mocap_quat:
        ``(T, nmocap, 3)`` / ``(T, nmocap, 4)`` mocap body poses; ``None`` when the model has none.
    """

    times: np.ndarray
    qpos: np.ndarray
    series: dict[str, np.ndarray] = field(default_factory=dict)
    paths: dict[str, np.ndarray] = field(default_factory=dict)
    mocap_pos: np.ndarray | None = None
    mocap_quat: np.ndarray | None = None

    def __post_init__(self):
        self.times = np.asarray(self.times, dtype=float).reshape(-1)
        self.qpos = np.atleast_2d(np.asarray(self.qpos, dtype=float))
        if self.qpos.shape[0] != self.times.shape[0]:
            raise ValueError(f"qpos has {self.qpos.shape[0]} rows but there are {self.times.shape[0]} times")
        self.series = {name: _as_series(name, v, len(self)) for name, v in self.series.items()}
        self.paths = {name: _as_path(name, p) for name, p in self.paths.items()}
        for attr, width in (("mocap_pos", 3), ("mocap_quat", 4)):
            value = getattr(self, attr)
            if value is not None:
                value = np.asarray(value, dtype=float).reshape(len(self), -1, width)
                setattr(self, attr, value)

    def __len__(self) -> int:
        return int(self.times.shape[0])

    @property
    def duration(self) -> float:
        """Time from the first to the last recorded step, in seconds."""
        return float(self.times[-1] - self.times[0]) if len(self) else 0.0

    @property
    def fps(self) -> float:
        """Recording rate (steps per second) estimated from the median time step; 30 if unknown."""
        if len(self) < 2:
            return 30.0
        dt = float(np.median(np.diff(self.times)))
        return 1.0 / dt if dt > 0 else 30.0

    def body_poses(self, model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
        """World positions ``(T, nbody, 3)`` and quaternions ``(T, nbody, 4)`` of every body."""
        return body_poses(model, self.qpos, self.mocap_pos, self.mocap_quat)

    def add_body_path(self, model: mujoco.MjModel, body: str | int, name: str | None = None) -> np.ndarray:
        """Add the world path of ``body`` (name or id) as a named path and return it."""
        body_id = body if isinstance(body, int) else mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        if body_id < 0 or body_id >= model.nbody:
            raise KeyError(f"model has no body {body!r}")
        positions, _ = self.body_poses(model)
        path = positions[:, body_id].copy()
        self.paths[name or body_names(model)[body_id]] = path
        return path

    # -- persistence ---------------------------------------------------------------------------

    def save(self, path: str | Path) -> Path:
        """Write the trajectory to a compressed ``.npz`` file (names kept in a JSON index)."""
        path = Path(path)
        arrays = {"times": self.times, "qpos": self.qpos}
        index = {"series": list(self.series), "paths": list(self.paths)}
        arrays.update({f"series_{i}": v for i, v in enumerate(self.series.values())})
        arrays.update({f"path_{i}": v for i, v in enumerate(self.paths.values())})
        if self.mocap_pos is not None:
            arrays["mocap_pos"] = self.mocap_pos
        if self.mocap_quat is not None:
            arrays["mocap_quat"] = self.mocap_quat
        arrays["index"] = np.array(json.dumps(index))
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("wb") as f:  # a file object keeps numpy from appending ".npz" to the name
            np.savez_compressed(f, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a trajectory written by :meth:`save`."""
        with np.load(Path(path), allow_pickle=False) as npz:
            index = json.loads(str(npz["index"]))
            return cls(
                times=npz["times"],
                qpos=npz["qpos"],
                series={name: npz[f"series_{i}"] for i, name in enumerate(index["series"])},
                paths={name: npz[f"path_{i}"] for i, name in enumerate(index["paths"])},
                mocap_pos=npz["mocap_pos"] if "mocap_pos" in npz.files else None,
                mocap_quat=npz["mocap_quat"] if "mocap_quat" in npz.files else None,
            )


class TrajectoryRecorder:
    """Build a :class:`Trajectory` one step at a time.

    >>> rec = TrajectoryRecorder(model, track_bodies=["ball"])
    >>> for _ in range(500):
    ...     mujoco.mj_step(model, data)
    ...     rec.record(data, values={"obs/ball_x": data.qpos[0], "action/tau1": data.ctrl[0]})
    >>> traj = rec.trajectory()

    ``values`` may differ from step to step: a name missing at a step is recorded as NaN there.
    ``track_bodies`` adds the world path of those bodies, computed from the recorded ``qpos`` (not
    from ``data.xpos``, which after ``mj_step`` still holds the poses of the previous step);
    ``points`` appends to any other named path.
    """

    def __init__(self, model: mujoco.MjModel, track_bodies: Iterable[str | int] = ()):
        self.model = model
        names = body_names(model)
        self._tracked: dict[str, int] = {}
        for body in track_bodies:
            body_id = body if isinstance(body, int) else mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
            if body_id < 0:
                raise KeyError(f"model has no body {body!r}")
            self._tracked[names[body_id]] = body_id
        self._times: list[float] = []
        self._qpos: list[np.ndarray] = []
        self._mocap: list[tuple[np.ndarray, np.ndarray]] = []
        self._values: dict[str, list] = {}
        self._paths: dict[str, list] = {}

    def __len__(self) -> int:
        return len(self._times)

    def record(
        self,
        data: mujoco.MjData,
        values: Mapping[str, float | np.ndarray] | None = None,
        points: Mapping[str, np.ndarray] | None = None,
    ) -> None:
        """Append the current state of ``data`` (time, qpos, mocap) and the given values/points."""
        step = len(self._times)
        self._times.append(float(data.time))
        self._qpos.append(np.array(data.qpos, dtype=float))
        if self.model.nmocap:
            self._mocap.append((np.array(data.mocap_pos, dtype=float), np.array(data.mocap_quat, dtype=float)))
        for name, value in (values or {}).items():
            column = self._values.setdefault(name, [None] * step)
            column.append(np.asarray(value, dtype=float))
        for column in self._values.values():
            if len(column) < step + 1:
                column.append(None)
        for name, point in (points or {}).items():
            self._paths.setdefault(name, []).append(np.asarray(point, dtype=float).reshape(3))

    def trajectory(self) -> Trajectory:
        """The steps recorded so far as a :class:`Trajectory`."""
        mocap_pos = np.array([p for p, _ in self._mocap]) if self._mocap else None
        mocap_quat = np.array([q for _, q in self._mocap]) if self._mocap else None
        trajectory = Trajectory(
            times=np.array(self._times),
            qpos=np.array(self._qpos).reshape(len(self._times), self.model.nq),
            series={name: _fill_missing(column) for name, column in self._values.items()},
            paths={name: np.array(points).reshape(-1, 3) for name, points in self._paths.items()},
            mocap_pos=mocap_pos,
            mocap_quat=mocap_quat,
        )
        if self._tracked and len(trajectory):
            positions, _ = trajectory.body_poses(self.model)
            trajectory.paths.update({name: positions[:, body_id].copy() for name, body_id in self._tracked.items()})
        return trajectory


def _fill_missing(column: list) -> np.ndarray:
    """Stack per-step values, writing NaN (of the right width) where a step had none."""
    present = [v for v in column if v is not None]
    shape = present[0].shape if present else ()
    blank = np.full(shape, np.nan)
    return np.array([blank if v is None else v for v in column], dtype=float)


def rollout(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    n_steps: int,
    controller: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None,
    track_bodies: Iterable[str | int] = (),
    values: Callable[[mujoco.MjModel, mujoco.MjData], Mapping[str, float | np.ndarray]] | None = None,
) -> Trajectory:
    """Simulate ``n_steps`` physics steps from the current state and record them.

    The initial state is recorded too (after ``mj_forward``), so the result has ``n_steps + 1`` rows.
    ``controller(model, data)`` may set ``data.ctrl`` before each step; ``values(model, data)`` may
    return named values to record with every step.
    """
    recorder = TrajectoryRecorder(model, track_bodies)
    mujoco.mj_forward(model, data)
    recorder.record(data, values(model, data) if values else None)
    for _ in range(n_steps):
        if controller is not None:
            controller(model, data)
        mujoco.mj_step(model, data)
        recorder.record(data, values(model, data) if values else None)
    return recorder.trajectory()


def body_poses(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    mocap_pos: np.ndarray | None = None,
    mocap_quat: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """World poses of every body for every row of ``qpos``.

    Runs ``mj_kinematics`` on a scratch ``MjData`` (the caller's data is left untouched) and returns
    positions ``(T, nbody, 3)`` and quaternions ``(T, nbody, 4)`` in ``(w, x, y, z)`` order.
    """
    qpos = np.atleast_2d(np.asarray(qpos, dtype=float))
    if qpos.shape[1] != model.nq:
        raise ValueError(f"qpos rows have {qpos.shape[1]} entries; the model has nq={model.nq}")
    scratch = mujoco.MjData(model)
    positions = np.empty((len(qpos), model.nbody, 3))
    quaternions = np.empty((len(qpos), model.nbody, 4))
    for t, row in enumerate(qpos):
        scratch.qpos[:] = row
        if mocap_pos is not None and model.nmocap:
            scratch.mocap_pos[:] = mocap_pos[t]
        if mocap_quat is not None and model.nmocap:
            scratch.mocap_quat[:] = mocap_quat[t]
        mujoco.mj_kinematics(model, scratch)
        positions[t] = scratch.xpos
        quaternions[t] = scratch.xquat
    return positions, quaternions
