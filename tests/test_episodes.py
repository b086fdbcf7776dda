"""The shared episode loop, course_lib.episodes.run_episode."""

import gymnasium as gym
import numpy as np
import pytest

from course_lib.episodes import RECORDABLE, run_episode


class Countdown(gym.Env):
    """Observation: steps left; reward: the action; terminates at 0 unless ``end_by_truncation``."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (1,))
    action_space = gym.spaces.Box(-1.0, 1.0, (1,))

    def __init__(self, length=5, end_by_truncation=False):
        self.length, self.end_by_truncation = length, end_by_truncation

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.left = (options or {}).get("length", self.length)
        self.resets = getattr(self, "resets", 0) + 1
        return np.array([self.left], dtype=np.float32), {"left": self.left}

    def step(self, action):
        self.left -= 1
        done = self.left <= 0
        obs = np.array([self.left], dtype=np.float32)
        return obs, float(action[0]), done and not self.end_by_truncation, done and self.end_by_truncation, {"left": self.left}


def test_seeded_episodes_repeat_exactly():
    env = gym.make("Pendulum-v1")
    act = lambda obs: np.array([np.tanh(obs[2])], dtype=np.float32)  # noqa: E731
    runs = [run_episode(act, env, seed=4, record=RECORDABLE) for _ in range(2)]
    assert runs[0].steps == runs[1].steps == 200 and runs[0].truncated and not runs[0].terminated
    assert runs[0].total_reward == runs[1].total_reward
    assert np.array_equal(runs[0].observations, runs[1].observations) and np.array_equal(runs[0].actions, runs[1].actions)
    assert runs[0].rewards == runs[1].rewards
    other = run_episode(act, env, seed=5)
    assert other.total_reward != runs[0].total_reward


def test_total_is_the_float_sum_in_step_order():
    rewards = [0.1, 0.2, 0.3, 1e-17, -0.6]
    it = iter(rewards)
    ep = run_episode(lambda obs: np.array([next(it)]), Countdown(len(rewards)), record=("reward",))
    total = 0.0
    for r in rewards:
        total += float(r)
    assert ep.total_reward == total and ep.rewards == rewards and ep.steps == len(rewards)


def test_hook_runs_once_per_state_before_the_next_action():
    calls, actions_seen = [], []

    def act(obs):
        actions_seen.append(len(calls))
        return np.array([0.5])

    ep = run_episode(act, Countdown(4), on_step=lambda step, obs, info: calls.append((step, float(obs[0]), info["left"])))
    assert ep.steps == 4
    assert calls == [(0, 4.0, 4), (1, 3.0, 3), (2, 2.0, 2), (3, 1.0, 1), (4, 0.0, 0)]
    assert actions_seen == [1, 2, 3, 4]  # each action after the hook of the state it acts from


def test_records_states_and_steps():
    ep = run_episode(lambda obs: np.array([1.0]), Countdown(3), record=RECORDABLE)
    assert [float(o[0]) for o in ep.observations] == [3.0, 2.0, 1.0, 0.0]
    assert [i["left"] for i in ep.infos] == [3, 2, 1, 0] and ep.info == {"left": 0}
    assert len(ep.actions) == len(ep.rewards) == ep.steps == 3
    nothing = run_episode(lambda obs: np.array([1.0]), Countdown(3))
    assert nothing.observations == nothing.actions == nothing.rewards == nothing.infos == []
    with pytest.raises(ValueError, match="cannot record"):
        run_episode(lambda obs: np.array([1.0]), Countdown(3), record=("qpos",))


def test_terminated_truncated_and_max_steps():
    act = lambda obs: np.array([1.0])  # noqa: E731
    ended = run_episode(act, Countdown(3))
    assert (ended.terminated, ended.truncated, ended.steps) == (True, False, 3)
    cut = run_episode(act, Countdown(3, end_by_truncation=True))
    assert (cut.terminated, cut.truncated, cut.steps) == (False, True, 3)
    capped = run_episode(act, Countdown(10), max_steps=4)
    assert (capped.terminated, capped.truncated, capped.steps, capped.total_reward) == (False, True, 4, 4.0)
    at_the_cap = run_episode(act, Countdown(4), max_steps=4)  # terminating on the last allowed step
    assert (at_the_cap.terminated, at_the_cap.truncated) == (True, False)
    none = run_episode(act, Countdown(3), max_steps=0, record=RECORDABLE)
    assert (none.steps, none.truncated, none.total_reward, len(none.observations)) == (0, True, 0.0, 1)


def test_options_reach_the_reset():
    env = Countdown(3)
    assert run_episode(lambda obs: np.array([1.0]), env, options={"length": 6}).steps == 6
    assert env.resets == 1


def test_the_loop_imports_no_lessons_or_training_code():
    import subprocess
    import sys

    heavy = ("course_lib.lessons", "course_lib.training", "torch")
    code = f"import sys, course_lib.episodes; print(sorted(m for m in sys.modules if m.startswith({heavy!r})))"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() == "[]"
