"""Browser 3-D view of any MuJoCo model with meshcat.

:class:`MeshcatScene` mirrors every visible geom of a model into a meshcat scene graph, one node per
body (``/meshcat/<prefix>/<body>``) with that body's geoms below it
(``/meshcat/<prefix>/<body>/<geom>``), so posing a body moves all of its geoms.  It can

* pose the model from a ``qpos`` (:meth:`MeshcatScene.set_state`),
* turn a recorded :class:`~course_lib.viz.recording.Trajectory` into a meshcat animation that the
  viewer can play and scrub (:meth:`MeshcatScene.replay`),
* write a self-contained static HTML file of the scene, animation included
  (:meth:`MeshcatScene.to_html`: no server and no internet needed to open it),
* embed the live viewer in JupyterLab (:meth:`MeshcatScene.show`).

The meshcat server (a zmq/tornado subprocess) is started lazily, only when a live viewer is asked
for; until then, and in addition afterwards, the scene keeps its own copy of every command it sends,
which is what :meth:`MeshcatScene.objects` reports and what the static HTML is built from when no
server runs.  No call waits for a browser, and every request to the server has a timeout.

If meshcat is not installed or its server cannot start, :class:`ViewerUnavailable` is raised with
a message saying what to do; :func:`try_show` prints that message instead of raising.
"""

from __future__ import annotations

import base64
import contextlib
import threading
import types
import warnings
from pathlib import Path

import mujoco
import numpy as np

from .recording import GeomSpec, Trajectory, body_names, body_poses, triangle_mesh, visual_geoms

__all__ = ["MeshcatScene", "ViewerUnavailable", "try_show"]

_INSTALL_HINT = "Install it with `pip install meshcat` (or `pip install course-lib[viz]`)."


class ViewerUnavailable(RuntimeError):
    """A 3-D viewer (its package or its server) is not available; the message says why and what to do."""


# ----------------------------------------------------------------------------------------------
# meshcat access
# ----------------------------------------------------------------------------------------------


def _meshcat():
    """Import meshcat (quietly: its server module imports a deprecated pyzmq module) or explain why not."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.animation
            import meshcat.commands
            import meshcat.geometry
            import meshcat.path
    except ImportError as exc:
        raise ViewerUnavailable(f"The meshcat 3-D viewer is not available ({exc}). {_INSTALL_HINT}") from exc
    return meshcat


def _plain(value):
    """Replace numpy scalars/arrays by Python objects: meshcat's msgpack encoder rejects numpy types."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


class _Lowered:
    """An already-lowered meshcat command, for ``ViewerWindow.send``."""

    def __init__(self, data: dict):
        self.data = data

    def lower(self) -> dict:
        return self.data


def _call_with_timeout(fn, timeout: float, what: str):
    """Run ``fn()`` in a helper thread; raise :class:`ViewerUnavailable` if it takes longer than ``timeout``."""
    result: dict = {}

    def target():
        try:
            result["value"] = fn()
        except BaseException as exc:  # re-raised in the caller's thread
            result["error"] = exc

    thread = threading.Thread(target=target, daemon=True, name="meshcat-start")
    thread.start()
    thread.join(timeout)
    if thread.is_alive():
        raise ViewerUnavailable(f"{what} did not finish within {timeout:g} s.")
    if "error" in result:
        raise ViewerUnavailable(f"{what} failed: {result['error']}") from result["error"]
    return result["value"]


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


# ----------------------------------------------------------------------------------------------
# The scene
# ----------------------------------------------------------------------------------------------


class MeshcatScene:
    """A meshcat scene graph mirroring the visible geoms of a MuJoCo model.

    Parameters
    ----------
    model:
        Any ``mujoco.MjModel``.
    prefix:
        Name of the scene-graph folder holding the model (``/meshcat/<prefix>``).
    max_group, skip_transparent:
        Which geoms to draw (see :func:`~course_lib.viz.recording.visual_geoms`): by default groups
        0-2 and only geoms with a non-zero alpha.
    zmq_url:
        Connect to an already running ``meshcat-server`` instead of starting one.
    timeout:
        Seconds to wait for the server to start or to answer a request.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        prefix: str = "mujoco",
        max_group: int = 2,
        skip_transparent: bool = True,
        zmq_url: str | None = None,
        timeout: float = 10.0,
    ):
        self._mc = _meshcat()
        self.model = model
        self.prefix = prefix.strip("/") or "mujoco"
        self.zmq_url = zmq_url
        self.timeout = float(timeout)
        self.geoms: list[GeomSpec] = visual_geoms(model, max_group=max_group, skip_transparent=skip_transparent)
        self.bodies = body_names(model)
        self._posed_bodies = sorted({g.body_id for g in self.geoms if g.body_id != 0})
        self._objects: dict[str, dict] = {}
        self._transforms: dict[str, dict] = {}
        self._animation: dict | None = None
        self._vis = None
        for spec in self.geoms:
            self._add_geom(spec)
        self.set_state(model.qpos0)

    # -- scene-graph paths -------------------------------------------------------------------

    def body_path(self, body: int | str) -> str:
        """Scene-graph path of a body (by id or name), relative to ``/meshcat``."""
        name = self.bodies[body] if isinstance(body, int) else body
        return f"{self.prefix}/{name}"

    def geom_path(self, spec: GeomSpec) -> str:
        """Scene-graph path of one geom, relative to ``/meshcat``."""
        return f"{self.body_path(spec.body_id)}/{spec.name}"

    @property
    def objects(self) -> dict[str, str]:
        """Every object in the scene: full path -> three.js geometry type (one entry per drawn geom)."""
        return {path: cmd["object"]["geometries"][0]["type"] for path, cmd in self._objects.items()}

    @property
    def animation(self) -> dict | None:
        """The lowered ``set_animation`` command of the last :meth:`replay`, or ``None``."""
        return self._animation

    # -- building ----------------------------------------------------------------------------

    def _geometry(self, spec: GeomSpec):
        """The meshcat geometry for a geom and the extra transform it needs inside the geom frame."""
        g = self._mc.geometry
        s = spec.size
        if spec.kind == "box":
            return g.Box((2 * s).tolist()), np.eye(4)
        if spec.kind == "sphere":
            return g.Sphere(float(s[0])), np.eye(4)
        if spec.kind == "ellipsoid":
            return g.Ellipsoid(s.tolist()), np.eye(4)
        if spec.kind == "cylinder":
            return g.Cylinder(float(2 * s[1]), float(s[0])), _Y_TO_Z
        vertices, faces, normals = triangle_mesh(spec)  # capsule, plane, mesh, hfield
        return _mesh_geometry(g, vertices, faces, normals), np.eye(4)

    def _add_geom(self, spec: GeomSpec) -> None:
        geometry, intrinsic = self._geometry(spec)
        alpha = float(spec.rgba[3])
        material = self._mc.geometry.MeshPhongMaterial(color=_hex_colour(spec.rgba), opacity=alpha, transparent=alpha < 1.0)
        path = self.geom_path(spec)
        self._send(self._mc.commands.SetObject(geometry, material, self._path(path)))
        self._set_transform(path, _pose_matrix(spec.pos, spec.quat) @ intrinsic)

    def _path(self, relative: str):
        return self._mc.path.Path(("meshcat",)).append(relative)

    def _set_transform(self, relative: str, matrix: np.ndarray) -> None:
        self._send(self._mc.commands.SetTransform(np.asarray(matrix, dtype=float), self._path(relative)))

    # -- talking to the (optional) server ----------------------------------------------------

    def _send(self, command) -> None:
        """Record a command in the local copy of the scene and forward it to the server if one runs."""
        data = _plain(command.lower())
        kind, path = data["type"], data.get("path", "")
        if kind == "set_object":
            self._objects[path] = data
        elif kind == "set_transform":
            self._transforms[path] = data
        elif kind == "set_animation":
            self._animation = data
        if self._vis is not None:
            self._forward(data)

    def _forward(self, data: dict) -> None:
        import zmq

        try:
            self._vis.window.send(_Lowered(data))
        except zmq.ZMQError as exc:  # zmq.Again on timeout
            self.close()
            raise ViewerUnavailable(
                f"The meshcat server did not answer within {self.timeout:g} s ({exc}); the live viewer was closed. "
                "The scene is kept: use to_html(path) for a static file, or access .viewer to start a new server."
            ) from exc

    def _start(self):
        """Start (or connect to) a meshcat server and push the current scene to it."""
        mc = self._mc

        def start():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                return mc.Visualizer(zmq_url=self.zmq_url)

        what = f"Connecting to the meshcat server at {self.zmq_url}" if self.zmq_url else "Starting the meshcat server"
        try:
            vis = _call_with_timeout(start, self.timeout, what)
        except ViewerUnavailable as exc:
            raise ViewerUnavailable(f"{exc} Use to_html(path) to get a static HTML file instead.") from exc
        import zmq

        socket = vis.window.zmq_socket
        for option in (zmq.RCVTIMEO, zmq.SNDTIMEO):
            socket.setsockopt(option, int(self.timeout * 1000))
        socket.setsockopt(zmq.LINGER, 0)
        self._vis = vis
        for data in [*self._objects.values(), *self._transforms.values(), *([self._animation] if self._animation else [])]:
            self._forward(data)
        return vis

    @property
    def viewer(self):
        """The ``meshcat.Visualizer`` (server started on first access)."""
        if self._vis is None:
            self._start()
        return self._vis

    @property
    def url(self) -> str:
        """Web address of the live viewer (starts the server if needed)."""
        return self.viewer.url()

    def close(self) -> None:
        """Stop the server this scene started (the scene itself is kept; a later call restarts one)."""
        vis, self._vis = self._vis, None
        if vis is None:
            return
        window = vis.window
        with contextlib.suppress(Exception):
            window.zmq_socket.close(linger=0)
        proc = getattr(window, "server_proc", None)
        if proc is not None:
            proc.kill()
            proc.wait(timeout=5)
            for stream in (proc.stdout, proc.stderr):
                if stream is not None:
                    stream.close()

    def __enter__(self) -> MeshcatScene:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- posing and replaying ----------------------------------------------------------------

    def set_state(self, qpos, mocap_pos=None, mocap_quat=None) -> None:
        """Pose every body from one ``qpos`` vector (and mocap poses, if the model has mocap bodies)."""
        mp = None if mocap_pos is None else np.asarray(mocap_pos, dtype=float)[None]
        mq = None if mocap_quat is None else np.asarray(mocap_quat, dtype=float)[None]
        positions, quats = body_poses(self.model, np.asarray(qpos, dtype=float)[None], mp, mq)
        for b in self._posed_bodies:
            self._set_transform(self.body_path(b), _pose_matrix(positions[0, b], quats[0, b]))

    def replay(self, trajectory: Trajectory, fps: float | None = None, play: bool = True, repetitions: int = 1):
        """Turn a trajectory into a meshcat animation (play/scrub it in the viewer's "Animations" menu).

        ``fps`` is the animation frame rate; by default the trajectory's own rate, so that every step
        is a key frame.  A lower ``fps`` keeps one step per frame.  The scene is left at the last pose.
        Returns the ``meshcat.animation.Animation``.
        """
        if not len(trajectory):
            raise ValueError("cannot replay an empty trajectory")
        fps = float(fps or trajectory.fps)
        steps = _frame_steps(trajectory.times, fps)
        positions, quats = trajectory.body_poses(self.model)
        anim = self._mc.animation.Animation(default_framerate=fps)
        root = types.SimpleNamespace(path=self._mc.path.Path(("meshcat",)))
        for frame, step in steps:
            at = anim.at_frame(root, frame)
            for b in self._posed_bodies:
                node = at[self.body_path(b)]
                node.set_property("position", "vector3", positions[step, b].tolist())
                w, x, y, z = quats[step, b].tolist()
                node.set_property("quaternion", "quaternion", [x, y, z, w])
        self._send(self._mc.commands.SetAnimation(anim, play=play, repetitions=repetitions))
        last = steps[-1][1]
        for b in self._posed_bodies:
            self._set_transform(self.body_path(b), _pose_matrix(positions[last, b], quats[last, b]))
        return anim

    # -- output ------------------------------------------------------------------------------

    def static_html(self) -> str:
        """A self-contained HTML page of the scene (with the animation, if any).

        Asks the running server (``Visualizer.static_html()``) when there is one; otherwise builds the
        same page from the scene's own copy of the commands, without starting a server.
        """
        if self._vis is not None:
            import zmq

            try:
                return self._vis.static_html()
            except zmq.ZMQError as exc:
                self.close()
                raise ViewerUnavailable(f"The meshcat server did not return the scene ({exc}).") from exc
        return _offline_html(self._commands())

    def to_html(self, path: str | Path) -> Path:
        """Write :meth:`static_html` to ``path`` (opens in any browser, offline) and return the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.static_html(), encoding="utf-8")
        return path

    def show(self, height: int = 400, static: bool = False):
        """An IPython display object for a notebook cell; never waits for a browser.

        By default the live viewer (``Visualizer.jupyter_cell()``, an iframe onto the local meshcat
        server, which starts if needed).  ``static=True`` embeds :meth:`static_html` instead: no server,
        and it works where the notebook's browser cannot reach the kernel's machine.
        """
        if not static:
            return self.viewer.jupyter_cell(height=height)
        from IPython.display import HTML

        srcdoc = self.static_html().replace("&", "&amp;").replace('"', "&quot;")
        return HTML(
            f'<div style="height: {height}px; width: 100%; overflow: hidden; resize: both">'
            f'<iframe srcdoc="{srcdoc}" style="width: 100%; height: 100%; border: none"></iframe></div>'
        )

    def _commands(self) -> list[dict]:
        return [*self._objects.values(), *self._transforms.values(), *([self._animation] if self._animation else [])]

    def __repr__(self) -> str:
        state = f"live at {self._vis.url()}" if self._vis is not None else "no server"
        return f"<MeshcatScene {len(self._objects)} geoms on {len(self._posed_bodies)} moving bodies, {state}>"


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


def _js_command(command: dict) -> str:
    """JavaScript handing one msgpack-encoded command to the viewer (as meshcat's server writes it)."""
    import umsgpack

    blob = base64.b64encode(umsgpack.packb(command)).decode()
    return (
        f'fetch("data:application/octet-binary;base64,{blob}").then(r => r.arrayBuffer())'
        ".then(b => viewer.handle_command_bytearray(new Uint8Array(b)));\n"
    )


def _offline_html(commands: list[dict]) -> str:
    """The page meshcat's server produces for ``get_scene``, built locally from lowered commands."""
    import meshcat

    script = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")
    calls = "".join(_js_command(c) for c in commands)
    return (
        "<!DOCTYPE html>\n<html>\n<head><meta charset=utf-8><title>MeshCat</title>\n"
        "<style>body {margin: 0;} #meshcat-pane {width: 100vw; height: 100vh; overflow: hidden;}</style></head>\n"
        '<body>\n<div id="meshcat-pane"></div>\n'
        f"<script>\n{script}\n</script>\n"
        f'<script>\nvar viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n{calls}</script>\n'
        "</body>\n</html>\n"
    )


def try_show(scene_or_model, trajectory: Trajectory | None = None, **show_kwargs):
    """Like ``MeshcatScene(model).replay(trajectory).show()``, but prints why if meshcat is unavailable.

    Returns the display object, or ``None`` (after printing the reason) when no viewer can be shown.
    """
    try:
        scene = scene_or_model if isinstance(scene_or_model, MeshcatScene) else MeshcatScene(scene_or_model)
        if trajectory is not None:
            scene.replay(trajectory)
        return scene.show(**show_kwargs)
    except ViewerUnavailable as exc:
        print(f"3-D view not shown: {exc}")
        return None
