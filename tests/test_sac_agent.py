"""The ball-balance SAC agent has the seed's networks and options."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import course_lib  # noqa: F401
from course_lib.agents import build_agent, load_config
from course_lib.agents.networks import SoftplusLogStd
from course_lib.training import TrainingOptions, train

ENV_ID = "course_lib/KinovaBallBalance-v0"


@pytest.fixture(scope="module")
def agent():
    return build_agent("sac", gym.make(ENV_ID), seed=0, learning_starts=50, batch_size=32)


def count(module):
    return sum(p.numel() for p in module.parameters())


def test_network_shapes_match_the_original(agent):
    actor, critic = agent.policy.actor, agent.policy.critic
    assert count(critic.qf0) == 13_569 and count(critic.qf1) == 13_569  # "13.5k"
    assert count(actor) == 13_476  # "13.4k": trunk 128-64, mean head 32, std head
    assert [m.out_features for m in actor.latent_pi if isinstance(m, th.nn.Linear)] == [128, 64]
    assert [m.out_features for m in actor.mu if isinstance(m, th.nn.Linear)] == [32, 2]
    assert isinstance(actor.log_std, SoftplusLogStd)
    assert not th.equal(critic.qf0[0].weight, critic.qf1[0].weight)  # initialised differently


def test_std_head_is_a_softplus(agent):
    head = agent.policy.actor.log_std
    z = th.linspace(-5, 5, 11).reshape(-1, 1).repeat(1, 64)
    assert head.relu  # the original's Linear -> ReLU -> softplus
    with th.no_grad():
        std = head(z).exp()
        expected = th.nn.functional.softplus(th.relu(head.linear(z))) + head.eps
    th.testing.assert_close(std, expected)
    assert bool((std >= np.log(2.0)).all())  # the ReLU keeps the std at or above ln 2


def test_options(agent):
    cfg = load_config("sac", ENV_ID)
    assert cfg["agent"]["batch_size"] == 300 and cfg["agent"]["learning_starts"] == 1000
    assert agent.buffer_size == 1_000_000 and agent.gamma == 0.99
    assert cfg["training"]["stop_training_value"] == 700 and cfg["evaluator"]["num_episodes"] == 5


def test_separate_learning_rates_survive_updates(agent):
    opts = TrainingOptions(max_episodes=3, max_steps_per_episode=60, stop_training_criteria="None")
    result = train(agent, options=opts, progress_bar=False)
    assert result.total_steps > 50 and np.isfinite(result.critic_losses[-1])  # updates ran (learning_starts=50)
    assert [g["lr"] for g in agent.policy.actor.optimizer.param_groups] == [1e-4]
    assert [g["lr"] for g in agent.policy.critic.optimizer.param_groups] == [5e-4]
    action, _ = agent.predict(np.zeros(22, dtype=np.float32), deterministic=True)
    assert action.shape == (2,) and np.all(np.abs(action) <= 1)


def test_short_mode_caps_long_episodes(monkeypatch):
    monkeypatch.setenv("COURSE_SHORT", "1")
    agent = build_agent("sac", gym.make(ENV_ID), seed=0)
    cfg = load_config("sac", ENV_ID)
    from course_lib.training import Evaluator

    options, evaluator = TrainingOptions.from_dict(cfg["training"]), Evaluator.from_dict(cfg["evaluator"])
    result = train(agent, options=options, evaluator=evaluator, progress_bar=False)
    # about 300 steps: training stops at the first episode end past 300, episodes last <= 300 steps
    assert 300 <= result.total_steps < 600 and max(result.episode_steps) <= 300
    assert "step budget" in result.stop_reason
    assert len(result.evaluation_statistics) == 1 and len(result.evaluation_returns[0]) == 1


def test_the_robust_agent_sees_the_ball_scaled(tmp_path):
    from course_lib.agents.networks import ScaledObservation
    from course_lib.lessons import LESSONS

    lesson = LESSONS["ball_balance_robust"]
    cfg = lesson.load_config()
    assert lesson.config_key == "ball_balance_robust" and LESSONS["ball_balance"].config_key == ENV_ID
    assert cfg == load_config("sac", "ball_balance_robust") and LESSONS["ball_balance"].load_config() == load_config(
        "sac", ENV_ID
    )
    assert cfg["agent"] == load_config("sac", ENV_ID)["agent"]  # the same SAC, another input scaling
    agent = build_agent("sac", lesson.make_env(), config=cfg, seed=0)
    for net in (agent.policy.actor, agent.policy.critic, agent.policy.critic_target):
        assert isinstance(net.features_extractor, ScaledObservation)
    obs = np.zeros((1, 22), dtype=np.float32)
    obs[0, 18:] = (0.5, -0.5, 0.025, 0.0054)  # previous torques, a 25 mm ball of twice the mass
    seen = agent.policy.actor.features_extractor(th.as_tensor(obs))[0].numpy()
    np.testing.assert_allclose(seen[18:], [0.5, -0.5, 1.25, 2.0], rtol=1e-6)  # radius / 20 mm, mass / 2.7 g
    assert count(agent.policy.actor.features_extractor) == 0  # fixed, not learned
    agent.save(tmp_path / "robust.zip")  # the divisors travel with the saved agent
    loaded = type(agent).load(tmp_path / "robust.zip", device="cpu")
    assert loaded.policy.actor.features_extractor.divisors == {20: 0.02, 21: 0.0027}
    np.testing.assert_array_equal(loaded.predict(obs[0], deterministic=True)[0], agent.predict(obs[0], deterministic=True)[0])


@pytest.mark.parametrize(("divisors", "message"), [({22: 1.0}, "outside"), ({3: 0.0}, "positive")])
def test_bad_observation_divisors_are_refused(divisors, message):
    from course_lib.agents.networks import ScaledObservation

    with pytest.raises(ValueError, match=message):
        ScaledObservation(gym.make(ENV_ID).observation_space, divisors)
