"""Recordings of MuJoCo episodes for the rerun viewer (``.rrd`` files).

:func:`log_episode` writes one :class:`~course_lib.viz.recording.Trajectory` of any MuJoCo model to
an ``.rrd`` file that the rerun viewer (desktop ``rerun episode.rrd``, the web viewer, or the
notebook widget via :func:`show_inline`) plays back with a time slider:

==================================  ==================================================================
entity                              content
==================================  ==================================================================
``world``                           view coordinates (right-handed, z up), static
``world/bodies/<body>``             ``Transform3D`` of the body on the ``time`` timeline (seconds), and
                                    a static *framing marker*: a ``Mesh3D`` of one flat triangle
                                    (nothing is drawn) from ``-r`` to ``r`` on the body's z axis, the
                                    bounds the viewer needs to follow the body (:func:`episode_blueprint`)
``world/bodies/<body>/<geom>``      static geom pose in the body frame + its shape: ``Boxes3D``,
                                    ``Ellipsoids3D``, ``Capsules3D``, ``Cylinders3D`` or ``Mesh3D``
                                    (planes, meshes, height fields)
``world/paths/<name>``              every named 3-D path as a static ``LineStrips3D``; when it has one
                                    point per step, ``world/paths/<name>/current`` follows it
                                    (``Points3D``)
``<series name>``                   every named time series as ``Scalars`` on ``time``, entity path =
                                    name, e.g. ``obs/ball_x``, ``action/tau1``, ``reward/ball_reward``
==================================  ==================================================================

Only a file sink is used, so nothing tries to spawn or connect to a viewer.  :func:`read_rrd` reads
a file back (entity paths and their components), e.g. for tests.

rerun's notebook widget downloads its JavaScript from the internet unless ``RERUN_NOTEBOOK_ASSET``
is ``serve-local``; this module sets that default before it imports rerun.  Missing packages raise
:class:`~course_lib.viz.meshcat_viz.ViewerUnavailable` (``show_inline`` prints the reason instead).
"""

from __future__ import annotations

import os
import re
import uuid
from pathlib import Path

import mujoco
import numpy as np

from .meshcat_viz import ViewerUnavailable
from .recording import GeomSpec, Trajectory, body_names, triangle_mesh, visual_geoms

os.environ.setdefault("RERUN_NOTEBOOK_ASSET", "serve-local")  # must precede the first `import rerun`

__all__ = ["episode_blueprint", "eye_on_robot", "log_episode", "log_trajectory", "read_rrd", "show_inline", "entity_name"]

TIMELINE = "time"

#: rerun frames an entity it follows (``EyeControls3D.tracking_entity``) from this many times the
#: radius of the entity's own bounding sphere; an entity without data of its own (a body's
#: ``Transform3D`` alone) has no bounds, and then the eye does not follow it at all.
_FOLLOW_FRAMING = 1.5


def _rerun():
    """Import rerun or explain how to get it."""
    try:
        import rerun as rr
    except ImportError as exc:
        raise ViewerUnavailable(
            f"The rerun viewer is not available ({exc}). Install it with `pip install rerun-sdk` "
            "(or `pip install course-lib[viz]`)."
        ) from exc
    return rr


def entity_name(name: str) -> str:
    """A user-given name as a rerun entity path: ``/`` separates levels, odd characters become ``_``."""
    parts = [re.sub(r"[^A-Za-z0-9_.\-]+", "_", p).strip("_") or "_" for p in name.strip("/").split("/")]
    return "/".join(parts)


def _rgba8(rgba: np.ndarray) -> list[int]:
    return [int(round(float(np.clip(c, 0.0, 1.0)) * 255)) for c in rgba]


def _xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo ``(w, x, y, z)`` quaternions to rerun's ``(x, y, z, w)``."""
    return np.asarray(quat_wxyz, dtype=float)[..., [1, 2, 3, 0]]


# ----------------------------------------------------------------------------------------------
# Logging
# ----------------------------------------------------------------------------------------------


def _shape(rr, spec: GeomSpec):
    """The rerun archetype drawing one geom in its own frame."""
    colour = [_rgba8(spec.rgba)]
    solid = rr.components.FillMode.Solid
    s = spec.size
    if spec.kind == "box":
        return rr.Boxes3D(half_sizes=[s], colors=colour, fill_mode=solid)
    if spec.kind in ("sphere", "ellipsoid"):
        half = [s[0]] * 3 if spec.kind == "sphere" else s
        return rr.Ellipsoids3D(half_sizes=[half], colors=colour, fill_mode=solid)
    if spec.kind == "capsule":  # rerun's capsule runs from z=0 to z=length
        return rr.Capsules3D(lengths=[2 * s[1]], radii=[s[0]], translations=[[0.0, 0.0, -s[1]]], colors=colour, fill_mode=solid)
    if spec.kind == "cylinder":
        return rr.Cylinders3D(lengths=[2 * s[1]], radii=[s[0]], colors=colour, fill_mode=solid)
    vertices, faces, normals = triangle_mesh(spec)  # plane, mesh, hfield
    return rr.Mesh3D(vertex_positions=vertices, triangle_indices=faces, vertex_normals=normals, albedo_factor=colour[0])


def _log_geometry(rr, rec, geoms: list[GeomSpec], bodies: list[str]) -> None:
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for spec in geoms:
        entity = f"world/bodies/{bodies[spec.body_id]}/{spec.name}"
        rec.log(entity, rr.Transform3D(translation=spec.pos, quaternion=_xyzw(spec.quat)), static=True)
        rec.log(entity, _shape(rr, spec), static=True)


def _posed_bodies(geoms: list[GeomSpec]) -> list[int]:
    """The bodies that carry geoms, the world (body 0) excepted: those logged with a pose."""
    return sorted({g.body_id for g in geoms if g.body_id != 0})


def _log_framing_markers(rr, rec, model, trajectory: Trajectory, geoms: list[GeomSpec], bodies: list[str]) -> None:
    """Give every posed body entity bounds of its own, centred on the body's origin.

    rerun's 3-D eye follows an entity by the centre of that entity's *own* bounding box (its
    children's shapes do not count: a body's entity holds only its ``Transform3D``, so without
    this the eye would stay where it starts) and, when it starts to follow, frames it from
    ``_FOLLOW_FRAMING`` times the box's bounding-sphere radius. The marker is a triangle with no
    area, corners ``(0, 0, -r)``, ``(0, 0, r)`` and the origin in the body frame: the renderer draws
    nothing of it, and whatever the body's orientation its box is centred on the body's origin with
    that radius ``r``, chosen so that a followed body is seen from the distance at which
    :func:`eye_on_robot` frames the robot by default.
    """
    r = _default_distance(_robot_size(_first_positions(model, trajectory))) / _FOLLOW_FRAMING
    corners = [[0.0, 0.0, -r], [0.0, 0.0, r], [0.0, 0.0, 0.0]]
    marker = rr.Mesh3D(vertex_positions=corners, triangle_indices=[[0, 1, 2]])
    for b in _posed_bodies(geoms):
        rec.log(f"world/bodies/{bodies[b]}", marker, static=True)


def _log_bodies(rr, rec, model, trajectory: Trajectory, geoms: list[GeomSpec], bodies: list[str]) -> None:
    positions, quats = trajectory.body_poses(model)
    index = [rr.TimeColumn(TIMELINE, duration=trajectory.times)]
    for b in _posed_bodies(geoms):
        rec.send_columns(
            f"world/bodies/{bodies[b]}",
            indexes=index,
            columns=rr.Transform3D.columns(translation=positions[:, b], quaternion=_xyzw(quats[:, b])),
        )


def _log_paths(rr, rec, trajectory: Trajectory) -> None:
    index = [rr.TimeColumn(TIMELINE, duration=trajectory.times)]
    for name, points in trajectory.paths.items():
        entity = f"world/paths/{entity_name(name)}"
        rec.log(entity, rr.LineStrips3D([points], radii=[0.004]), static=True)
        if len(points) == len(trajectory) and len(points):
            rec.send_columns(f"{entity}/current", indexes=index, columns=rr.Points3D.columns(positions=points))


def _log_series(rr, rec, trajectory: Trajectory) -> None:
    index = [rr.TimeColumn(TIMELINE, duration=trajectory.times)]
    for name, values in trajectory.series.items():
        entity = entity_name(name)
        values = np.asarray(values, dtype=float).reshape(len(trajectory), -1)
        leaf = entity.rsplit("/", 1)[-1]
        labels = [leaf] if values.shape[1] == 1 else [f"{leaf}[{i}]" for i in range(values.shape[1])]
        rec.log(entity, rr.SeriesLines(names=labels), static=True)
        rec.send_columns(
            entity, indexes=index, columns=rr.Scalars.columns(scalars=values[:, 0] if values.shape[1] == 1 else values)
        )


def log_trajectory(
    recording, model: mujoco.MjModel, trajectory: Trajectory, max_group: int = 2, skip_transparent: bool = True
) -> None:
    """Log the model's geometry and one trajectory into an existing ``rerun.RecordingStream``.

    Use this to send an episode to a sink of your choice (a notebook viewer, ``connect_grpc``, ...);
    :func:`log_episode` does the same into an ``.rrd`` file.
    """
    rr = _rerun()
    geoms = visual_geoms(model, max_group=max_group, skip_transparent=skip_transparent)
    bodies = body_names(model)
    _log_geometry(rr, recording, geoms, bodies)
    _log_framing_markers(rr, recording, model, trajectory, geoms, bodies)
    if len(trajectory):
        _log_bodies(rr, recording, model, trajectory, geoms, bodies)
    _log_paths(rr, recording, trajectory)
    if len(trajectory):
        _log_series(rr, recording, trajectory)


def episode_blueprint(plots: dict[str, list[str]] | None = None, track: str | None = None, eye: dict | None = None):
    """A rerun layout for one episode: a large 3-D view of the robot and a column of plots.

    ``plots``: ``{title: [series name, ...]}``, one time-series view each (the names as in the
    trajectory, e.g. ``"torso/pitch"``); every other series stays reachable in the blueprint
    panel's tree. ``track``: a body whose frame the 3-D camera follows (a walking robot's
    torso); ``eye``: ``{"position": (x, y, z), "look_target": (x, y, z)}``, where the camera
    starts (world frame, m; :func:`eye_on_robot` frames the robot at the first state).

    A tracked body is followed by its entity ``world/bodies/<track>``: the camera keeps the
    direction from ``eye`` and looks at the body's origin as it moves, from the distance at which
    :func:`eye_on_robot` frames the robot by default. rerun follows an entity only by bounds of
    its own, which the recording gives every posed body (the framing markers that
    :func:`log_trajectory` writes); a recording without them leaves the camera where it starts.
    """
    rr = _rerun()
    rrb = rr.blueprint
    kwargs = {}
    if track is not None:
        kwargs["tracking_entity"] = f"world/bodies/{entity_name(track)}"
    if eye is not None:
        kwargs.update(position=list(map(float, eye["position"])), look_target=list(map(float, eye["look_target"])))
    controls = rrb.EyeControls3D(kind="Orbital", **kwargs) if kwargs else None
    robot = rrb.Spatial3DView(origin="world", name="robot", eye_controls=controls)
    views = [
        rrb.TimeSeriesView(origin="/", contents=[entity_name(n) for n in names], name=title)
        for title, names in (plots or {}).items()
    ]
    layout = rrb.Horizontal(robot, rrb.Vertical(*views), column_shares=[3, 2]) if views else robot
    time_panel = rrb.TimePanel(state="collapsed", play_state="playing", loop_mode="all")  # the episode plays, over and over
    return rrb.Blueprint(layout, time_panel, collapse_panels=True)


def _first_positions(model: mujoco.MjModel, trajectory: Trajectory) -> np.ndarray:
    """World positions ``(nbody, 3)`` of every body at the trajectory's first state (the model's
    ``qpos0`` for an empty trajectory)."""
    from .recording import body_poses

    if not len(trajectory):
        return body_poses(model, np.asarray(model.qpos0, dtype=float)[None])[0][0]
    mocap = [None if m is None else m[:1] for m in (trajectory.mocap_pos, trajectory.mocap_quat)]
    return body_poses(model, np.asarray(trajectory.qpos[:1], dtype=float), *mocap)[0][0]


def _robot_size(positions: np.ndarray) -> float:
    """The largest side of the box around the origins of the moving bodies (m)."""
    moving = positions[1:]
    return float(np.max(moving.max(axis=0) - moving.min(axis=0))) if len(moving) else 0.0


def _default_distance(size: float) -> float:
    """How far the camera stands from a robot of ``size`` (m) unless told otherwise."""
    return max(2.2 * size, 0.5)


def eye_on_robot(model: mujoco.MjModel, trajectory: Trajectory, view: dict | None = None) -> dict:
    """A camera that frames the robot at the trajectory's first state, as the meshcat view does
    (``view``: :meth:`~course_lib.viz.meshcat_viz.MeshcatScene.frame_camera`'s ``target_body``,
    ``distance`` and ``direction``): ``{"position", "look_target"}`` for :func:`episode_blueprint`.

    Without a ``distance`` the camera stands ``max(2.2 size, 0.5)`` m from the target, ``size``
    being the largest side of the box around the bodies' origins; that is also the distance from
    which the viewer follows a tracked body (see :func:`episode_blueprint`)."""
    view = view or {}
    positions = _first_positions(model, trajectory)
    if view.get("target_body"):
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, view["target_body"])
        target = positions[body]
    else:
        moving = positions[1:]
        target = (moving.min(axis=0) + moving.max(axis=0)) / 2.0
        target = np.asarray(target)
    distance = float(view.get("distance") or _default_distance(_robot_size(positions)))
    direction = np.asarray(view.get("direction", (0.55, -1.0, 0.6)), dtype=float)
    return {"position": target + distance * direction / np.linalg.norm(direction), "look_target": target}


def log_episode(
    model: mujoco.MjModel,
    trajectory: Trajectory,
    path: str | Path = "episode.rrd",
    app_id: str = "course_lib",
    recording_id: str | None = None,
    max_group: int = 2,
    skip_transparent: bool = True,
    blueprint=None,
) -> Path:
    """Write the model's geometry and one trajectory to an ``.rrd`` file and return its path.

    Open it with ``rerun <path>`` (desktop), drag it into https://rerun.io/viewer, or call
    :func:`show_inline` in a notebook.  Geoms are chosen as in
    :func:`~course_lib.viz.recording.visual_geoms`. ``blueprint`` (see :func:`episode_blueprint`)
    is stored in the file as its default layout.
    """
    rr = _rerun()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(app_id, recording_id=recording_id or str(uuid.uuid4()))
    rec.save(path, default_blueprint=blueprint)  # a file sink only: no viewer is spawned or contacted
    try:
        log_trajectory(rec, model, trajectory, max_group=max_group, skip_transparent=skip_transparent)
        rec.flush()
    finally:
        rec.disconnect()  # closes the file (and writes its footer)
    return path


# ----------------------------------------------------------------------------------------------
# Reading and showing
# ----------------------------------------------------------------------------------------------


def read_rrd(path: str | Path) -> dict[str, list[str]]:
    """Entity paths in an ``.rrd`` file (without the leading ``/``) -> the components logged there.

    Reads every recording in the file with ``rerun.chunk.RrdReader``; rerun's own bookkeeping
    entities (``__properties`` and the like) are included as found.
    """
    _rerun()
    from rerun.chunk import RrdReader

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(path)
    reader = RrdReader(path)
    found: dict[str, set[str]] = {}
    for store in reader.recordings():
        for chunk in reader.stream(store=store):
            columns = found.setdefault(chunk.entity_path.lstrip("/"), set())
            columns.update(n for n in chunk.to_record_batch().schema.names if ":" in n)
    return {entity: sorted(columns) for entity, columns in sorted(found.items())}


def _notebook_viewer_class(rrd_hint: str = "episode.rrd"):
    """``rerun.notebook.Viewer``, or :class:`ViewerUnavailable` saying what is missing."""
    _rerun()
    try:
        import rerun.notebook as rn
    except ImportError as exc:
        raise ViewerUnavailable(f"rerun's notebook support could not be imported ({exc}).") from exc
    if not getattr(rn, "HAS_NOTEBOOK", False):
        raise ViewerUnavailable(
            "rerun's notebook viewer is not installed: `pip install rerun-sdk[notebook]` (adds rerun-notebook and "
            f"ipywidgets). Meanwhile open the recording with the desktop viewer: `rerun {rrd_hint}`."
        )
    return rn.Viewer


def show_inline(source, width: int | None = None, height: int | None = None, blueprint=None):
    """Show a recording in the notebook's embedded rerun viewer; prints why instead if it cannot.

    ``source`` is an ``.rrd`` path (as returned by :func:`log_episode`) or a ``rerun.RecordingStream``
    (the viewer then receives whatever is logged to it *from now on*, e.g. with :func:`log_trajectory`).
    The widget's code is served locally (``RERUN_NOTEBOOK_ASSET=serve-local``), so no internet is
    needed. ``blueprint`` (see :func:`episode_blueprint`) lays the viewer out. Returns the
    ``rerun.notebook.Viewer``, or ``None`` after printing the reason.

    The widget keeps no copy of the data in the notebook: after a page reload it shows rerun's
    welcome screen until the cell runs again (the ``.rrd`` file keeps the episode). While it has
    the keyboard focus, Ctrl+S is rerun's "save recording"; click outside it to save the notebook.
    """
    try:
        rr = _rerun()
        viewer_cls = _notebook_viewer_class("<file>.rrd" if isinstance(source, rr.RecordingStream) else str(source))
        if isinstance(source, rr.RecordingStream):
            viewer = viewer_cls(width=width, height=height, recording=source, blueprint=blueprint)
        else:
            path = Path(source)
            if not path.is_file():
                raise ViewerUnavailable(f"no recording at {path}")
            feed = rr.RecordingStream("course_lib_viewer", recording_id=str(uuid.uuid4()))
            viewer = viewer_cls(width=width, height=height, recording=feed, blueprint=blueprint)
            feed.log_file_from_path(path)  # the file's own recording is forwarded as is
        viewer.display()
        return viewer
    except ViewerUnavailable as exc:
        print(f"rerun view not shown: {exc}")
        return None
