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

import contextlib
import types
import warnings
from pathlib import Path

import mujoco
import numpy as np

from .geometry import GeomSpec, body_names, triangle_mesh, visual_geoms
from .meshcat_geometry import _Y_TO_Z, FLOOR_TILE, _checker_colours, _frame_steps, _hex_colour, _mesh_geometry, _pose_matrix
from .meshcat_support import ViewerUnavailable, _call_with_timeout, _Lowered, _meshcat, _offline_html, _plain
from .recording import Trajectory, body_poses

__all__ = ["MeshcatScene", "ViewerUnavailable", "try_show"]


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
        self._properties: dict[tuple[str, str], dict] = {}
        self._vis = None
        self._floors = [spec for spec in self.geoms if spec.kind == "plane" and spec.body_id == 0]
        self._floor_colours = _checker_colours(model)
        for spec in self.geoms:
            if spec not in self._floors:
                self._add_geom(spec)
        for spec in self._floors:
            self._add_floor(spec, -spec.size[0], spec.size[0], -spec.size[1], spec.size[1])
        for helper in ("/Grid", "/Axes"):  # meshcat's own grid and axes: the model's floor replaces them
            self._send(self._mc.commands.SetProperty("visible", False, self._path(helper)))
        self.set_state(model.qpos0)
        self.frame_camera(model.qpos0)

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
        if relative.startswith("/"):  # outside the model's folder (the camera lives at /Cameras)
            return self._mc.path.Path(tuple(part for part in relative.split("/") if part))
        return self._mc.path.Path(("meshcat",)).append(relative)

    def _add_floor(self, spec: GeomSpec, x0: float, x1: float, y0: float, y1: float) -> None:
        """A world plane as the checker floor of MuJoCo's renders, covering ``[x0, x1] x [y0, y1]``
        (m, world frame), in squares of ``FLOOR_TILE`` m of the model's two checker colours."""
        tile = FLOOR_TILE if float(self.model.stat.extent) > 0.6 else FLOOR_TILE / 2.5  # small robots, small squares
        xs = np.arange(np.floor(x0 / tile), np.ceil(x1 / tile)) * tile
        ys = np.arange(np.floor(y0 / tile), np.ceil(y1 / tile)) * tile
        for parity, colour in enumerate(self._floor_colours):
            quads = [(x, y) for x in xs for y in ys if (round(x / tile) + round(y / tile)) % 2 == parity]
            if not quads:
                continue
            corners = np.array([[[x, y], [x + tile, y], [x + tile, y + tile], [x, y + tile]] for x, y in quads]).reshape(-1, 2)
            vertices = np.column_stack([corners, np.full(len(corners), float(spec.pos[2]))])
            base = 4 * np.arange(len(quads))[:, None]
            faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
            normals = np.tile([0.0, 0.0, 1.0], (len(vertices), 1))
            material = self._mc.geometry.MeshLambertMaterial(color=_hex_colour(np.array([*colour, 1.0])))
            path = f"{self.body_path(0)}/{spec.name}_{('light', 'dark')[parity]}"
            self._send(
                self._mc.commands.SetObject(
                    _mesh_geometry(self._mc.geometry, vertices, faces, normals), material, self._path(path)
                )
            )
            self._set_transform(path, np.eye(4))

    def fit_floor(self, points, margin: float = 3.0) -> None:
        """Make the floor cover every ``(x, y)`` of ``points`` (m, world frame) plus ``margin``."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        lo, hi = pts[:, :2].min(axis=0) - margin, pts[:, :2].max(axis=0) + margin
        for spec in self._floors:
            half = spec.size[:2]
            self._add_floor(spec, min(lo[0], -half[0]), max(hi[0], half[0]), min(lo[1], -half[1]), max(hi[1], half[1]))

    def frame_camera(
        self,
        qpos,
        target=None,
        distance: float | None = None,
        direction=(0.55, -1.0, 0.6),
        target_body: str | None = None,
    ) -> tuple[np.ndarray, float]:
        """Point the viewer's camera at the robot in the state ``qpos``.

        By default the target is the centre of the box around every moving body's drawn geoms and
        the distance 2.2 times that box's largest size (at least 0.5 m), seen from ``direction``
        (world frame; default: ahead, to the robot's right and above). ``target_body`` (a body
        name) puts the target at that body's origin instead. Returns ``(target,
        distance)``. Meshcat's camera orbits the scene's origin, in a frame rotated from three.js's
        y-up to MuJoCo's z-up; the model's folder is shifted so that the target is at that origin."""
        positions, quats = body_poses(self.model, np.asarray(qpos, dtype=float)[None])
        if target is None and target_body is not None:
            body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, target_body)
            if body < 0:
                raise ValueError(f"the model has no body {target_body!r} to point the camera at.")
            target = positions[0, body]
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, quats[0, body])
            centres = [positions[0, body] + rot.reshape(3, 3) @ g.pos for g in self.geoms if g.body_id == body]
            if centres:  # the middle of what is drawn of the body, not its frame's origin
                target = np.mean(centres, axis=0)
        if target is None or distance is None:
            points = []
            for spec in self.geoms:
                if spec.body_id == 0 or spec in self._floors:
                    continue
                rot = np.zeros(9)
                mujoco.mju_quat2Mat(rot, quats[0, spec.body_id])
                centre = positions[0, spec.body_id] + rot.reshape(3, 3) @ spec.pos
                points.append(centre - float(np.max(spec.size)))
                points.append(centre + float(np.max(spec.size)))
            points = np.array(points) if points else np.zeros((1, 3))
            lo, hi = points.min(axis=0), points.max(axis=0)
            target = (lo + hi) / 2.0 if target is None else target
            distance = max(2.2 * float(np.max(hi - lo)), 0.5) if distance is None else distance
        target = np.asarray(target, dtype=float)
        d = np.asarray(direction, dtype=float)
        offset = float(distance) * d / np.linalg.norm(d)
        # meshcat's orbit controls always look at the scene's origin: move the model so that the
        # target sits there (the model's own frame, /meshcat/<prefix>, is shifted by -target)
        self._set_transform(self.prefix, _pose_matrix(-target, np.array([1.0, 0.0, 0.0, 0.0])))
        x, y, z = offset.tolist()
        self._send(self._mc.commands.SetProperty("position", [x, z, -y], self._path("/Cameras/default/rotated/<object>")))
        return target, float(distance)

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
        elif kind == "set_property":
            self._properties[(path, data["property"])] = data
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
        for data in self._commands():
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

    def replay(
        self,
        trajectory: Trajectory,
        fps: float | None = None,
        play: bool = False,
        repetitions: int = 1,
        camera: dict | None = None,
    ):
        """Turn a trajectory into a meshcat animation (play/scrub it in the viewer's "Animations" menu).

        ``fps`` is the animation frame rate; by default the trajectory's own rate, so that every step
        is a key frame.  A lower ``fps`` keeps one step per frame.  The scene waits at the first
        frame (press play in the Animations menu; ``play=True`` starts at once), with the camera
        framed on the robot (:meth:`frame_camera`, with the keyword arguments in ``camera``) and the
        floor grown to cover the whole motion.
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
        moving = positions[:, self._posed_bodies].reshape(-1, 3) if self._posed_bodies else np.zeros((1, 3))
        self.fit_floor(moving)
        self._send(self._mc.commands.SetAnimation(anim, play=play, repetitions=repetitions))
        for b in self._posed_bodies:  # the scene waits at the first frame, framed on the robot
            self._set_transform(self.body_path(b), _pose_matrix(positions[0, b], quats[0, b]))
        self.frame_camera(trajectory.qpos[0], **(camera or {}))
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
        return [
            *self._objects.values(),
            *self._transforms.values(),
            *self._properties.values(),
            *([self._animation] if self._animation else []),
        ]

    def __repr__(self) -> str:
        state = f"live at {self._vis.url()}" if self._vis is not None else "no server"
        return f"<MeshcatScene {len(self._objects)} geoms on {len(self._posed_bodies)} moving bodies, {state}>"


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
