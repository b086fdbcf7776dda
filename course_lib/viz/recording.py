"""Viewer-independent episode data for the 3-D viewers.

Two things live here, both free of any viewer dependency so that they can be used (and tested)
without meshcat or rerun installed:

* :class:`Trajectory` — one recorded episode of *any* MuJoCo model: the time of every step, the
  ``qpos`` of every step (plus mocap poses where the model has mocap bodies), optional named time
  series (observations, actions, reward terms, ...) and optional named 3-D paths (e.g. the path of a
  ball).  :class:`TrajectoryRecorder` fills one step by step from an ``MjData``; :func:`rollout`
  simulates and records in one call; :func:`body_poses` turns the ``qpos`` rows back into world poses
  of every body with ``mj_kinematics`` on a scratch ``MjData``.  Trajectories round-trip through
  ``.npz`` files.
* :class:`GeomSpec` / :func:`visual_geoms` — the visible geoms of a model (type, size, local pose,
  colour, triangles for meshes and height fields) in the form both viewers consume, with
  :func:`triangle_mesh` for shapes a viewer has no primitive for.

Conventions: positions in metres, world frame; quaternions in MuJoCo order ``(w, x, y, z)``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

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


# ----------------------------------------------------------------------------------------------
# Model geometry
# ----------------------------------------------------------------------------------------------

_GEOM_TYPES = {
    int(mujoco.mjtGeom.mjGEOM_PLANE): "plane",
    int(mujoco.mjtGeom.mjGEOM_HFIELD): "hfield",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
    int(mujoco.mjtGeom.mjGEOM_MESH): "mesh",
}
_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0])


def _safe_name(name: str) -> str:
    """A name usable as one segment of a scene-graph / entity path."""
    return re.sub(r"[^A-Za-z0-9_.\-]+", "_", name).strip("_") or "_"


def _unique_names(model: mujoco.MjModel, obj: mujoco.mjtObj, count: int, prefix: str) -> list[str]:
    names, seen = [], set()
    for i in range(count):
        base = _safe_name(mujoco.mj_id2name(model, obj, i) or f"{prefix}{i}")
        name, k = base, 1
        while name in seen:
            name, k = f"{base}_{k}", k + 1
        seen.add(name)
        names.append(name)
    return names


def body_names(model: mujoco.MjModel) -> list[str]:
    """Unique, path-safe names of all bodies (``body<i>`` for unnamed ones; body 0 is ``world``)."""
    return _unique_names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody, "body")


@dataclass
class GeomSpec:
    """What a viewer needs to draw one geom, in the frame of its body.

    ``kind`` is one of ``plane, hfield, sphere, capsule, ellipsoid, cylinder, box, mesh``.  ``size``
    is MuJoCo's ``geom_size`` (half-sizes / radius, half-length); for planes with an infinite extent
    it is replaced by a finite one.  ``pos``/``quat`` place the geom in its body frame.  Meshes and
    height fields carry their triangles (``vertices``, ``faces``, per-vertex ``normals``) in the
    geom frame.
    """

    geom_id: int
    name: str
    body_id: int
    body: str
    kind: str
    size: np.ndarray
    pos: np.ndarray
    quat: np.ndarray
    rgba: np.ndarray
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    normals: np.ndarray | None = None


def _geom_rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    """The colour MuJoCo's renderer uses: the material's unless the geom sets its own rgba."""
    rgba = np.array(model.geom_rgba[g], dtype=float)
    mat = int(model.geom_matid[g])
    if mat >= 0 and np.allclose(rgba, _DEFAULT_RGBA):
        rgba = np.array(model.mat_rgba[mat], dtype=float)
    return rgba


def _mesh_triangles(model: mujoco.MjModel, mesh_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A MuJoCo mesh as unwelded triangles with flat normals, in the geom frame.

    (``model.mesh_normal`` is not used: for meshes given without normals it need not match the
    faces, so normals are computed from the winding, which MuJoCo requires to point outward.)
    """
    vadr, vnum = model.mesh_vertadr[mesh_id], model.mesh_vertnum[mesh_id]
    fadr, fnum = model.mesh_faceadr[mesh_id], model.mesh_facenum[mesh_id]
    verts = np.asarray(model.mesh_vert[vadr : vadr + vnum], dtype=float)
    faces = np.asarray(model.mesh_face[fadr : fadr + fnum], dtype=np.int64)
    corners = verts[faces].reshape(-1, 3)
    return corners, np.arange(len(corners)).reshape(-1, 3), _face_normals(corners)


def _face_normals(corners: np.ndarray) -> np.ndarray:
    """Flat per-corner normals for unwelded triangles ``(3F, 3)``."""
    tri = corners.reshape(-1, 3, 3)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    return np.repeat(n, 3, axis=0)


def _hfield_triangles(model: mujoco.MjModel, hfield_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A height field's top surface as a triangle grid (geom frame)."""
    nrow, ncol = int(model.hfield_nrow[hfield_id]), int(model.hfield_ncol[hfield_id])
    rx, ry, top, _base = (float(s) for s in model.hfield_size[hfield_id])
    adr = model.hfield_adr[hfield_id]
    heights = np.asarray(model.hfield_data[adr : adr + nrow * ncol], dtype=float).reshape(nrow, ncol) * top
    x, y = np.meshgrid(np.linspace(-rx, rx, ncol), np.linspace(-ry, ry, nrow))
    grid = np.stack([x, y, heights], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(nrow - 1), np.arange(ncol - 1), indexing="ij")
    a, b = (i * ncol + j).ravel(), (i * ncol + j + 1).ravel()
    c, d = ((i + 1) * ncol + j).ravel(), ((i + 1) * ncol + j + 1).ravel()
    faces = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    corners = grid[faces].reshape(-1, 3)
    return corners, np.arange(len(corners)).reshape(-1, 3), _face_normals(corners)


def visual_geoms(model: mujoco.MjModel, max_group: int = 2, skip_transparent: bool = True) -> list[GeomSpec]:
    """The geoms a viewer should draw.

    Geoms with ``group > max_group`` (MuJoCo hides groups 3-5 by default; they usually hold
    collision shapes) and, with ``skip_transparent``, geoms whose alpha is 0 are left out, as are
    geom types without a visual (SDF).  Infinite planes get a finite extent from the model's size.
    """
    bodies = body_names(model)
    geoms = _unique_names(model, mujoco.mjtObj.mjOBJ_GEOM, model.ngeom, "geom")
    plane_half = max(2.0 * float(model.stat.extent), 1.0)
    specs = []
    for g in range(model.ngeom):
        kind = _GEOM_TYPES.get(int(model.geom_type[g]))
        rgba = _geom_rgba(model, g)
        if kind is None or int(model.geom_group[g]) > max_group or (skip_transparent and rgba[3] <= 0):
            continue
        spec = GeomSpec(
            geom_id=g,
            name=geoms[g],
            body_id=int(model.geom_bodyid[g]),
            body=bodies[int(model.geom_bodyid[g])],
            kind=kind,
            size=np.array(model.geom_size[g], dtype=float),
            pos=np.array(model.geom_pos[g], dtype=float),
            quat=np.array(model.geom_quat[g], dtype=float),
            rgba=rgba,
        )
        if kind == "plane":
            spec.size[:2] = np.where(spec.size[:2] > 0, spec.size[:2], plane_half)
        elif kind == "mesh":
            spec.vertices, spec.faces, spec.normals = _mesh_triangles(model, int(model.geom_dataid[g]))
        elif kind == "hfield":
            spec.vertices, spec.faces, spec.normals = _hfield_triangles(model, int(model.geom_dataid[g]))
        specs.append(spec)
    return specs


def _capsule_mesh(radius: float, half_length: float, segments: int = 24, rings: int = 8):
    """Capsule along z: a UV sphere split at the equator, halves moved apart by the cylinder length."""
    theta = np.linspace(0.0, 2 * np.pi, segments + 1)
    phis = np.concatenate([np.linspace(0.0, np.pi / 2, rings + 1), np.linspace(np.pi / 2, np.pi, rings + 1)])
    shift = np.concatenate([np.full(rings + 1, half_length), np.full(rings + 1, -half_length)])
    ring_normals = [
        np.stack([np.sin(p) * np.cos(theta), np.sin(p) * np.sin(theta), np.full_like(theta, np.cos(p))], 1) for p in phis
    ]
    normals = np.concatenate(ring_normals)
    vertices = radius * normals + np.repeat(shift, segments + 1)[:, None] * np.array([0.0, 0.0, 1.0])
    faces = []
    width = segments + 1
    for r in range(len(phis) - 1):
        for s in range(segments):
            a, b = r * width + s, r * width + s + 1
            c, d = a + width, b + width
            faces += [(a, c, b), (b, c, d)]
    return vertices, np.array(faces, dtype=np.int64), normals


def _box_mesh(half: np.ndarray):
    """Box with flat shading (unwelded faces)."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float) * half
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    verts = corners[tris].reshape(-1, 3)
    return verts, np.arange(len(verts)).reshape(-1, 3), _face_normals(verts)


def _cylinder_mesh(radius: float, half_length: float, segments: int = 32):
    theta = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([radius * np.cos(theta), radius * np.sin(theta)], 1)
    side = [np.column_stack([ring, np.full(segments, z)]) for z in (-half_length, half_length)]
    radial = np.column_stack([np.cos(theta), np.sin(theta), np.zeros(segments)])
    verts = [side[0], side[1], side[0], side[1], np.array([[0, 0, -half_length], [0, 0, half_length]])]
    normals = [
        radial,
        radial,
        np.tile([0, 0, -1.0], (segments, 1)),
        np.tile([0, 0, 1.0], (segments, 1)),
        [[0, 0, -1.0], [0, 0, 1.0]],
    ]
    n = segments
    faces = []
    for s in range(n):
        t = (s + 1) % n
        faces += [(s, t, n + t), (s, n + t, n + s)]  # side
        faces += [(4 * n, 2 * n + t, 2 * n + s), (4 * n + 1, 3 * n + s, 3 * n + t)]  # caps
    return np.concatenate(verts), np.array(faces, dtype=np.int64), np.concatenate(normals).astype(float)


def _sphere_mesh(radii: np.ndarray, segments: int = 24, rings: int = 16):
    verts, faces, normals = _capsule_mesh(1.0, 0.0, segments, rings // 2)
    verts = verts * radii
    normals = normals / radii
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return verts, faces, normals


def triangle_mesh(spec: GeomSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices ``(V, 3)``, faces ``(F, 3)`` and vertex normals ``(V, 3)`` of a geom, in its frame.

    Used for shapes a viewer has no primitive for (capsules in meshcat, planes, height fields) and
    as a fallback for every other type.
    """
    s = spec.size
    if spec.vertices is not None:
        return spec.vertices, spec.faces, spec.normals
    if spec.kind == "capsule":
        return _capsule_mesh(float(s[0]), float(s[1]))
    if spec.kind == "cylinder":
        return _cylinder_mesh(float(s[0]), float(s[1]))
    if spec.kind == "sphere":
        return _sphere_mesh(np.full(3, float(s[0])))
    if spec.kind == "ellipsoid":
        return _sphere_mesh(np.asarray(s, dtype=float))
    if spec.kind == "box":
        return _box_mesh(np.asarray(s, dtype=float))
    if spec.kind == "plane":
        x, y = float(s[0]), float(s[1])
        verts = np.array([[-x, -y, 0.0], [x, -y, 0.0], [x, y, 0.0], [-x, y, 0.0]])
        return verts, np.array([[0, 1, 2], [0, 2, 3]]), np.tile([0.0, 0.0, 1.0], (4, 1))
    raise ValueError(f"no triangle mesh for geom kind {spec.kind!r}")
