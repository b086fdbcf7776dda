"""The course's SB3 algorithms: each network's optimiser at its own learning rate, from the
first update on, after SB3's schedule has set its shared rate, and after save and load."""

import gymnasium as gym
import pytest
import torch
from stable_baselines3 import SAC, TD3
from torch import nn

from course_lib.agents import ALGORITHMS, CourseSAC, CourseTD3, build_agent

CONFIG = {
    "agent": {
        "actor_learning_rate": 2e-4,
        "critic_learning_rate": 7e-4,
        "buffer_size": 1000,
        "batch_size": 16,
        "learning_starts": 20,
    },
    "networks": {"actor": [8], "critic": {"joint": [8]}},
}


def _rates(agent) -> tuple[float, float]:
    return agent.actor.optimizer.param_groups[0]["lr"], agent.critic.optimizer.param_groups[0]["lr"]


@pytest.mark.parametrize("algorithm", ["td3", "ddpg", "sac"])
def test_each_network_learns_at_its_own_rate_through_training_and_loading(algorithm, tmp_path):
    agent = build_agent(algorithm, gym.make("Pendulum-v1"), config=CONFIG, seed=0)
    assert isinstance(agent, ALGORITHMS[algorithm]) and _rates(agent) == (2e-4, 7e-4)
    agent.learn(60)  # SB3's _update_learning_rate sets the schedule's rate on every optimiser, then ours
    assert _rates(agent) == (2e-4, 7e-4)
    if algorithm == "sac":  # the entropy coefficient keeps SB3's rate (the config's critic rate)
        assert agent.ent_coef_optimizer.param_groups[0]["lr"] == 7e-4
    agent.save(tmp_path / "agent.zip")
    loaded = ALGORITHMS[algorithm].load(tmp_path / "agent.zip", device="cpu")
    assert _rates(loaded) == (2e-4, 7e-4) and loaded.actor_learning_rate == 2e-4


def test_sb3s_own_classes_read_the_course_agents_and_the_other_way_round(tmp_path):
    agent = build_agent("td3", gym.make("Pendulum-v1"), config=CONFIG, seed=0)
    agent.save(tmp_path / "course.zip")
    assert type(TD3.load(tmp_path / "course.zip", device="cpu")) is TD3
    plain = SAC("MlpPolicy", gym.make("Pendulum-v1"), learning_rate=3e-4)
    plain.save(tmp_path / "plain.zip")
    loaded = CourseSAC.load(tmp_path / "plain.zip", device="cpu")
    assert loaded.actor_learning_rate is None and _rates(loaded) == (3e-4, 3e-4)  # no rates of its own: SB3's shared one


@pytest.mark.parametrize("rate", [0, -1e-3, "fast", float("nan")])
def test_a_rate_that_is_not_positive_is_refused(rate):
    with pytest.raises(ValueError, match="actor learning rate must be a positive number"):
        CourseTD3("MlpPolicy", gym.make("Pendulum-v1"), actor_learning_rate=rate)


class _OwnTrain(nn.Module):
    """A module with a ``train`` of its own, which the policy's switch must call."""

    def __init__(self):
        super().__init__()
        self.calls = 0

    def train(self, mode: bool = True):
        self.calls += 1
        return super().train(mode)


@pytest.mark.parametrize("algorithm", ["td3", "ddpg", "sac"])
def test_the_training_mode_switch_sets_the_flags_sb3s_switch_sets(algorithm):
    config = {**CONFIG, "networks": {"actor": [8], "critic": {"observation": [8], "action": [4], "joint": [8]}}}
    agent = build_agent(algorithm, gym.make("Pendulum-v1"), config=config, seed=0)
    policy, stock = agent.policy, type(agent.policy).__mro__[2]  # TD3Policy / SACPolicy, after the mixin
    assert stock.__module__.startswith("stable_baselines3")
    for mode in (True, False, True):
        for module in policy.modules():  # scramble every flag, targets included
            object.__setattr__(module, "training", not mode)
        stock.set_training_mode(policy, mode)
        expected = [m.training for m in policy.modules()]
        for module in policy.modules():
            object.__setattr__(module, "training", not mode)
        policy.set_training_mode(mode)
        assert [m.training for m in policy.modules()] == expected
        assert policy.training is mode and policy.actor.training is mode and policy.critic.training is mode
    policy.actor.add_module("own", _OwnTrain())
    policy.set_training_mode(False)
    assert policy.actor.own.calls == 1 and not policy.actor.own.training  # SB3's way, through the module's own train


@pytest.mark.parametrize("algorithm", ["td3", "sac"])
def test_the_gradient_threshold_is_a_constructor_argument_that_load_restores(algorithm, tmp_path):
    from course_lib.agents.gradients import _HOOK_ATTR

    config = {**CONFIG, "gradient_threshold": 0.5}
    agent = build_agent(algorithm, gym.make("Pendulum-v1"), config=config, seed=0)
    assert agent.gradient_threshold == 0.5
    for optimiser in (agent.actor.optimizer, agent.critic.optimizer):
        assert getattr(optimiser, _HOOK_ATTR, None) is not None
    agent.save(tmp_path / "agent.zip")
    loaded = ALGORITHMS[algorithm].load(tmp_path / "agent.zip")  # SB3's own load, nothing of the course's after it
    assert loaded.gradient_threshold == 0.5
    for optimiser in (loaded.actor.optimizer, loaded.critic.optimizer):
        assert getattr(optimiser, _HOOK_ATTR, None) is not None
    with torch.no_grad():
        for p in loaded.actor.parameters():
            p.grad = torch.full_like(p, 10.0)
    loaded.actor.optimizer.step()  # the hook clips every gradient to norm 0.5 first
    assert all(float(p.grad.norm()) == pytest.approx(0.5, rel=1e-5) for p in loaded.actor.parameters())
    unclipped = build_agent(algorithm, gym.make("Pendulum-v1"), config={**CONFIG, "gradient_threshold": None}, seed=0)
    assert unclipped.gradient_threshold is None and getattr(unclipped.actor.optimizer, _HOOK_ATTR, None) is None
    with pytest.raises(ValueError, match="gradient threshold must be a positive number"):
        ALGORITHMS[algorithm]("MlpPolicy", gym.make("Pendulum-v1"), gradient_threshold=-1.0)
