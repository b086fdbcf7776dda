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
    lesson = LESSONS[name]
    helpers = lesson.helpers
    env = helpers.make_env()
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
