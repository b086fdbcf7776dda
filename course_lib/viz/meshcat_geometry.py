"""MuJoCo's geoms, poses and floor in meshcat's terms, for
:class:`~course_lib.viz.meshcat_viz.MeshcatScene`: colours, 4x4 transforms, the cylinder axis,
the checker floor's colours and squares, meshes with normals, and the recorded steps that become
animation frames."""

from __future__ import annotations

import mujoco
import numpy as np


def _hex_colour(rgba: np.ndarray) -> int:
    r, g, b = (int(round(float(np.clip(c, 0.0, 1.0)) * 255)) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def _pose_matrix(pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """4x4 homogeneous transform from a position and a MuJoCo ``(w, x, y, z)`` quaternion."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    out = np.eye(4)
    out[:3, :3] = mat.reshape(3, 3)
    out[:3, 3] = pos
    return out


# three.js cylinders run along y, MuJoCo's along z: rotate +90 degrees about x.
_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])


#: Side of a floor square in the 3-D view, m (0.2 m for a robot smaller than half a metre).
FLOOR_TILE = 0.5


def _checker_colours(model: mujoco.MjModel) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The two colours of the model's first 2-D (checker) texture, as MuJoCo's renders show the
    floor; a neutral pair when the model has none."""
    for t in range(model.ntex):
        if int(model.tex_type[t]) != int(mujoco.mjtTexture.mjTEXTURE_2D) or model.tex_nchannel[t] < 3:
            continue
        n, w, h = int(model.tex_nchannel[t]), int(model.tex_width[t]), int(model.tex_height[t])
        adr = int(model.tex_adr[t])
        pixels = model.tex_data[adr : adr + w * h * n].reshape(h * w, n)[:, :3]
        colours, counts = np.unique(pixels, axis=0, return_counts=True)
        if len(colours) >= 2:
            first, second = colours[np.argsort(counts)[::-1][:2]] / 255.0
            return tuple(first.tolist()), tuple(second.tolist())
    return (0.55, 0.6, 0.65), (0.4, 0.45, 0.5)


def _mesh_geometry(g, vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray):
    """A ``TriangularMeshGeometry`` that also sends vertex normals (meshcat's omits them)."""

    class _MeshWithNormals(g.TriangularMeshGeometry):
        def lower(self, object_data):
            data = super().lower(object_data)
            data["data"]["attributes"]["normal"] = g.pack_numpy_array(np.asarray(normals, dtype=np.float32).T)
            return data

    return _MeshWithNormals(vertices, faces)


def _frame_steps(times: np.ndarray, fps: float) -> list[tuple[int, int]]:
    """``(frame, step)`` pairs: for each animation frame, the first recorded step that falls in it."""
    if len(times) == 0:
        return []
    frames = np.round((np.asarray(times) - times[0]) * fps).astype(int)
    _, first = np.unique(frames, return_index=True)
    return [(int(frames[i]), int(i)) for i in first]
