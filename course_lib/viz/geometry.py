"""The visible geoms of a MuJoCo model in the form both 3-D viewers consume, free of any viewer
dependency.

:func:`visual_geoms` lists the geoms a viewer should draw as :class:`GeomSpec` (type, size, local
pose, colour, and triangles for meshes and height fields); :func:`triangle_mesh` gives the
triangles of a shape a viewer has no primitive for; :func:`body_names` names every body uniquely
and path-safely, as the viewers' scene graphs do.

Conventions: positions in metres, in the frame of the geom's body; quaternions in MuJoCo order
``(w, x, y, z)``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["body_names", "GeomSpec", "visual_geoms", "triangle_mesh"]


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
