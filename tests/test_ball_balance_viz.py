"""Lesson 1's recordings and figures: record_episode -> Trajectory -> meshcat / rerun, the plots,
and the random-stream helpers. Short episodes only; nothing starts a browser or a viewer server."""

from __future__ import annotations

import random

import gymnasium as gym
import matplotlib
import mujoco
import numpy as np
import pytest
import torch
from matplotlib.patches import Circle, Rectangle

import course_lib  # noqa: F401  (registers the envs)
from course_lib.lessons import ball_balance as bb
from course_lib.lessons import ball_balance_figures, common
from course_lib.viz import plots
from course_lib.viz.meshcat_viz import MeshcatScene
from course_lib.viz.rerun_viz import log_episode, read_rrd

matplotlib.use("Agg")
pytestmark = [
    pytest.mark.filterwarnings("ignore::DeprecationWarning:zmq.*"),
    pytest.mark.filterwarnings("ignore::DeprecationWarning:meshcat.*"),
]

START = (0.05, 0.0)
MOVING_BODIES = ("spherical_wrist_2_link", "bracelet_link", "plate", "ball")


class ZeroPolicy:
    """Anything with SB3's ``predict``: here, no torque at all."""

    def predict(self, obs, deterministic=True):
        return np.zeros(2, dtype=np.float32), None


@pytest.fixture(scope="module")
def env():
    e = gym.make(bb.BALL_BALANCE.env_id)
    yield e
    e.close()


@pytest.fixture(scope="module")
def recorded(env):
    return bb.record_episode(ZeroPolicy(), env=env, seed=0, ball_position=START)


def expected_series() -> set[str]:
    names = {f"obs/{n}" for n in bb.OBSERVATION_NAMES} | {"action/tau6", "action/tau7"}
    names |= {"reward/ball_reward", "reward/plate_penalty", "reward/control_penalty", "reward/total"}
    return names | {"plate/roll", "plate/pitch", "plate/yaw", "ball/x", "ball/y"}


# ----------------------------------------------------------------------------------------------
# record_episode / trajectory_of
# ----------------------------------------------------------------------------------------------


def test_observation_names_follow_the_env_table():
    assert len(bb.OBSERVATION_NAMES) == 22 == len(set(bb.OBSERVATION_NAMES))
    assert bb.OBSERVATION_NAMES[6:8] == ("ball_x", "ball_y") and bb.OBSERVATION_NAMES[20:] == ("ball_radius", "ball_mass")


def test_record_episode_lengths_and_series(env, recorded):
    run, traj = recorded
    steps = run["steps"]
    assert 0 < steps < 1000 and len(traj) == steps + 1
    assert traj.qpos.shape == (steps + 1, env.unwrapped.model.nq)
    np.testing.assert_allclose(traj.times, run["t"])
    assert set(traj.series) == expected_series()
    assert all(len(values) == steps + 1 for values in traj.series.values())
    for i, name in enumerate(bb.OBSERVATION_NAMES):
        np.testing.assert_allclose(traj.series[f"obs/{name}"], run["obs"][:, i], rtol=1e-6)
    # what step k did sits on row k + 1 (with the state it led to); row 0 has nothing yet
    for name in ("action/tau6", "reward/ball_reward", "reward/total"):
        assert np.isnan(traj.series[name][0])
    np.testing.assert_allclose(traj.series["action/tau7"][1:], run["action"][:, 1])
    np.testing.assert_allclose(traj.series["reward/total"][1:], run["reward"])
    np.testing.assert_allclose(traj.series["reward/plate_penalty"][1:], run["plate_penalty"])
    # the recorded terms are the env's signed ones and sum to the reward; the formula's magnitudes sit beside them
    assert bb.REWARD_TERMS == bb.BALL_BALANCE.reward_terms == env.unwrapped.REWARD_TERMS
    terms = sum(traj.series[f"reward/{term}"][1:] for term in bb.REWARD_TERMS)
    np.testing.assert_allclose(terms, traj.series["reward/total"][1:], rtol=0, atol=1e-9)
    np.testing.assert_allclose(run["R_ball"], run["ball_reward"], rtol=0, atol=0)
    np.testing.assert_allclose(run["R_plate"], -run["plate_penalty"], rtol=0, atol=0)
    np.testing.assert_allclose(run["R_control"], -run["control_penalty"], rtol=0, atol=0)


def test_ball_path_is_the_ball_in_the_world(env, recorded):
    run, traj = recorded
    path = traj.paths["ball"]
    assert path.shape == (len(traj), 3)
    u = env.unwrapped
    final = mujoco.MjData(u.model)  # the env is left at the last step; pose the ball from its qpos
    final.qpos[:] = u.data.qpos
    mujoco.mj_kinematics(u.model, final)
    np.testing.assert_allclose(path[-1], final.xpos[u._ball], atol=1e-12)
    env.reset(seed=0, options={"ball_position": START})  # the same reset: the ball at rest on the plate
    np.testing.assert_allclose(path[0], u.data.xpos[u._ball], atol=1e-12)
    top, rot = u.plate_frame()
    np.testing.assert_allclose(rot.T @ (path[0] - top), [*START, u.ball_radius], atol=1e-9)


def test_record_episode_with_an_untrained_sac_agent():
    from course_lib.agents import build_agent

    e = gym.make(bb.BALL_BALANCE.env_id)
    agent = build_agent("sac", e, seed=0)
    run, traj = bb.record_episode(agent, env=e, seed=1, ball_position=START)
    assert len(traj) == run["steps"] + 1 == len(run["qpos"])
    np.testing.assert_allclose(run["ball_xy"][0], START, atol=1e-6)
    e.close()


def test_trajectory_of_needs_qpos(env):
    run = bb.simulate(ZeroPolicy(), env=env, seed=0, ball_position=START)
    with pytest.raises(ValueError, match="record_qpos"):
        bb.trajectory_of(run, env.unwrapped.model)


# ----------------------------------------------------------------------------------------------
# meshcat and rerun on the Kinova model
# ----------------------------------------------------------------------------------------------


def test_meshcat_html_of_the_kinova_episode(tmp_path, env, recorded):
    _, traj = recorded
    scene = MeshcatScene(env.unwrapped.model)
    scene.replay(traj)
    path = scene.to_html(tmp_path / "ball_balance.html")
    html = path.read_text(encoding="utf-8")
    assert path.stat().st_size > 100_000 and "<html" in html and "MeshCat.Viewer" in html
    assert any(p.endswith("/plate/plate") for p in scene.objects) and any(p.endswith("/ball/ball") for p in scene.objects)
    assert scene.animation is not None
    assert scene._vis is None  # no server was started


def test_show_3d_embeds_static_html_and_writes_the_file(tmp_path, env, recorded, capsys):
    _, traj = recorded
    shown = bb.show_3d(env.unwrapped.model, traj, html_path=tmp_path / "scene.html")
    assert shown is not None and "<iframe srcdoc=" in shown.data and "MeshCat.Viewer" in shown.data
    assert (tmp_path / "scene.html").stat().st_size > 100_000
    assert "scene.html" in capsys.readouterr().out


def test_rerun_recording_of_the_kinova_episode(tmp_path, env, recorded):
    _, traj = recorded
    path = log_episode(env.unwrapped.model, traj, tmp_path / "ball_balance.rrd", app_id="test_ball_balance")
    assert path.is_file() and path.stat().st_size > 10_000
    entities = read_rrd(path)
    for body in MOVING_BODIES:
        assert "Transform3D:translation" in entities[f"world/bodies/{body}"]
        assert "Transform3D:quaternion" in entities[f"world/bodies/{body}"]
    assert "LineStrips3D:strips" in entities["world/paths/ball"]
    assert "Points3D:positions" in entities["world/paths/ball/current"]
    for name in expected_series():
        assert "Scalars:scalars" in entities[name], name


# ----------------------------------------------------------------------------------------------
# Figures
# ----------------------------------------------------------------------------------------------


def by_gid(ax, gid):
    return [a for a in [*ax.lines, *ax.patches] if a.get_gid() == gid]


def test_plot_ball_path(env, recorded):
    run, _ = recorded
    h = env.unwrapped.plate_half_size
    fig = ball_balance_figures.plot_ball_path(run, h)
    ax = fig.axes[0]
    (plate,) = by_gid(ax, "plate")
    assert isinstance(plate, Rectangle) and plate.get_width() == pytest.approx(200 * h)  # cm
    (target,) = by_gid(ax, "target")
    assert isinstance(target, Circle) and target.get_radius() == pytest.approx(1.0)  # 1 cm
    (path,) = by_gid(ax, "path")
    np.testing.assert_allclose(path.get_xydata(), 100 * run["ball_xy"])
    (start,), (end,) = by_gid(ax, "start"), by_gid(ax, "end")
    np.testing.assert_allclose(start.get_xydata()[0], 100 * np.asarray(START), atol=1e-4)
    np.testing.assert_allclose(end.get_xydata()[0], 100 * run["ball_xy"][-1])
    fig2 = ball_balance_figures.plot_ball_path({"a": run, "b": run}, h)
    assert len(by_gid(fig2.axes[0], "path")) == 2
    matplotlib.pyplot.close("all")


def test_plot_reward_terms(recorded):
    run, _ = recorded
    fig = ball_balance_figures.plot_reward_terms(run)
    top, bottom = fig.axes
    for ax in (top, bottom):  # the signed terms and the reward, the bottom zoomed in on the penalties
        lines = {line.get_gid(): line for line in ax.lines if line.get_gid()}
        assert set(lines) == {*bb.REWARD_TERMS, "reward"}
        assert all(len(line.get_xdata()) == run["steps"] for line in lines.values())
        drawn = sum(np.asarray(lines[term].get_ydata()) for term in bb.REWARD_TERMS)
        np.testing.assert_allclose(drawn, lines["reward"].get_ydata(), rtol=0, atol=1e-9)
        np.testing.assert_allclose(lines["control_penalty"].get_ydata(), -run["R_control"])
    labels = {line.get_gid(): line.get_label() for line in top.lines if line.get_gid() in bb.REWARD_TERMS}
    assert all(labels[term].startswith(term) for term in bb.REWARD_TERMS)
    assert bottom.get_ylim()[1] < 0.5 < top.get_ylim()[1]
    matplotlib.pyplot.close("all")


def test_plot_joint_signals(recorded):
    run, _ = recorded
    fig = ball_balance_figures.plot_joint_signals(run)
    angles, torques = fig.axes
    assert len(angles.lines) == 2 and len(torques.lines) == 2
    q6 = np.degrees(np.arctan2(run["obs"][:, 0], run["obs"][:, 1]))
    np.testing.assert_allclose(angles.lines[0].get_ydata(), q6, rtol=1e-6)
    matplotlib.pyplot.close("all")


def test_plot_drop_test():
    result = bb.drop_test(height=0.1, duration=0.5)
    fig = ball_balance_figures.plot_drop_test(result)
    ax = fig.axes[0]
    (gap,) = by_gid(ax, "gap")
    assert len(gap.get_xdata()) == len(result["t"])
    (expected,) = by_gid(ax, "expected")
    assert expected.get_ydata()[0] == pytest.approx(100 * 0.1 * 0.89**2)
    assert len(by_gid(ax, "measured")) == (result["ratio"] is not None)
    matplotlib.pyplot.close("all")


def test_plot_losses():
    from course_lib.training import TrainingResult

    result = TrainingResult(window=2)
    for k, (actor, critic) in enumerate([(np.nan, np.nan), (-1.0, 5.0), (-2.0, 0.5), (-3.0, 0.01)]):
        result.add_episode(10.0 * k, 100, 100 * (k + 1), actor, critic)
    fig = plots.plot_losses(result)
    top, bottom = fig.axes
    np.testing.assert_array_equal(top.lines[0].get_ydata()[1:], [-1.0, -2.0, -3.0])
    assert bottom.get_yscale() == "log" and len(bottom.lines[0].get_xdata()) == 4
    matplotlib.pyplot.close("all")


# ----------------------------------------------------------------------------------------------
# Random streams
# ----------------------------------------------------------------------------------------------


def draw() -> tuple:
    return random.random(), float(np.random.rand()), float(torch.rand(1))


def seed_all(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def test_fix_and_restore_random_streams():
    seed_all(123)
    first, would_be_next = draw(), draw()  # what an undisturbed stream gives
    seed_all(123)
    assert draw() == first
    state = common.fix_random_streams(0)
    fixed = draw()
    common.fix_random_streams(0)
    assert draw() == fixed  # fixing makes the draws repeat
    common.restore_random_streams(state)
    assert draw() == would_be_next  # and restoring continues where the streams were
    assert fixed != would_be_next
