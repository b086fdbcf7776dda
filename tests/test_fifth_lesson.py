"""A fifth lesson, added from a fixture with nothing else edited, is picked up everywhere.

The fixture (``tests/data/fifth_lesson``) is what a new lesson brings: a MuJoCo model in its own
folder of ``models/`` (``scene.xml``, ``LICENSE``, ``README.md``), an env module that declares
its id (``course_lib/envs/swing.py``), a lesson module with its ``Lesson`` subclass and record
(``course_lib/lessons/swing.py``, which declares only its own names, bar and env, and takes all
its work from ``Lesson``), a config block for its algorithm (``td3_block.yaml``, added to
``course_lib/configs/td3.yaml``), its notebook and its row of the README's lesson table
(``README_row.md``, added to the table's end). The test lays them into a copy of the
repository (with a copy of ``pretrained/``) and runs, there, in fresh processes: the CLI's
``list``, a short ``train``, ``simulate`` (with the reward-terms figure) and ``evaluate``; a
recorded episode with its ``qpos`` and its 3-D view, written as a static HTML page (the record's
default recorder and trajectory); ``train --publish``, which ships the agent to the copy's
``pretrained/`` with its manifest entry, and then the bar tests (``tests/test_pretrained.py``: the
manifest's and the agent's bar); the README's tests (``tests/test_readme.py``: its row against
its record and manifest entry); the env contract and reward-weight tests; the browser checks of
both 3-D views (meshcat and rerun) of the published agent; the notebook, under nbval in short
mode; and the benchmark's environment table. The README's list of what a fifth lesson touches is
this fixture's list of files and the published agent.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
FIXTURE = ROOT / "tests" / "data" / "fifth_lesson"
#: What the copy holds of the repository, beside the whole of ``pretrained/`` (copied: the new
#: lesson's agent is published into it).
COPIED = ("course_lib", "models", "tests", "benchmarks", "notebooks", "conftest.py", "pyproject.toml", "README.md")


@pytest.fixture(scope="module")
def repo(tmp_path_factory) -> pathlib.Path:
    """A copy of the repository with the fixture's files laid in, and nothing else changed."""
    root = tmp_path_factory.mktemp("course")
    ignore = shutil.ignore_patterns("__pycache__", "*.rrd", "*.html", "runs", "data")
    for name in COPIED:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, root / name, ignore=ignore)
        else:
            shutil.copy2(source, root / name)
    shutil.copytree(ROOT / "pretrained", root / "pretrained")
    for path in (FIXTURE / "course_lib").rglob("*.py"):
        target = root / path.relative_to(FIXTURE)
        assert not target.exists(), f"the fixture must add files, not replace {target.name}"
        shutil.copy2(path, target)
    shutil.copytree(FIXTURE / "models" / "swing", root / "models" / "swing")
    shutil.copy2(FIXTURE / "notebooks" / "05_swing_td3.ipynb.fixture", root / "notebooks" / "05_swing_td3.ipynb")
    with open(root / "course_lib" / "configs" / "td3.yaml", "a") as config:
        config.write((FIXTURE / "td3_block.yaml").read_text())
    from test_readme import with_row

    readme = root / "README.md"
    readme.write_text(with_row(readme.read_text(encoding="utf-8"), (FIXTURE / "README_row.md").read_text(encoding="utf-8")))
    return root


def _run(repo: pathlib.Path, *args: str, short: bool = True, timeout: int = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(repo), "COURSE_TORCH_THREADS": "1", "MPLBACKEND": "Agg"}
    env["COURSE_SHORT"] = "1" if short else "0"
    env.pop("COURSE_PRETRAINED_DIR", None)
    return subprocess.run([sys.executable, *args], cwd=repo, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def published(repo) -> dict:
    """The copy once the new lesson's agent is trained by its recipe and published to the copy's
    ``pretrained/`` (``train --publish``, which short mode refuses: the config's own budget, a
    few seconds); its manifest entry."""
    run_dir = "runs/swing_published"  # not the short train's folder
    train = ("train", "swing", "--seed", "0", "--publish", "--no-progress", "--run-dir", run_dir)
    done = _run(repo, "-m", "course_lib", *train, short=False)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "published swing_td3.zip" in done.stdout, done.stdout[-2000:]
    manifest = json.loads((repo / "pretrained" / "manifest.json").read_text())
    assert (repo / "pretrained" / "swing_td3.zip").is_file() and "swing_td3" in manifest
    assert not (ROOT / "pretrained" / "swing_td3.zip").exists()  # the repository's own folder is untouched
    return manifest["swing_td3"]


def test_the_command_line_lists_trains_simulates_and_evaluates_it(repo):
    listed = _run(repo, "-m", "course_lib", "list")
    assert listed.returncode == 0, listed.stderr
    assert "swing" in listed.stdout and "ball_balance" in listed.stdout
    trained = _run(repo, "-m", "course_lib", "train", "swing", "--seed", "0", "--no-progress")
    assert trained.returncode == 0, trained.stderr[-2000:]
    agent = repo / "runs" / "swing_td3_seed0" / "final.zip"
    assert agent.is_file()
    figure = repo / "swing.png"
    simulated = _run(repo, "-m", "course_lib", "simulate", "swing", "--agent", str(agent), "--plot", str(figure))
    assert simulated.returncode == 0, simulated.stderr[-2000:]
    assert '"return"' in simulated.stdout and figure.stat().st_size > 0  # the reward-terms figure of the default
    evaluated = _run(repo, "-m", "course_lib", "evaluate", "swing", "--agent", str(agent))
    assert evaluated.returncode in (0, 1), evaluated.stderr[-2000:]  # 1: the short-trained agent fails the bar
    assert "bar: mean greedy return >= -0.5 over 3 random pushes" in evaluated.stdout


#: Run in the copy: one episode of the swing lesson recorded for the 3-D view by its record's
#: defaults, its trajectory and the view written to ``sys.argv[1]``; prints what the test checks.
RECORD_AND_VIEW = """
import json, sys
import numpy as np
from course_lib import LESSONS
from course_lib.lessons import Lesson

class Brake:  # a damping torque: no trained agent needed
    def predict(self, obs, deterministic=True):
        return np.clip(-0.5 * obs[2:3], -1.0, 1.0).astype(np.float32), None

lesson = LESSONS["swing"]
env = lesson.make_env()
model = env.unwrapped.model
run, trajectory = lesson.recording(Brake(), env, seed=0)
shown = lesson.show_3d(model, trajectory, html_path=sys.argv[1])
print(json.dumps({
    "type": [type(lesson).__name__, isinstance(lesson, Lesson)],
    "defaults": [getattr(type(lesson), w) is getattr(Lesson, w) for w in ("simulate", "trajectory_of", "check", "plot_run")],
    "nq": model.nq,
    "steps": run["steps"],
    "qpos": list(run["qpos"].shape),
    "trajectory_qpos": list(trajectory.qpos.shape),
    "same_qpos": bool(np.array_equal(trajectory.qpos, run["qpos"])),
    "same_times": bool(np.array_equal(trajectory.times, run["t"])),
    "angle_error": float(np.max(np.abs(np.cos(run["qpos"][:, 0]) - run["cos_angle"]))),
    "moves": float(np.ptp(run["qpos"][:, 0])),
    "series": sorted(trajectory.series),
    "shown": shown is not None and "<iframe srcdoc=" in shown.data,
}))
"""


def test_its_episode_is_recorded_with_qpos_and_viewed_in_3d(repo, tmp_path):
    page = tmp_path / "swing.html"
    done = _run(repo, "-c", RECORD_AND_VIEW, str(page))
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out["type"] == ["SwingLesson", True]  # the lesson's own subclass, declared in its module
    assert out["defaults"] == [True] * 4  # it overrides none: the course's recorder, trajectory, check and figure
    steps = out["steps"]
    assert steps == 100 and out["nq"] == 1  # the fixture env's time limit, one hinge
    assert out["qpos"] == out["trajectory_qpos"] == [steps + 1, 1] and out["same_qpos"] and out["same_times"]
    assert out["angle_error"] < 1e-6 and out["moves"] > 0.01  # the states' qpos: the rod's angle, swinging
    series = {"obs/cos_angle", "obs/sin_angle", "obs/angular_velocity", "action/torque"}
    assert out["series"] == sorted(series | {"reward/still", "reward/control", "reward/total"})
    html = page.read_text(encoding="utf-8")
    assert out["shown"] and page.stat().st_size > 100_000 and "<html" in html and "MeshCat.Viewer" in html


def test_the_bar_tests_take_its_published_agent(repo, published):
    """Published by ``train --publish``, the agent is the bar tests' as every lesson's is: its
    manifest entry and its bar on the tests' own resets (``tests/test_pretrained.py``, run in the
    copy on the new lesson's cases)."""
    assert published["command"].startswith("python -m course_lib train swing --seed 0") and published["evaluation"]["passed"]
    select = "swing or test_published_lessons_match_the_manifest"
    done = _run(repo, "-m", "pytest", "-v", "-p", "no:cacheprovider", "tests/test_pretrained.py", "-k", select)
    assert done.returncode == 0, done.stdout[-3000:]
    ran = {line.split(" ")[0].split("::")[-1] for line in done.stdout.splitlines() if " PASSED" in line}
    assert ran == {"test_published_lessons_match_the_manifest", "test_pretrained_agent_meets_its_bar[swing]"}, done.stdout[-2000:]
    assert "2 passed" in done.stdout.strip().splitlines()[-1], done.stdout[-500:]
    left = _run(repo, "-c", ZERO_TORQUE_REPORT)  # the same bar fails a rod left to swing
    assert left.returncode == 0, left.stderr[-2000:]
    report = json.loads(left.stdout)
    assert report["passed"] is False and report["mean_return"] < -1.0, report


#: Run in the copy: the swing lesson's bar (the bar tests' resets) for an agent that gives no torque.
ZERO_TORQUE_REPORT = """
import json
import numpy as np
from course_lib import LESSONS

class NoTorque:
    def predict(self, obs, deterministic=True):
        return np.zeros(1, np.float32), None

report = LESSONS["swing"].evaluate(NoTorque(), seed=900_000)
print(json.dumps({"passed": bool(report["passed"]), "mean_return": float(report["mean_return"])}))
"""


def test_the_readme_tests_take_its_row(repo, published):
    """The new lesson's row of the README's lesson table is checked as every lesson's is, against
    its record and, once its agent is published, its manifest entry (``tests/test_readme.py``,
    run in the copy)."""
    done = _run(repo, "-m", "pytest", "-v", "-p", "no:cacheprovider", "tests/test_readme.py")
    assert done.returncode == 0, done.stdout[-3000:]
    ran = {line.split(" ")[0].split("::")[-1] for line in done.stdout.splitlines() if " PASSED" in line}
    swing = {"test_its_row_is_its_record[swing]", "test_its_measured_cell_is_the_manifests[swing]"}
    assert swing | {"test_the_table_has_a_row_for_each_lesson_and_no_other"} <= ran, done.stdout[-2000:]


def test_the_env_contract_tests_take_it(repo):
    done = _run(repo, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_env_contract.py", "-k", "Swing")
    assert done.returncode == 0, done.stdout[-3000:]
    passed = int(done.stdout.strip().splitlines()[-1].split(" passed")[0].split()[-1])
    tank = _run(
        repo,
        "-m",
        "pytest",
        "-q",
        "-p",
        "no:cacheprovider",
        "--collect-only",
        "tests/test_env_contract.py",
        "-k",
        "BipedWalk and not fall_penalty",
    )
    collected = sum(1 for line in tank.stdout.splitlines() if "::" in line)
    assert passed == collected > 10, done.stdout[-500:]  # every contract test the biped takes, on the new env


def test_the_reward_weight_tests_take_it(repo):
    """The whole of ``tests/test_env_reward_weights.py`` passes with the new env registered, and
    its generic checks run on it: its keywords, defaults and docstring, and each weight's term."""
    done = _run(repo, "-m", "pytest", "-v", "-p", "no:cacheprovider", "tests/test_env_reward_weights.py")
    assert done.returncode == 0, done.stdout[-3000:]
    ran = {line.split(" ")[0].split("::")[-1] for line in done.stdout.splitlines() if " PASSED" in line and "Swing" in line}
    assert ran == {
        "test_every_env_lists_its_reward_keywords[course_lib/Swing-v0]",
        "test_defaults_are_the_class_constants_and_documented[course_lib/Swing-v0]",
        "test_changing_a_weight_changes_one_term_only[Swing-v0-still_weight]",
        "test_changing_a_weight_changes_one_term_only[Swing-v0-control_weight]",
    }, done.stdout[-2000:]


def test_the_browser_checks_of_the_3d_views_take_it(repo, published):
    """The browser checks of both 3-D views (headless Chromium) run on the new lesson too, an
    episode of its published agent: the meshcat view with its robot drawn, framed, in the first
    frame, and rerun's viewer showing the robot as the episode plays. Skipped, as those tests
    are, without a Chromium."""
    from test_browser_views import CHROMIUM

    if CHROMIUM is None:
        pytest.skip("no Chromium on this machine (the browser checks need Debian's chromium, as .ci/run installs)")
    done = _run(repo, "-m", "pytest", "-v", "-p", "no:cacheprovider", "tests/test_browser_views.py", "-k", "swing")
    assert done.returncode == 0, done.stdout[-3000:]
    ran = {line.split(" ")[0].split("::")[-1].split("[")[0] for line in done.stdout.splitlines() if " PASSED" in line}
    assert ran == {
        "test_meshcat_html_opens_framed_on_the_robot_at_its_first_frame",
        "test_rerun_viewer_shows_the_robot_as_the_episode_plays",
    }
    assert " 2 passed" in done.stdout.strip().splitlines()[-1], done.stdout[-500:]


def test_its_notebook_runs_in_short_mode(repo):
    """The new lesson's notebook runs as the course's do, under nbval in short mode."""
    notebook = json.loads((repo / "notebooks" / "05_swing_td3.ipynb").read_text())
    cells = sum(cell["cell_type"] == "code" for cell in notebook["cells"])
    done = _run(repo, "-m", "pytest", "-q", "-p", "no:cacheprovider", "notebooks/05_swing_td3.ipynb")
    assert done.returncode == 0, done.stdout[-3000:]
    assert done.stdout.strip().splitlines()[-1].startswith(f"{cells} passed"), done.stdout[-500:]


def test_the_benchmark_measures_its_env(repo):
    report = repo / "bench.md"
    done = _run(repo, "benchmarks/bench.py", "--env-only", "--quick", "--lessons", "swing", "--output", str(report), timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "swing" in report.read_text()
