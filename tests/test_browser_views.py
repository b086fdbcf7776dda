"""The 3-D views as a learner sees them: rendered by a real browser (headless Chromium).

Chromium comes from the system's packages (`.ci/run` installs Debian's `chromium` where it is
missing) and is driven by Playwright with ``executable_path``; Playwright's own browser download
is never used. Without a Chromium on the machine these tests are skipped, saying so.
"""

from __future__ import annotations

import os
import shutil

import numpy as np
import pytest

import course_lib  # noqa: F401  (registers the envs)
from course_lib.lessons import LESSONS

CHROMIUM = os.environ.get("COURSE_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
playwright = pytest.importorskip("playwright.sync_api", reason="Playwright (pip install playwright) drives the browser")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None,
    reason="no Chromium on this machine: install Debian's `chromium` (as .ci/run does) to run the browser checks",
)

# as a root process on a machine with no network and no GPU
ARGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
SIZE = {"width": 900, "height": 600}


@pytest.fixture(scope="module")
def browser():
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def _screenshot(page) -> np.ndarray:
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"), dtype=int)


def _is_mujoco(lesson) -> bool:
    env = lesson.make_env()
    try:
        return hasattr(env.unwrapped, "model")
    finally:
        env.close()


#: Every lesson whose robot is a MuJoCo model (a lesson added to ``LESSONS`` is taken as it is).
MUJOCO_LESSONS = [name for name, lesson in LESSONS.items() if _is_mujoco(lesson)]


class _MiddleOfTheRange:
    """Holds every actuator at the middle of its range (a lesson with no agent shipped yet)."""

    def __init__(self, space):
        self.action = ((space.low + space.high) / 2).astype(space.dtype)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return self.action, None


def _short_episode(name: str):
    """A few seconds of the lesson's robot, as a viewer trajectory (``lesson.recording``): the
    shipped agent where there is one (the quadruped's PD stander, which stays in frame), else every
    actuator at the middle of its range."""
    from course_lib.lessons import quadruped

    lesson = LESSONS[name]
    env = lesson.make_env()
    if name == "quadruped":
        agent = quadruped.StandingController(env)
    elif lesson.published:
        agent = course_lib.load_pretrained(lesson.pretrained)
    else:
        agent = _MiddleOfTheRange(env.action_space)
    _, trajectory = lesson.recording(agent, env=env, seed=0)
    return env.unwrapped.model, trajectory


@pytest.mark.parametrize("name", MUJOCO_LESSONS)
def test_meshcat_html_opens_framed_on_the_robot_at_its_first_frame(browser, tmp_path, name):
    from course_lib.viz.meshcat_viz import MeshcatScene

    model, trajectory = _short_episode(name)
    scene = MeshcatScene(model)
    scene.replay(trajectory, camera=LESSONS[name].view)
    html = scene.to_html(tmp_path / f"{name}.html")
    page = browser.new_page(viewport=SIZE)
    page.goto(html.as_uri())
    page.wait_for_function("typeof viewer !== 'undefined' && viewer.scene_tree !== undefined")
    page.wait_for_timeout(1500)  # the commands are decoded asynchronously
    with_robot = _screenshot(page)
    bodies = [scene.bodies[b] for b in scene._posed_bodies]
    hide = "(bodies) => { for (const b of bodies) viewer.set_property(['meshcat', 'mujoco', b], 'visible', false); }"
    page.evaluate(hide, bodies)
    page.evaluate("() => viewer.set_dirty()")
    page.wait_for_timeout(500)
    without_robot = _screenshot(page)
    page.close()
    robot = np.abs(with_robot - without_robot).sum(axis=2) > 30
    h, w = robot.shape
    assert robot.sum() > 0.002 * h * w, f"{name}: the robot covers almost nothing of the view ({robot.sum()} pixels)"
    assert robot.sum() < 0.6 * h * w, f"{name}: the robot fills the view: the camera is too close"
    ys, xs = np.nonzero(robot)
    cx, cy = xs.mean() / w, ys.mean() / h
    assert 1 / 3 <= cx <= 2 / 3 and 1 / 3 <= cy <= 2 / 3, f"{name}: the robot's centre is at ({cx:.2f}, {cy:.2f}) of the frame"


# ----------------------------------------------------------------------------------------------
# rerun
# ----------------------------------------------------------------------------------------------


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


#: The notebook widget's size (``record_and_show`` shows it 520 px high, a notebook cell wide).
NOTEBOOK_VIEWER = {"width": 1000, "height": 520}


@pytest.fixture(scope="module")
def rerun_web_viewer(browser):
    """rerun's web viewer (the viewer the notebook widget embeds), served locally: ``(port, context)``,
    the browser context to open it in (one for all, so that the viewer's code is fetched and
    compiled once; the viewer is told not to keep its state between pages)."""
    import rerun as rr

    port = _free_port()
    rr.serve_web_viewer(web_port=port, open_browser=False)
    context = browser.new_context(viewport=NOTEBOOK_VIEWER)
    yield port, context
    context.close()


def _lesson_recording(name: str, tmp_path, seconds: float):
    """The first ``seconds`` of the shipped agent's greedy episode (the agent the notebooks use in
    short mode; a lesson with none holds its actuators mid-range), written to an ``.rrd`` with the
    lesson's layout as ``notebook.record_and_show`` writes it. Returns ``(model, trajectory, rrd,
    blueprint)``."""
    import gymnasium as gym

    from course_lib.lessons.notebook import lesson_blueprint
    from course_lib.viz.rerun_viz import log_episode

    lesson = LESSONS[name]
    env = lesson.make_env()
    env = gym.wrappers.TimeLimit(env, max_episode_steps=int(round(seconds / env.unwrapped.dt)))
    agent = course_lib.load_pretrained(lesson.pretrained) if lesson.published else _MiddleOfTheRange(env.action_space)
    _, trajectory = lesson.recording(agent, env=env, seed=0)
    model = env.unwrapped.model
    blueprint = lesson_blueprint(lesson, model, trajectory)
    rrd = log_episode(model, trajectory, tmp_path / f"{name}.rrd", app_id=lesson.name, blueprint=blueprint)
    return model, trajectory, rrd, blueprint


def _open_in_rerun_viewer(rerun_web_viewer, rrd, blueprint):
    """Open ``rrd`` in the web viewer as ``show_inline`` feeds the notebook widget: a fresh
    recording stream that sends the blueprint, then forwards the file. Returns ``(page, stream)``."""
    import uuid

    import rerun as rr

    feed = rr.RecordingStream("course_lib_viewer", recording_id=str(uuid.uuid4()))
    url = feed.serve_grpc(grpc_port=_free_port())
    feed.send_blueprint(blueprint)  # what rerun.notebook.Viewer(recording=feed, blueprint=...) does
    feed.log_file_from_path(rrd)
    web_port, context = rerun_web_viewer
    page = context.new_page()
    page.goto(f"http://127.0.0.1:{web_port}/?url={url}&persist=0")
    return page, feed


def _robot_colours(model) -> np.ndarray:
    """The RGB colours (0-255) MuJoCo draws the robot's visible geoms in: the geom's ``rgba``, or
    its material's where the geom keeps the default one. The world body's geoms (the floor) are
    not the robot's; groups above 2 (collision shapes) and transparent geoms are not drawn."""
    default = np.array([0.5, 0.5, 0.5, 1.0])
    colours = []
    for g in range(model.ngeom):
        rgba = np.array(model.geom_rgba[g], dtype=float)
        if model.geom_matid[g] >= 0 and np.allclose(rgba, default):
            rgba = np.array(model.mat_rgba[model.geom_matid[g]], dtype=float)
        if model.geom_bodyid[g] != 0 and model.geom_group[g] <= 2 and rgba[3] > 0:
            colours.append(np.round(255 * rgba[:3]))
    return np.unique(np.array(colours), axis=0)


def _robot_pixels(panel: np.ndarray, colours: np.ndarray) -> dict[tuple[int, ...], int]:
    """How many pixels of ``panel`` show each of the robot's ``colours`` under the viewer's shading,
    and (key ``()``) how many show any of them.

    The viewer's light scales a surface's colour (``k c``: the lit top brighter, the sides darker),
    so a pixel ``p`` shows colour ``c`` where ``p`` is within 6 of ``k c`` for some
    ``0.3 <= k <= 1.6``. The white background and the light grey grid (all channels at 235 or
    more) count for no colour; nor do the paths, whose colour rerun picks (the torso's path, 9 to
    10 away from the torso's blue).
    """
    p = panel.reshape(-1, 3).astype(float)
    bright = p.max(axis=1) >= 235
    counts, anything = {}, np.zeros(len(p), dtype=bool)
    for c in colours:
        k = p @ c / max(float(c @ c), 1.0)
        hit = (k >= 0.3) & (k <= 1.6) & (np.linalg.norm(p - k[:, None] * c, axis=1) < 6.0) & ~bright
        counts[tuple(int(v) for v in c)] = int(hit.sum())
        anything |= hit
    counts[()] = int(anything.sum())
    return counts


def _three_d_panel(shot: np.ndarray) -> np.ndarray:
    """The 3-D view of the lesson's layout (3/5 of the width, the plots take the rest), without the
    viewer's top bar, the view's title bar and the time panel."""
    h, w, _ = shot.shape
    return shot[64 : h - 36, 4 : int(0.6 * w) - 8]


def _drawn(panel: np.ndarray | None) -> bool:
    """Whether the 3-D view shows a scene: mostly its light background, not the dark loading screen."""
    return panel is not None and float((panel.min(axis=2) >= 235).mean()) >= 0.3


@pytest.mark.parametrize("name", MUJOCO_LESSONS)
def test_rerun_viewer_shows_the_robot_as_the_episode_plays(rerun_web_viewer, tmp_path, name):
    """The lesson's rerun recording, opened as the notebook opens it (its blueprint, the widget's
    size), shows the robot in its 3-D view, in the robot's own colours, all along the episode: the
    walking robots are followed and never leave the view.

    The viewer plays the episode over and over; from when it has first drawn the robot, the view
    is checked on screenshots taken for twice the episode's length (a slow machine may play it
    slower than real time), saved in ``tmp_path``. A walker leaves a camera that stays where it
    starts within about two seconds."""
    import time

    seconds = 3.0 if name == "ball_balance" else 4.0  # long enough for a walker to leave a fixed camera
    model, trajectory, rrd, blueprint = _lesson_recording(name, tmp_path, seconds)
    colours = _robot_colours(model)
    page, feed = _open_in_rerun_viewer(rerun_web_viewer, rrd, blueprint)
    try:
        panel, counts = None, {(): 0}
        enough = 0.0
        deadline = time.monotonic() + 90  # the WebAssembly viewer loads, connects and draws
        while not (_drawn(panel) and counts[()] >= enough) and time.monotonic() < deadline:
            page.wait_for_timeout(1000)
            panel = _three_d_panel(_screenshot(page))
            enough = 0.003 * panel.shape[0] * panel.shape[1]  # 0.3 % of the view: ~ 700 pixels
            counts = _robot_pixels(panel, colours)
        assert _drawn(panel) and counts[()] >= enough, f"{name}: the robot never showed in the 3-D view ({counts})"
        page.wait_for_timeout(1000)  # the layout settles
        shots = [(0.0, counts, panel)]
        start = time.monotonic()
        while time.monotonic() - start < 2 * trajectory.duration or len(shots) < 4:
            panel = _three_d_panel(_screenshot(page))
            shots.append((time.monotonic() - start, _robot_pixels(panel, colours), panel))
            if shots[-1][1][()] < enough:
                break
    finally:
        page.close()
        feed.disconnect()
    from PIL import Image

    for i, (_, _, panel) in enumerate(shots):
        Image.fromarray(panel.astype(np.uint8)).save(tmp_path / f"{name}_{i}.png")
    h, w, _ = panel.shape
    at, counts, _ = min(shots, key=lambda shot: shot[1][()])
    assert counts[()] >= enough, (
        f"{name}: no robot in the 3-D view {at:.1f} s after it was first drawn: {counts[()]} robot-coloured "
        f"pixels of {h * w} (per colour: {counts}); it walked out of the camera's view"
    )
    at, counts, _ = max(shots, key=lambda shot: shot[1][()])
    assert counts[()] < 0.6 * h * w, f"{name}: the robot fills the view {at:.1f} s after it was first drawn: too close"


def test_rerun_viewer_shows_the_recording_in_the_lessons_layout(browser, tmp_path):
    """The rerun web viewer (the one the notebook widget embeds) opens the lesson's recording in
    its layout: the robot in the 3-D view on the left, the key plots on the right, and not rerun's
    welcome screen (which has neither)."""
    import socket
    import uuid

    import rerun as rr

    from course_lib.lessons.notebook import lesson_blueprint
    from course_lib.viz.rerun_viz import log_episode

    def free_port():
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            return s.getsockname()[1]

    lesson = LESSONS["biped"]
    model, trajectory = _short_episode("biped")
    blueprint = lesson_blueprint(lesson, model, trajectory)
    rrd = log_episode(model, trajectory, tmp_path / "biped.rrd", app_id="biped", blueprint=blueprint)
    rec = rr.RecordingStream("viewer_check", recording_id=str(uuid.uuid4()))
    url = rec.serve_grpc(grpc_port=free_port(), default_blueprint=blueprint)
    rec.log_file_from_path(rrd)
    web_port = free_port()
    rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=url)
    page = browser.new_page(viewport={"width": 1200, "height": 700})
    page.goto(f"http://127.0.0.1:{web_port}/?url={url}")
    legs = plots = 0
    for _ in range(60):  # the viewer's WebAssembly loads, connects and draws: poll for the picture
        page.wait_for_timeout(1000)
        shot = _screenshot(page)
        left, right = shot[60:520, :700], shot[60:520, 730:]
        r, g, b = (left[..., k] for k in range(3))
        legs = int(np.sum((r > 150) & (g > 60) & (g < 140) & (b < 60)))  # the biped's orange legs
        r, g, b = (right[..., k] for k in range(3))
        plots = int(np.sum((g > 150) & (b < 120) & (r < 200)))  # the green and olive series lines
        if legs > 200 and plots > 200:
            break
    page.close()
    rec.disconnect()
    assert legs > 200, "no robot in the rerun viewer's 3-D view (the welcome screen, or an empty view)"
    assert plots > 200, "no plotted series in the rerun viewer"
