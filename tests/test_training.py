"""Training vocabulary on SB3: options, stop criteria, evaluator, logger, checkpoints, resume."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import course_lib  # noqa: F401
from course_lib.agents import build_agent, clip_each_parameter, describe, load_config
from course_lib.agents.networks import PathQNetwork
from course_lib.training import Evaluator, TrainingOptions, TrainingResult, train

ENV_ID = "course_lib/WaterTank-v0"


def small_agent(seed=0, **overrides):
    env = gym.make(ENV_ID)
    overrides.setdefault("learning_starts", 1000)  # no updates unless a test asks for them: fast
    overrides.setdefault("batch_size", 32)
    return build_agent("td3", env, seed=seed, **overrides)


@pytest.fixture(autouse=True)
def full_mode(monkeypatch):
    monkeypatch.delenv("COURSE_SHORT", raising=False)


# ----------------------------------------------------------------------------- networks
def test_seed_network_sizes():
    agent = small_agent()
    critic = agent.policy.critic
    assert isinstance(critic.qf0, PathQNetwork) and isinstance(critic.qf1, PathQNetwork)
    count = lambda m: sum(p.numel() for p in m.parameters())  # noqa: E731
    assert count(critic.qf0) == 6 * 128 + 128 + 8 * 1 + 8 + 136 * 128 + 128 + 129  # 18,577: "18.5k"
    assert count(agent.policy.actor) == 17_537  # "17.5k"
    assert "18,577" in describe(critic.qf0)
    # the two critics start from different weights
    assert not th.equal(critic.qf0.trunk[1].weight, critic.qf1.trunk[1].weight)


def test_glorot_init_draws_the_toolbox_layers():
    """``networks.init: glorot`` (the water tank's): every linear layer of the actor and both
    critics has zero biases and weights inside the Glorot bound, spread over it; the targets
    start equal to them; the same seed draws the same networks; another name is refused."""
    assert load_config("td3", ENV_ID)["networks"]["init"] == "glorot"
    agent = small_agent()
    layers = [m for net in (agent.actor, *agent.critic.q_networks) for m in net.modules() if isinstance(m, th.nn.Linear)]
    assert len(layers) == 3 + 2 * 4
    for layer in layers:
        fan_out, fan_in = layer.weight.shape
        bound = math.sqrt(6.0 / (fan_in + fan_out))
        assert th.all(layer.bias == 0)
        assert layer.weight.abs().max() <= bound and layer.weight.abs().max() > 0.5 * bound
    for online, target in ((agent.actor, agent.actor_target), (agent.critic, agent.critic_target)):
        assert all(th.equal(a, b) for a, b in zip(online.state_dict().values(), target.state_dict().values(), strict=True))
    again = small_agent()
    assert all(
        th.equal(a, b) for a, b in zip(agent.policy.state_dict().values(), again.policy.state_dict().values(), strict=True)
    )
    config = load_config("td3", ENV_ID)
    config["networks"]["init"] = "he"
    with pytest.raises(ValueError, match="networks.init must be 'torch'"):
        build_agent("td3", gym.make(ENV_ID), config=config)


def test_seed_options():
    agent = small_agent()
    cfg = load_config("td3", ENV_ID)
    assert agent.gamma == 0.99 and agent.buffer_size == 1_000_000 and cfg["agent"]["batch_size"] == 256
    assert agent.learning_rate == 1e-3
    np.testing.assert_allclose(agent.action_noise._sigma, [0.5 / 2.5])  # 0.5 V on a 0-5 V range


def test_unknown_algorithm_and_config():
    env = gym.make(ENV_ID)
    with pytest.raises(ValueError, match="algorithm"):
        build_agent("ppo2", env)
    with pytest.raises(KeyError, match="no entry"):
        load_config("td3", "course_lib/Nope-v0")


# ----------------------------------------------------------------------------- gradient threshold
def test_clip_each_parameter_is_per_parameter():
    a = th.nn.Parameter(th.zeros(3))
    b = th.nn.Parameter(th.zeros(2))
    a.grad = th.tensor([3.0, 4.0, 0.0])  # norm 5 -> clipped to 1
    b.grad = th.tensor([0.3, 0.4])  # norm 0.5 -> untouched
    clip_each_parameter([a, b], 1.0)
    assert th.linalg.vector_norm(a.grad).item() == pytest.approx(1.0)
    np.testing.assert_allclose(a.grad.numpy(), [0.6, 0.8, 0.0], rtol=1e-6)
    np.testing.assert_allclose(b.grad.numpy(), [0.3, 0.4])


def test_clip_each_parameter_equals_the_per_tensor_rule_exactly():
    """The batched clip gives, bit for bit, the per-tensor rule g * (t / (||g|| + 1e-12)) where
    ||g|| > t, on gradients of a biped-sized actor at scales below, around and above t; a
    missing gradient is skipped."""
    gen = th.Generator().manual_seed(0)
    shapes = [(400, 44), (400,), (300, 400), (300,), (10, 300), (10,)]
    for scale in (0.001, 0.05, 0.3, 3.0):
        grads = [th.randn(s, generator=gen) * scale * float(th.rand((), generator=gen) * 3) for s in shapes]
        params = [th.nn.Parameter(th.zeros(s)) for s in shapes]
        for p, g in zip(params, grads, strict=False):
            p.grad = g.clone()
        params.append(th.nn.Parameter(th.zeros(2)))  # no gradient
        clip_each_parameter(params, 1.0)
        for p, g in zip(params, grads, strict=False):
            norm = th.linalg.vector_norm(g)
            expected = g * (1.0 / (norm + 1e-12)) if norm > 1.0 else g
            assert th.equal(p.grad, expected)
        assert params[-1].grad is None


def test_threshold_applies_inside_optimizer_steps():
    agent = small_agent()
    opt = agent.policy.critic.optimizer
    seen = []
    params = [p for g in opt.param_groups for p in g["params"]]
    for p in params:
        p.grad = th.full_like(p, 10.0)  # norms far above 1
    # a post-hook sees the gradients the step used
    handle = opt.register_step_post_hook(lambda o, a, k: seen.extend(th.linalg.vector_norm(p.grad).item() for p in params))
    opt.step()
    handle.remove()
    assert max(seen) == pytest.approx(1.0, rel=1e-5)
    agent.set_gradient_threshold(None)  # removable
    for p in params:
        p.grad = th.full_like(p, 10.0)
    opt.step()
    assert max(th.linalg.vector_norm(p.grad).item() for p in params) > 1.0
    assert agent.gradient_threshold is None  # what save keeps
    with pytest.raises(ValueError, match="positive"):
        agent.set_gradient_threshold(-1.0)


# ----------------------------------------------------------------------------- options
def test_option_validation():
    with pytest.raises(ValueError, match="stop_training_criteria"):
        TrainingOptions(stop_training_criteria="BestReward")
    with pytest.raises(ValueError, match="max_episodes"):
        TrainingOptions(max_episodes=0)
    with pytest.raises(ValueError, match="Unknown training options"):
        TrainingOptions.from_dict({"max_epsiodes": 3})
    with pytest.raises(ValueError, match="statistic"):
        Evaluator(statistic="mode")
    assert TrainingOptions(stop_training_criteria="episodecount").stop_training_criteria == "EpisodeCount"


@pytest.mark.parametrize(
    "criterion,value,expect_episodes",
    [
        ("EpisodeCount", 3, 3),
        ("GlobalStepCount", 250, 3),
        ("EpisodeReward", -math.inf, 1),
        ("AverageSteps", 100, 1),
        ("None", 0, 4),
    ],
)
def test_stop_criteria(criterion, value, expect_episodes):
    agent = small_agent()
    opts = TrainingOptions(max_episodes=4, max_steps_per_episode=100, stop_training_criteria=criterion, stop_training_value=value)
    result = train(agent, options=opts, progress_bar=False)
    assert result.episodes == expect_episodes
    assert result.total_steps == 100 * expect_episodes
    assert (criterion in result.stop_reason) == (criterion != "None")


def test_max_steps_per_episode_shortens_episodes():
    agent = small_agent()
    result = train(
        agent,
        options=TrainingOptions(max_episodes=3, max_steps_per_episode=30, stop_training_criteria="None"),
        progress_bar=False,
    )
    assert result.episode_steps == [30, 30, 30]


def test_evaluator_and_logger(tmp_path):
    agent = small_agent(learning_starts=50)
    opts = TrainingOptions(
        max_episodes=4,
        max_steps_per_episode=100,
        score_averaging_window_length=2,
        stop_training_criteria="None",
        save_agent_criteria="EpisodeCount",
        save_agent_value=4,
        save_agent_directory=str(tmp_path / "saved"),
    )
    result = train(agent, options=opts, evaluator=Evaluator(evaluation_frequency=2, num_episodes=2), progress_bar=False)
    assert result.evaluation_episodes == [2, 4]
    assert all(len(r) == 2 for r in result.evaluation_returns)
    assert result.evaluation_statistics == [pytest.approx(np.mean(r)) for r in result.evaluation_returns]
    assert result.average_rewards[-1] == pytest.approx(np.mean(result.episode_rewards[-2:]))
    assert math.isnan(result.critic_losses[0]) is False  # updates start at step 50, inside episode 1
    assert np.isfinite(result.critic_losses[-1]) and np.isfinite(result.actor_losses[-1])
    assert (tmp_path / "saved" / "Agent4.zip").is_file() and not (tmp_path / "saved" / "Agent3.zip").exists()
    # the result round-trips through JSON, and plots
    path = result.save(tmp_path / "r.json")
    again = TrainingResult.load(path)
    assert again.episode_rewards == result.episode_rewards and again.evaluation_returns == result.evaluation_returns
    fig = again.plot()
    assert len(fig.axes[0].lines) >= 3


def test_evaluation_statistic_stop():
    agent = small_agent()
    opts = TrainingOptions(
        max_episodes=6, max_steps_per_episode=100, stop_training_criteria="EvaluationStatistic", stop_training_value=-math.inf
    )
    result = train(agent, options=opts, evaluator=Evaluator(evaluation_frequency=2, num_episodes=1), progress_bar=False)
    assert result.episodes == 2 and "EvaluationStatistic" in result.stop_reason


def test_stop_condition_is_asked_once_per_evaluation_and_can_keep_training(tmp_path):
    """Training stops on the criterion only when the stop condition also holds; a run stopped on
    the criterion alone resumes until the condition holds."""
    opts = TrainingOptions(
        max_episodes=8,
        max_steps_per_episode=100,
        stop_training_criteria="EvaluationStatistic",
        stop_training_value=-math.inf,
        checkpoint_frequency=2,
    )
    evaluator = Evaluator(evaluation_frequency=2, num_episodes=1)
    asked = []

    def condition(model):
        asked.append(model.num_timesteps)
        return len(asked) >= 3, {"asked": len(asked)}

    result = train(small_agent(), options=opts, evaluator=evaluator, progress_bar=False, stop_condition=condition)
    assert asked == [200, 400, 600]  # after each evaluation, not after every episode
    assert result.episodes == 6 and result.stop_reason.endswith("and the stop condition holds")
    assert [c["passed"] for c in result.info["stop_checks"]] == [False, False, True]
    # a run that stopped on the criterion alone goes on, with the condition, when resumed
    first = train(small_agent(), options=opts, evaluator=evaluator, checkpoint_dir=tmp_path, progress_bar=False)
    assert first.episodes == 2
    asked.clear()

    def resume():
        kw = dict(options=opts, evaluator=evaluator, checkpoint_dir=tmp_path, resume=True, progress_bar=False)
        return train(small_agent(), stop_condition=condition, **kw)

    assert resume().episodes == 6 and len(asked) == 3
    assert resume().episodes == 6 and len(asked) == 3  # done: nothing more to train, nothing asked


@pytest.mark.parametrize("interval, expected", [(0.0, [1, 2, 3, 4]), (3600.0, [1, 4])])
def test_checkpoint_min_interval_skips_checkpoints_but_keeps_the_last(tmp_path, monkeypatch, interval, expected):
    """Checkpoints due sooner than ``checkpoint_min_interval_s`` after the last one are skipped;
    the one at the end of training is always written."""
    from course_lib.training.callbacks import TrainingMonitor

    written = []
    save = TrainingMonitor.save_checkpoint

    def counting(self):
        written.append(self.result.episodes)
        return save(self)

    monkeypatch.setattr(TrainingMonitor, "save_checkpoint", counting)
    opts = TrainingOptions(
        max_episodes=4,
        max_steps_per_episode=50,
        stop_training_criteria="None",
        checkpoint_frequency=1,
        checkpoint_min_interval_s=interval,
    )
    result = train(small_agent(), options=opts, checkpoint_dir=tmp_path, progress_bar=False)
    assert result.episodes == 4 and written == expected
    assert TrainingResult.load(tmp_path / "result.json").episodes == 4


@pytest.mark.parametrize("bad", [-1.0, math.nan])
def test_checkpoint_min_interval_must_be_a_nonnegative_number(bad):
    with pytest.raises(ValueError, match="checkpoint_min_interval_s"):
        TrainingOptions(checkpoint_min_interval_s=bad)


def test_checkpoint_and_resume_keep_experience_and_history(tmp_path):
    opts = TrainingOptions(max_episodes=2, max_steps_per_episode=100, stop_training_criteria="None", checkpoint_frequency=1)
    agent = small_agent()
    first = train(agent, options=opts, checkpoint_dir=tmp_path, progress_bar=False)
    assert first.episodes == 2 and (tmp_path / "replay_buffer.npz").is_file()
    weights = {k: v.clone() for k, v in agent.policy.state_dict().items()}

    fresh = small_agent(seed=1)  # a new process would start from a fresh agent
    longer = TrainingOptions(max_episodes=4, max_steps_per_episode=100, stop_training_criteria="None", checkpoint_frequency=1)
    # the resumed agent starts from the checkpoint, not from its own initial weights
    resumed = train(
        fresh,
        options=TrainingOptions(**{**longer.as_dict(), "max_episodes": 2}),
        checkpoint_dir=tmp_path,
        resume=True,
        progress_bar=False,
    )
    assert resumed.episodes == 2
    for k, v in fresh.policy.state_dict().items():
        assert th.equal(v, weights[k]), k
    assert fresh.replay_buffer.size() == 200 and fresh.num_timesteps == 200
    result = train(fresh, options=longer, checkpoint_dir=tmp_path, resume=True, progress_bar=False)
    assert result.episodes == 4
    assert result.episode_rewards[:2] == first.episode_rewards  # history kept
    assert fresh.replay_buffer.size() == 400 and fresh.num_timesteps == 400  # experience kept
    assert fresh.gradient_threshold == 1.0


def test_resume_without_checkpoint_says_so(tmp_path):
    with pytest.raises(FileNotFoundError, match="Nothing to resume"):
        train(
            small_agent(), options=TrainingOptions(max_episodes=1, max_steps_per_episode=10), checkpoint_dir=tmp_path, resume=True
        )


def test_short_mode_caps_the_budget(monkeypatch):
    monkeypatch.setenv("COURSE_SHORT", "1")
    agent = small_agent()
    opts = TrainingOptions(max_episodes=300, max_steps_per_episode=100, stop_training_criteria="None")
    result = train(agent, options=opts, evaluator=Evaluator(evaluation_frequency=10, num_episodes=1), progress_bar=False)
    assert result.total_steps == 300 and result.episodes == 3
    assert result.evaluation_episodes == [3]  # one evaluation at the end of the short run


def test_seeded_training_is_deterministic():
    def run():
        agent = small_agent(seed=5, learning_starts=50)
        res = train(
            agent,
            options=TrainingOptions(max_episodes=2, max_steps_per_episode=100, stop_training_criteria="None"),
            progress_bar=False,
        )
        return res.episode_rewards, agent.policy.actor.mu[0].weight.detach().clone()

    (r1, w1), (r2, w2) = run(), run()
    assert r1 == r2 and th.equal(w1, w2)


def test_import_flushes_subnormal_floats():
    """Subnormal weights (what weight decay leaves behind) would slow every matmul many times over."""
    import torch  # course_lib, imported above, set the flag

    tiny = torch.tensor([1e-39], dtype=torch.float32)  # subnormal in float32
    assert (tiny * 1.0).item() == 0.0
