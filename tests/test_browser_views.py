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


def _short_episode(name: str):
    """A few seconds of the lesson's robot under a simple controller, as a viewer trajectory."""
    from course_lib.lessons import ball_balance, biped, quadruped

    lesson = LESSONS[name]
    helpers = {"ball_balance": ball_balance, "quadruped": quadruped, "biped": biped}[name]
    env = lesson.make_env()
    if name == "ball_balance":
        agent = course_lib.load_pretrained(lesson.pretrained)
    elif name == "quadruped":
        agent = helpers.StandingController(env)
    else:
        agent = course_lib.load_pretrained(lesson.pretrained)
    run = helpers.simulate(agent, env=env, seed=0, record_qpos=True)
    return env.unwrapped.model, helpers.trajectory_of(run, env.unwrapped.model)


@pytest.mark.parametrize("name", ["ball_balance", "quadruped", "biped"])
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
