"""3-D viewers: episode recording, the meshcat scene/animation/static HTML, rerun .rrd files.

Everything runs headless: meshcat's server (when started) is never waited on by a browser, rerun
only writes files.  A small MJCF model with one geom of each type keeps the whole module fast.
"""

from __future__ import annotations

import base64
import re
import socket
import sys
import threading

import mujoco
import numpy as np
import pytest

from course_lib.viz.meshcat_viz import MeshcatScene, ViewerUnavailable, try_show
from course_lib.viz.recording import Trajectory, TrajectoryRecorder, body_poses, rollout, visual_geoms
from course_lib.viz.rerun_viz import log_episode, read_rrd, show_inline

pytestmark = [
    pytest.mark.filterwarnings("ignore:zmq.eventloop.ioloop is deprecated:DeprecationWarning"),
    pytest.mark.filterwarnings("ignore::DeprecationWarning:zmq.*"),
]

MJCF = """
<mujoco model="viz_test">
  <asset>
    <mesh name="tetra" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1" face="0 2 1  0 1 3  0 3 2  1 2 3"/>
    <material name="red" rgba="1 0 0 1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.8 0.8 0.8 1"/>
    <geom name="collision_only" type="sphere" size="0.05" pos="0 0 2" group="3"/>
    <geom name="invisible" type="sphere" size="0.05" pos="0 0 2" rgba="1 1 1 0"/>
    <body name="box" pos="0 0 1"><freejoint/><geom name="box_geom" type="box" size="0.1 0.05 0.02" material="red"/></body>
    <body name="ball" pos="0.5 0 1.5"><freejoint/><geom name="ball_geom" type="sphere" size="0.05"/></body>
    <body name="arm" pos="1 0 1" euler="0 30 0">
      <joint name="hinge" type="hinge" axis="0 1 0"/>
      <geom name="capsule_geom" type="capsule" size="0.03 0.1"/>
      <geom name="cylinder_geom" type="cylinder" size="0.04 0.05" pos="0 0 0.2"/>
    </body>
    <body name="tetra" pos="-0.5 0 1"><freejoint/><geom name="tetra_geom" type="mesh" mesh="tetra" rgba="0 0 1 1"/></body>
  </worldbody>
  <actuator><motor name="tau1" joint="hinge"/></actuator>
</mujoco>
"""
VISIBLE = {"floor", "box_geom", "ball_geom", "capsule_geom", "cylinder_geom", "tetra_geom"}
# in meshcat a floor plane is the checker of MuJoCo's renders: two meshes, its light and dark squares
MESHCAT_OBJECTS = (VISIBLE - {"floor"}) | {"floor_light", "floor_dark"}
MOVING_BODIES = {"box", "ball", "arm", "tetra"}
STEPS = 50


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_string(MJCF)


@pytest.fixture(scope="module")
def trajectory(model):
    data = mujoco.MjData(model)

    def controller(m, d):
        d.ctrl[0] = 0.5 * np.sin(10 * d.time)

    def values(m, d):
        return {
            "obs/ball_z": d.qpos[9],
            "obs/arm": [d.qpos[14], d.qvel[12]],
            "action/tau1": d.ctrl[0],
            "reward/R_ball": -d.qpos[9],
        }

    return rollout(model, data, STEPS, controller=controller, track_bodies=["ball"], values=values)


def finishes_within(seconds: float, fn):
    """Run ``fn`` in a thread and fail (instead of hanging the test run) if it blocks."""
    box: dict = {}

    def target():
        try:
            box["value"] = fn()
        except BaseException as exc:  # re-raised below
            box["error"] = exc

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), f"call blocked for more than {seconds} s"
    if "error" in box:
        raise box["error"]
    return box["value"]


def html_commands(html: str) -> list[dict]:
    """The meshcat commands embedded in a static HTML page."""
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


# ---------------------------------------------------------------------------------------------
# recording
# ---------------------------------------------------------------------------------------------


def test_rollout_records_every_step(model, trajectory):
    assert len(trajectory) == STEPS + 1
    assert trajectory.qpos.shape == (STEPS + 1, model.nq)
    assert np.allclose(np.diff(trajectory.times), model.opt.timestep)
    assert trajectory.series["obs/ball_z"].shape == (STEPS + 1,)
    assert trajectory.series["obs/arm"].shape == (STEPS + 1, 2)
    assert trajectory.qpos[-1, 2] < trajectory.qpos[0, 2]  # the box falls


def test_body_poses_and_tracked_path(model, trajectory):
    positions, quats = body_poses(model, trajectory.qpos)
    assert positions.shape == (STEPS + 1, model.nbody, 3) and quats.shape == (STEPS + 1, model.nbody, 4)
    ball = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "ball")
    assert np.allclose(trajectory.paths["ball"], positions[:, ball])
    assert np.allclose(np.linalg.norm(quats, axis=-1), 1.0)


def test_recorder_fills_missing_values_with_nan(model):
    data = mujoco.MjData(model)
    rec = TrajectoryRecorder(model)
    rec.record(data, values={"a": 1.0})
    rec.record(data, values={"b": [1.0, 2.0]}, points={"p": [0, 0, 1]})
    traj = rec.trajectory()
    assert np.isnan(traj.series["a"][1]) and np.isnan(traj.series["b"][0]).all()
    assert traj.paths["p"].shape == (1, 3)


def test_trajectory_npz_round_trip(tmp_path, trajectory):
    path = trajectory.save(tmp_path / "episode.npz")
    loaded = Trajectory.load(path)
    assert np.array_equal(loaded.qpos, trajectory.qpos) and np.array_equal(loaded.times, trajectory.times)
    assert loaded.series.keys() == trajectory.series.keys() and loaded.paths.keys() == trajectory.paths.keys()
    assert np.array_equal(loaded.series["obs/arm"], trajectory.series["obs/arm"])


def test_visual_geoms_skip_hidden_and_transparent(model):
    specs = visual_geoms(model)
    assert {s.name for s in specs} == VISIBLE
    assert {s.name for s in visual_geoms(model, max_group=5, skip_transparent=False)} == VISIBLE | {"collision_only", "invisible"}
    box = next(s for s in specs if s.name == "box_geom")
    assert np.allclose(box.rgba, [1, 0, 0, 1])  # material colour
    tetra = next(s for s in specs if s.name == "tetra_geom")
    assert tetra.faces.shape == (4, 3)


# ---------------------------------------------------------------------------------------------
# meshcat
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def scene(model):
    return MeshcatScene(model)


def test_meshcat_scene_has_one_object_per_visible_geom(scene):
    names = {path.rsplit("/", 1)[-1] for path in scene.objects}
    assert len(scene.objects) == len(MESHCAT_OBJECTS) and names == MESHCAT_OBJECTS
    assert "/meshcat/mujoco/box/box_geom" in scene.objects  # geoms hang below their body's node


def test_meshcat_replay_builds_an_animation(scene, trajectory):
    anim = scene.replay(trajectory)
    clips = {path.lower(): clip for path, clip in anim.clips.items()}
    assert set(clips) == {f"/meshcat/mujoco/{b}" for b in MOVING_BODIES}
    track = clips["/meshcat/mujoco/box"].tracks["position"]
    assert len(track.frames) == STEPS + 1
    assert track.values[-1][2] < track.values[0][2]
    slower = scene.replay(trajectory, fps=100)  # 0.1 s at 500 Hz -> 11 frames
    assert len(next(iter(slower.clips.values())).tracks["quaternion"].frames) == 11


def test_meshcat_to_html_offline(tmp_path, scene, trajectory):
    scene.replay(trajectory)
    path = scene.to_html(tmp_path / "scene.html")
    html = path.read_text(encoding="utf-8")
    assert path.stat().st_size > 100_000 and "<html" in html and "MeshCat.Viewer" in html
    commands = html_commands(html)
    assert sum(c["type"] == "set_object" for c in commands) == len(MESHCAT_OBJECTS)
    assert sum(c["type"] == "set_animation" for c in commands) == 1


def test_meshcat_live_server_never_blocks(tmp_path, model, trajectory):
    scene = MeshcatScene(model, timeout=10)
    try:
        try:
            finishes_within(15, lambda: scene.viewer)
        except ViewerUnavailable as exc:
            pytest.skip(f"meshcat server cannot start here: {exc}")
        assert scene.url.startswith("http")
        finishes_within(10, lambda: scene.set_state(trajectory.qpos[-1]))
        finishes_within(10, lambda: scene.replay(trajectory))
        cell = finishes_within(10, scene.show)
        assert scene.url in cell.data
        path = finishes_within(10, lambda: scene.to_html(tmp_path / "live.html"))  # the server's static_html()
        commands = html_commands(path.read_text(encoding="utf-8"))
        assert sum(c["type"] == "set_object" for c in commands) == len(MESHCAT_OBJECTS)
    finally:
        scene.close()


def test_meshcat_unreachable_server_times_out(model):
    with socket.socket() as s:  # a free port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    scene = MeshcatScene(model, zmq_url=f"tcp://127.0.0.1:{port}", timeout=0.3)
    with pytest.raises(ViewerUnavailable, match="did not finish"):
        finishes_within(5, lambda: scene.viewer)
    assert "<html" in scene.static_html()  # the offline page still works


def test_missing_meshcat_degrades_to_a_message(monkeypatch, capsys, model):
    monkeypatch.setitem(sys.modules, "meshcat", None)  # makes `import meshcat` raise ImportError
    with pytest.raises(ViewerUnavailable, match="pip install meshcat"):
        MeshcatScene(model)
    assert try_show(model) is None
    assert "pip install meshcat" in capsys.readouterr().out


# ---------------------------------------------------------------------------------------------
# rerun
# ---------------------------------------------------------------------------------------------


def test_rerun_episode_file(tmp_path, model, trajectory):
    path = log_episode(model, trajectory, tmp_path / "episode.rrd", app_id="test_viz")
    assert path.is_file() and path.stat().st_size > 1000
    entities = read_rrd(path)
    for body in MOVING_BODIES:
        assert "Transform3D:translation" in entities[f"world/bodies/{body}"]
    assert "Boxes3D:half_sizes" in entities["world/bodies/box/box_geom"]
    assert "Capsules3D:lengths" in entities["world/bodies/arm/capsule_geom"]
    assert "Mesh3D:vertex_positions" in entities["world/bodies/tetra/tetra_geom"]
    assert "Mesh3D:vertex_positions" in entities["world/bodies/world/floor"]
    assert "LineStrips3D:strips" in entities["world/paths/ball"]
    assert "Points3D:positions" in entities["world/paths/ball/current"]
    for name in ("obs/ball_z", "obs/arm", "action/tau1", "reward/R_ball"):
        assert "Scalars:scalars" in entities[name]


def test_missing_rerun_degrades_to_a_message(monkeypatch, capsys, tmp_path, model, trajectory):
    monkeypatch.setitem(sys.modules, "rerun", None)
    with pytest.raises(ViewerUnavailable, match="pip install rerun-sdk"):
        log_episode(model, trajectory, tmp_path / "x.rrd")
    assert show_inline(tmp_path / "x.rrd") is None
    assert "pip install rerun-sdk" in capsys.readouterr().out


def test_show_inline_without_notebook_widget_prints_a_message(monkeypatch, capsys, tmp_path, model, trajectory):
    import rerun.notebook

    path = log_episode(model, trajectory, tmp_path / "episode.rrd")
    monkeypatch.setattr(rerun.notebook, "HAS_NOTEBOOK", False)
    assert show_inline(path) is None
    out = capsys.readouterr().out
    assert "rerun-sdk[notebook]" in out and str(path) in out
