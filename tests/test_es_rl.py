"""Evolution-strategy training (ES-TD3): options, the CEM update, the trainer, backends, learning."""

import math
import pickle
import threading

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from tiny_agents import ENV_ID, TINY  # tests/tiny_agents.py

import course_lib  # noqa: F401
from course_lib.agents import build_agent, load_config
from course_lib.agents.networks import PathQNetwork
from course_lib.training.es_rl import (
    ESResult,
    ESTrainer,
    ESTrainingOptions,
    bias_mask,
    build_es_agent,
    cem_weights,
    decay_damping,
    elite_size,
    es_criterion_value,
    select_elite,
    train_es,
    update_distribution,
)
from course_lib.training.es_rl.workers import InProcessEvaluator, make_evaluator


def tiny_es_agent(seed=0):
    return build_es_agent("td3", gym.make(ENV_ID), config=TINY, seed=seed)


def tiny_options(**kw):
    base = dict(population_size=4, max_generations=2, max_steps_per_episode=20, train_epochs=2)
    base.update(kw)
    return ESTrainingOptions(**base)


def actor_params(agent):
    return th.nn.utils.parameters_to_vector(agent.actor.parameters()).detach().numpy().copy()


@pytest.fixture(autouse=True)
def full_mode(monkeypatch):
    monkeypatch.delenv("COURSE_SHORT", raising=False)


# ----------------------------------------------------------------------------- options
def test_options_defaults_are_the_originals():
    o = ESTrainingOptions()
    assert (o.population_size, o.percentage_elite_size, o.train_epochs, o.evaluations_per_individual) == (25, 50, 10, 1)
    assert o.population_update_method == "WeightedMixing" and o.returned_policy == "BestPolicy"
    assert o.initial_standard_deviation == o.initial_standard_deviation_bias == 0.25
    assert (o.damping, o.damping_limit) == (1e-3, 1e-5)
    assert o.elite_size == 12


@pytest.mark.parametrize(
    "bad",
    [
        {"population_size": 0},
        {"percentage_elite_size": 0},
        {"percentage_elite_size": 101},
        {"train_epochs": -1},
        {"max_generations": 2.5},
        {"population_update_method": "Average"},
        {"stop_training_criteria": "EpisodeReward"},
        {"returned_policy": "LastPolicy"},
        {"parallel_backend": "threads"},
        {"initial_standard_deviation": -0.1},
        {"stop_training_value": math.nan},
        {"damping_decay": 1.5},
        {"num_workers": 0},
        {"mp_context": "fork"},
        {"seed": -1},
        {"seed": 2**32},
    ],
)
def test_options_validation(bad):
    with pytest.raises(ValueError):
        ESTrainingOptions(**bad)


def test_options_from_dict_takes_the_originals_names():
    o = ESTrainingOptions.from_dict(
        {
            "PopulationSize": 20,
            "MaxGeneration": 7,
            "StopTrainingCriteria": "averagereward",
            "PopulationUpdateOptions": {"UpdateMethod": "UniformMixing", "InitialStandardDeviationBias": 0.1},
            "UseParallel": True,
        }
    )
    assert (o.population_size, o.max_generations, o.stop_training_criteria) == (20, 7, "AverageReward")
    assert (o.population_update_method, o.initial_standard_deviation_bias) == ("UniformMixing", 0.1)
    assert o.parallel_backend == "processes"
    with pytest.raises(ValueError, match="Unknown"):
        ESTrainingOptions.from_dict({"Plots": "none"})


def test_es_config_builds_agent_and_options():
    cfg = load_config("es_td3", ENV_ID)
    o = ESTrainingOptions.from_dict(cfg["es"])
    agent = build_agent("td3", gym.make(ENV_ID), config=cfg, seed=0)
    assert o.population_size == 6 and agent.batch_size == 128
    assert agent.target_policy_noise == pytest.approx(0.2)  # 0.4 N m on a 2 N m half range
    es_agent = build_es_agent("es_td3", gym.make(ENV_ID), seed=0)  # without a config: es_td3.yaml's block
    assert es_agent.batch_size == 128 and es_agent.target_policy_noise == pytest.approx(0.2)
    np.testing.assert_array_equal(actor_params(es_agent), actor_params(agent))


def test_biped_agent_is_the_originals_td3():
    """The biped's TD3: critic paths added (not concatenated), output layers in +/-5e-3, L2 factors."""
    cfg = load_config("es_td3", "course_lib/BipedWalk-v0")
    agent = build_agent("td3", gym.make("course_lib/BipedWalk-v0"), config=cfg, seed=0)
    q = agent.critic.q_networks[0]
    assert q.merge == "add" and q.trunk[-1].in_features == 300
    for net in (agent.actor, q, agent.actor_target):
        last = [m for m in net.modules() if isinstance(m, th.nn.Linear)][-1]
        assert last.weight.abs().max() <= 5e-3 and last.bias.abs().max() <= 5e-3
    assert th.equal(agent.actor.mu[-2].weight, agent.actor_target.mu[-2].weight)
    assert agent.actor.optimizer.param_groups[0]["weight_decay"] == pytest.approx(1e-5)
    assert agent.critic.optimizer.param_groups[0]["weight_decay"] == pytest.approx(2e-4)
    obs = th.zeros(1, 29)
    actions = th.linspace(-1, 1, 6).repeat(1, 1)
    assert agent.actor(obs).abs().max() < 0.05  # the actor starts near zero torque, far from tanh's saturation
    # Q couples state and action: a separable f(s) + g(a) has Q(s1,a1) + Q(s2,a2) == Q(s1,a2) + Q(s2,a1)
    with th.no_grad():
        v = [[q(th.cat([s, a], dim=1)).item() for a in (actions, -actions)] for s in (obs, th.ones(1, 29))]
    assert abs((v[0][0] + v[1][1]) - (v[0][1] + v[1][0])) > 1e-6
    bad = dict(cfg, networks={**cfg["networks"], "critic": {"observation": [16], "action": [16], "joint": []}})
    with pytest.raises(ValueError, match="best action would not depend on the state"):
        build_agent("td3", gym.make("course_lib/BipedWalk-v0"), config=bad, seed=0)
    with pytest.raises(ValueError, match="same width"):
        PathQNetwork(29, 6, observation=[16], action=[8], joint=[], merge="add")
    with pytest.raises(ValueError, match="l2_regularization"):
        build_agent("td3", gym.make("course_lib/BipedWalk-v0"), config=dict(cfg, l2_regularization={"policy": 1}), seed=0)


# ----------------------------------------------------------------------------- the CEM parts
def test_population_sampling_shapes_and_weight_bias_std():
    agent = tiny_es_agent()
    opts = tiny_options(initial_standard_deviation=0.3, initial_standard_deviation_bias=0.05)
    trainer = ESTrainer(agent, ENV_ID, opts)
    trainer.initialise()
    mask = bias_mask(agent.actor)
    # actor [16] on Pendulum: weights 3x16 + 16x1, biases 16 + 1
    assert trainer.num_parameters == 3 * 16 + 16 + 16 + 1 and mask.sum() == 17
    np.testing.assert_array_equal(trainer.mean, actor_params(agent))
    pop = trainer.sample_population(4000)
    assert pop.shape == (4000, trainer.num_parameters) and pop.dtype == np.float32
    std = pop.std(axis=0)
    np.testing.assert_allclose(std[~mask], 0.3, rtol=0.06)
    np.testing.assert_allclose(std[mask], 0.05, rtol=0.06)
    np.testing.assert_allclose(pop.mean(axis=0), trainer.mean, atol=0.03)
    assert trainer.sample_population().shape == (4, trainer.num_parameters)


def test_elite_selection():
    np.testing.assert_array_equal(select_elite([3.0, 1.0, 5.0, 5.0, 2.0], 3), [2, 3, 0])  # best first, ties in order
    assert (elite_size(25, 50), elite_size(6, 50), elite_size(3, 10), elite_size(10, 100)) == (12, 3, 1, 10)
    with pytest.raises(ValueError):
        select_elite([1.0, 2.0], 3)
    with pytest.raises(ValueError):
        select_elite([1.0, math.nan], 1)


def test_weighted_mixing_by_hand():
    # w_i ∝ log((mu + 1) / i): mu = 2 -> log 3, log 1.5 ; mu = 3 -> log 4, log 2, log 4/3
    np.testing.assert_allclose(cem_weights(2), [0.730423, 0.269577], atol=1e-6)
    np.testing.assert_allclose(cem_weights(3), [0.585645, 0.292823, 0.121532], atol=1e-6)
    mean_old = np.array([1.0, 0.0])
    elite = np.array([[1.0, 2.0], [3.0, -2.0]])  # best first
    mean, var = update_distribution(mean_old, elite, cem_weights(2), damping=1e-3)
    # mean: w1 x1 + w2 x2 = [0.730423 + 3 * 0.269577, 2 * 0.730423 - 2 * 0.269577]
    np.testing.assert_allclose(mean, [1.539154, 0.921692], atol=1e-5)
    # variance around the OLD mean: w1 (1-1)^2 + w2 (3-1)^2 ; w1 2^2 + w2 (-2)^2 ; plus damping
    np.testing.assert_allclose(var, [4 * 0.269577 + 1e-3, 4.0 + 1e-3], atol=1e-5)


def test_uniform_mixing_by_hand():
    np.testing.assert_allclose(cem_weights(4, "UniformMixing"), [0.25] * 4)
    mean, var = update_distribution([1.0, 0.0], [[1.0, 2.0], [3.0, -2.0]], cem_weights(2, "UniformMixing"), damping=0.0)
    np.testing.assert_allclose(mean, [2.0, 0.0])
    np.testing.assert_allclose(var, [2.0, 4.0])


def test_damping_decay():
    d = 1e-3
    d = decay_damping(d, 1e-5, 0.95)
    assert d == pytest.approx(0.95e-3 + 0.05e-5)
    for _ in range(500):
        d = decay_damping(d, 1e-5, 0.95)
    assert d == pytest.approx(1e-5, rel=1e-6)
    # in training: generation g adds damping_g, then it decays
    result = train_es(tiny_es_agent(), ENV_ID, tiny_options(max_generations=3, train_epochs=0))
    used = result.column("damping")
    np.testing.assert_allclose(used, [1e-3, 9.505e-4, 0.95 * 9.505e-4 + 0.05e-5])


def test_criterion_values_by_hand():
    r = ESResult(window=2)
    assert es_criterion_value("AverageReward", r) is None
    for reward in (1.0, 5.0, 3.0):
        r.add_generation({"best_fitness": reward, "mean_fitness": 0.0, "elite_mean_fitness": 0.0})
    assert es_criterion_value("GenerationReward", r) == 3.0
    assert es_criterion_value("AverageReward", r) == 4.0  # (5 + 3) / 2
    assert es_criterion_value("None", r) is None
    assert r.best_fitness == 5.0 and r.best_generation == 2


# ----------------------------------------------------------------------------- the trainer
def test_fitness_is_the_mean_over_evaluations():
    agent = tiny_es_agent()
    trainer = ESTrainer(agent, ENV_ID, tiny_options(max_generations=1, train_epochs=0, evaluations_per_individual=2))
    result = trainer.train()
    assert result.total_steps == agent.replay_buffer.size() == 5 * 2 * 20
    rewards = agent.replay_buffer.rewards[:200, 0].reshape(5, 2, 20).sum(axis=2)  # per individual and episode
    np.testing.assert_allclose(result.generations[0]["fitness"], rewards.mean(axis=1), rtol=1e-5)


def test_generation_fills_shared_buffer_like_sb3():
    agent = tiny_es_agent()
    opts = tiny_options(max_generations=1, train_epochs=0)
    trainer = ESTrainer(agent, ENV_ID, opts)
    result = trainer.train()
    rb, n = agent.replay_buffer, result.total_steps
    assert n == (4 + 1) * 20 and rb.size() == n == agent.num_timesteps
    assert rb.observations.shape[1:] == (1, 3) and rb.actions.shape[1:] == (1, 1)
    actions = rb.actions[:n, 0]
    assert np.all(np.abs(actions) <= 1.0) and np.abs(actions).max() > 0.05  # the policy's [-1, 1] scale
    # episodes of 20 steps cut by max_steps: done + TimeLimit.truncated at each end, contiguous within
    ends = np.zeros(n, bool)
    ends[19::20] = True
    np.testing.assert_array_equal(rb.dones[:n, 0].astype(bool), ends)
    np.testing.assert_array_equal(rb.timeouts[:n, 0], ends)
    np.testing.assert_array_equal(rb.next_observations[:19, 0], rb.observations[1:20, 0])
    assert len(result.generations[0]["fitness"]) == 5  # the population and the TD3 actor


def test_returned_policy_best_and_mean():
    agent = tiny_es_agent()
    trainer = ESTrainer(agent, ENV_ID, tiny_options(max_generations=3))
    result = trainer.train()
    np.testing.assert_array_equal(actor_params(agent), trainer.best_parameters)
    assert result.best_fitness == max(result.best_fitnesses) == trainer.best_fitness
    assert result.returned_policy == "BestPolicy"
    # the best actor really scores its fitness: replay its episodes with its generation's seeds
    g = result.best_generation - 1
    i = int(np.argmax(result.generations[g]["fitness"]))
    seeds = trainer.episode_seeds(g, len(result.generations[g]["fitness"]), 1)[i]
    ev = InProcessEvaluator(trainer.env_fn, agent.actor, 20)
    ((returns, _),) = ev.evaluate(trainer.best_parameters[None], [seeds])
    assert np.mean(returns) == pytest.approx(result.best_fitness, abs=1e-9)
    # agent.predict acts with the returned policy
    obs = np.array([0.3, -0.2, 0.5], dtype=np.float32)
    action, _ = agent.predict(obs, deterministic=True)
    action2, _ = ev.runner.actor.predict(obs, deterministic=True)
    np.testing.assert_array_equal(action, action2)
    # the gradient-trained actor is kept aside
    assert trainer.rl_actor_parameters.shape == trainer.best_parameters.shape

    agent = tiny_es_agent()
    trainer = ESTrainer(agent, ENV_ID, tiny_options(max_generations=3, returned_policy="MeanPolicy"))
    trainer.train()
    np.testing.assert_array_equal(actor_params(agent), trainer.mean.astype(np.float32))


def test_stop_criteria():
    def run(criterion, value, generations):
        opts = tiny_options(max_generations=generations, stop_training_criteria=criterion, stop_training_value=value)
        return train_es(tiny_es_agent(), ENV_ID, opts)

    r = run("GenerationReward", -1e9, 5)
    assert r.num_generations == 1 and r.stop_reason.startswith("GenerationReward")
    r = run("AverageReward", -1e9, 5)
    assert r.num_generations == 1 and r.stop_reason.startswith("AverageReward")
    r = run("AverageReward", 1e9, 3)
    assert r.num_generations == 3 and r.stop_reason == "reached 3 generations"
    rewards = r.column("generation_reward")
    np.testing.assert_allclose(r.average_rewards, [np.mean(rewards[max(0, k - 4) : k + 1]) for k in range(3)])


def test_stop_condition_sees_the_returned_policy_and_can_keep_training():
    seen = []

    def condition(agent):
        seen.append(np.concatenate([p.detach().numpy().ravel() for p in agent.actor.parameters()]))
        return len(seen) >= 3, {"asked": len(seen)}

    opts = tiny_options(
        max_generations=6, stop_training_criteria="GenerationReward", stop_training_value=-1e9, returned_policy="MeanPolicy"
    )
    agent = tiny_es_agent()
    trainer = ESTrainer(agent, ENV_ID, opts, stop_condition=condition)
    result = trainer.train()
    assert result.num_generations == 3 and result.stop_reason.endswith("and the stop condition holds")
    assert [c["passed"] for c in result.info["stop_checks"]] == [False, False, True]
    np.testing.assert_allclose(seen[-1], trainer.mean, rtol=1e-6, atol=1e-7)  # asked about the distribution mean
    # the best policy is asked about only when a better actor turns up
    seen.clear()
    never = lambda agent: (seen.append(1), (False, {}))[1]  # noqa: E731
    opts = tiny_options(max_generations=4, stop_training_criteria="GenerationReward", stop_training_value=-1e9)
    result = train_es(tiny_es_agent(), ENV_ID, opts, stop_condition=never)
    improvements = int(np.sum(np.diff(np.maximum.accumulate(result.best_fitnesses)) > 0)) + 1
    assert result.num_generations == 4 and result.stop_reason == "reached 4 generations"
    assert len(seen) == improvements == len(result.info["stop_checks"])


def test_same_seed_same_result():
    def run(seed):
        agent = tiny_es_agent(seed=seed)
        res = train_es(agent, ENV_ID, tiny_options(seed=seed))
        return res, actor_params(agent)

    (a, pa), (b, pb), (c, _) = run(3), run(3), run(4)
    assert a.generations[-1]["gradient_steps"] > 0
    for ga, gb in zip(a.generations, b.generations, strict=True):
        assert ga["fitness"] == gb["fitness"] and ga["mean_std"] == gb["mean_std"]
        assert ga["critic_loss"] == gb["critic_loss"]
    np.testing.assert_array_equal(pa, pb)
    assert a.column("fitness") != c.column("fitness")


def test_result_save_load_and_plot(tmp_path):
    result = train_es(tiny_es_agent(), ENV_ID, tiny_options())
    path = result.save(tmp_path / "es.json")
    back = ESResult.load(path)
    assert back.to_dict() == result.to_dict() and back.best_fitness == result.best_fitness
    assert set(back.generations[0]) >= {"best_fitness", "mean_fitness", "elite_mean_fitness", "mean_std", "critic_loss"}
    fig = back.plot()
    assert len(fig.axes[0].lines) == 5
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_checkpoint_resume_continues_exactly(tmp_path):
    straight = ESTrainer(tiny_es_agent(), ENV_ID, tiny_options(max_generations=3))
    full = straight.train()
    first = ESTrainer(tiny_es_agent(), ENV_ID, tiny_options(max_generations=2), checkpoint_dir=tmp_path)
    first.train()
    agent = tiny_es_agent(seed=99)  # a different start: everything comes from the checkpoint
    resumed = ESTrainer(agent, ENV_ID, tiny_options(max_generations=3), checkpoint_dir=tmp_path)
    res = resumed.train(resume=True)
    assert res.num_generations == 3
    assert res.column("fitness") == full.column("fitness")
    np.testing.assert_array_equal(res.column("critic_loss"), full.column("critic_loss"))
    np.testing.assert_array_equal(resumed.rl_actor_parameters, straight.rl_actor_parameters)


def test_short_mode_is_tiny_and_verbose_prints(monkeypatch, capsys):
    monkeypatch.setenv("COURSE_SHORT", "1")
    opts = ESTrainingOptions(population_size=6, max_generations=50, max_steps_per_episode=200, verbose=1, progress_bar=True)
    r = train_es(tiny_es_agent(), ENV_ID, opts)
    assert r.num_generations == 2 and r.total_steps <= 400 and r.info["short_mode"]
    assert capsys.readouterr().out.count("Generation") == 2


def test_bad_env_fn():
    lock = threading.Lock()
    with pytest.raises(ValueError, match="pickled"):
        make_evaluator("processes", lambda: lock and gym.make(ENV_ID), tiny_es_agent().actor, 10, num_workers=1)
    with pytest.raises(TypeError):
        ESTrainer(tiny_es_agent(), gym.make(ENV_ID))


def test_episodes_longer_than_the_registration_lengthen_the_search_envs():
    limit = gym.spec(ENV_ID).max_episode_steps  # Pendulum-v1: 200
    longer = ESTrainer(tiny_es_agent(), ENV_ID, tiny_options(max_steps_per_episode=limit + 50))
    assert longer.env_fn().spec.max_episode_steps == limit + 50
    shorter = ESTrainer(tiny_es_agent(), ENV_ID, tiny_options(max_steps_per_episode=limit - 50))
    assert shorter.env_fn().spec.max_episode_steps == limit  # the registration's, untouched
    given = ESTrainer(
        tiny_es_agent(), ENV_ID, tiny_options(max_steps_per_episode=limit + 50), env_kwargs={"max_episode_steps": 999}
    )
    assert given.env_fn().spec.max_episode_steps == 999  # the caller's own limit wins


# ----------------------------------------------------------------------------- backends
def _run_backend(backend, env_fn=ENV_ID):
    agent = tiny_es_agent()
    result = train_es(agent, env_fn, tiny_options(parallel_backend=backend, num_workers=2))
    n = agent.replay_buffer.size()
    return result, actor_params(agent), agent.replay_buffer.observations[:n].copy(), agent.replay_buffer.actions[:n].copy()


def test_processes_backend_agrees_exactly():
    ref = _run_backend("none")
    got = _run_backend("processes", lambda: gym.make(ENV_ID))  # the factory travels by value
    assert got[0].column("fitness") == ref[0].column("fitness")
    np.testing.assert_array_equal(got[0].column("critic_loss"), ref[0].column("critic_loss"))
    for a, b in zip(got[1:], ref[1:], strict=True):
        np.testing.assert_array_equal(a, b)


# ----------------------------------------------------------------------------- the lesson's env in the workers
#: Evaluated in a worker of the pool (``pool.apply(eval, ...)``): what the worker has imported.
WORKER_MODULES = (
    "{'course_lib': sorted(m for m in __import__('sys').modules if m.startswith('course_lib')),"
    " 'sb3': sorted(m for m in __import__('sys').modules if m.split('.')[0] == 'stable_baselines3')}"
)
#: The course's modules of the training package that a worker imports: the evaluators' own.
WORKER_TRAINING_MODULES = [
    "course_lib.training",
    "course_lib.training.es_rl",
    "course_lib.training.es_rl.evaluators",
    "course_lib.training.es_rl.runner",
]


def test_the_es_stage_gets_the_lessons_env_factory(tmp_path, monkeypatch):
    """The recipe's ES stage hands the ES loop ``lesson.env_maker(**reward)``, the factory whose
    env ``lesson.make_env(**reward)`` is: one path for the agent's env and every worker's."""
    from course_lib import training
    from course_lib.envs import EnvMaker
    from course_lib.lessons import LESSONS
    from course_lib.lessons.recipe import train_stage

    lesson = LESSONS["biped"]
    stage = lesson.recipe[0]  # the ES stage on the original's reward
    got = {}

    def fake_train_es(agent, env_fn, options, **kwargs):
        got["env_fn"] = env_fn
        raise KeyboardInterrupt  # stop there

    monkeypatch.setattr(training, "train_es", fake_train_es)
    with pytest.raises(KeyboardInterrupt):
        train_stage(lesson, stage, run_dir=tmp_path, short=True, progress=False, workers=0, log=lambda m: None)
    reward = dict(lesson.original_reward)
    assert stage.original_reward and reward
    assert got["env_fn"] == lesson.env_maker(**reward) == EnvMaker(lesson.env_id, {**(lesson.env_kwargs or {}), **reward})
    env, made = got["env_fn"](), lesson.make_env(**reward)
    try:
        assert env.spec == made.spec
        np.testing.assert_array_equal(env.reset(seed=3)[0], made.reset(seed=3)[0])
    finally:
        env.close()
        made.close()
    # the ES loop lengthens a lesson's factory's episodes as it does an id's
    trainer = ESTrainer(tiny_es_agent(), EnvMaker(ENV_ID, {"g": 9.0}), tiny_options(max_steps_per_episode=250))
    assert trainer.env_fn == EnvMaker(ENV_ID, {"max_episode_steps": 250, "g": 9.0})


@pytest.mark.parametrize("context", ["spawn", "forkserver"])
def test_a_worker_imports_no_lesson_and_no_training_loop(context):
    """A worker of the process pool, started as the ES loop starts it (``spawn``, or
    ``forkserver``: a fresh interpreter, not a fork of this one), builds a lesson's env from
    ``lesson.env_maker()`` and the lesson's actor, evaluates as the pool's other workers do,
    and has imported no lesson module and, of the training code, only the evaluators' modules.

    Stable-Baselines3 it imports: the actor is SB3's TD3 actor (``stable_baselines3.td3.policies``,
    whose package imports its algorithms), unpickled with its class; the worker's own modules
    import none of it (the next test)."""
    from course_lib.agents.builders import agent_algorithm
    from course_lib.lessons import LESSONS
    from course_lib.training.es_rl.evaluators import ProcessEvaluator

    lesson = LESSONS["biped"]
    agent = build_agent(agent_algorithm(lesson.algorithm), lesson.make_env(), config=lesson.load_config(), seed=0)
    params = actor_params(agent)
    with ProcessEvaluator(lesson.env_maker(), agent.actor, 8, num_workers=1, context=context) as ev:
        ((returns, transitions),) = ev.evaluate([params], [[0, 1]])
        report = ev._pool.apply(eval, (WORKER_MODULES,))  # in the worker that ran the episodes
    local = InProcessEvaluator(lesson.env_maker(), agent.actor, 8)
    ((local_returns, local_transitions),) = local.evaluate([params], [[0, 1]])
    local.close()
    assert returns == local_returns and transitions.steps == 16
    np.testing.assert_array_equal(transitions.observations, local_transitions.observations)
    modules = report["course_lib"]
    assert [m for m in modules if m.startswith("course_lib.lessons")] == []
    assert [m for m in modules if m.startswith("course_lib.training")] == WORKER_TRAINING_MODULES
    assert "course_lib.pretrained" not in modules and "course_lib.envs" in modules
    assert type(agent.actor).__module__ in report["sb3"]  # why SB3 is there


def test_the_workers_own_modules_make_a_lessons_env_without_sb3():
    """What a worker imports to run (``evaluators``: ``_init_worker``, ``_run_task``), in a fresh
    interpreter, unpickles a lesson's env factory, makes the env and runs an episode on it: the
    lesson's env, with no lesson module, no training loop and no Stable-Baselines3 imported."""
    import json
    import os
    import subprocess
    import sys
    import textwrap

    import cloudpickle

    from course_lib.episodes import run_episode
    from course_lib.lessons import LESSONS

    lesson = LESSONS["quadruped"]
    maker = lesson.env_maker(**lesson.original_reward)
    code = f"""
        import json, pickle, sys
        import numpy as np
        from course_lib.training.es_rl import evaluators  # the pool's worker functions
        from course_lib.episodes import run_episode

        env = pickle.loads({cloudpickle.dumps(maker)!r})()
        ep = run_episode(lambda obs: np.zeros(env.action_space.shape), env, seed=5, max_steps=6, record=("obs",))
        modules = sorted(m for m in sys.modules if m.startswith("course_lib") or m.split(".")[0] == "stable_baselines3")
        print(json.dumps({{"modules": modules, "obs": np.asarray(ep.observations).tolist(), "return": ep.total_reward}}))
    """
    result = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=300, env=os.environ.copy()
    )
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    modules = report["modules"]
    assert [m for m in modules if m.split(".")[0] == "stable_baselines3" or m.startswith("course_lib.lessons")] == []
    assert [m for m in modules if m.startswith("course_lib.training")] == WORKER_TRAINING_MODULES
    assert "course_lib.pretrained" not in modules
    env = lesson.make_env(**lesson.original_reward)  # the same env, made here the lesson's way
    try:
        ep = run_episode(lambda obs: np.zeros(env.action_space.shape), env, seed=5, max_steps=6, record=("obs",))
    finally:
        env.close()
    assert report["return"] == ep.total_reward and report["obs"] == np.asarray(ep.observations).tolist()


def test_the_training_packages_names_load_lazily_and_are_the_modules_own():
    """``course_lib.training`` and ``course_lib.training.es_rl`` load their names at first use
    (so that a worker's import of the evaluators imports nothing else); each name is its module's,
    and ``course_lib.training.train`` is the function, also once the SB3 loop's module is imported."""
    import importlib
    import json
    import os
    import subprocess
    import sys

    from course_lib import training
    from course_lib.training import es_rl

    for package in (training, es_rl):
        for name, module in package._LAZY.items():
            assert getattr(package, name) is getattr(importlib.import_module(f"{package.__name__}.{module}"), name)
        assert set(package.__all__) <= set(dir(package))
        with pytest.raises(AttributeError, match="has no attribute 'no_such_name'"):
            package.no_such_name  # noqa: B018
    code = (
        "import json, sys, course_lib.training.sb3_loop, course_lib.training as t; import course_lib;"
        "from course_lib.training import train;"
        "print(json.dumps([t.train is sys.modules['course_lib.training.sb3_loop'].train, train is t.train,"
        " course_lib.train is t.train, t.checkpoints.__name__]))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=os.environ.copy())
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.strip().splitlines()[-1]) == [True, True, True, "course_lib.training.checkpoints"]


def test_next_generation_evaluated_during_the_update_changes_nothing(tmp_path):
    """With worker processes the next generation's actors are sent out before the TD3 update and
    evaluated during it: a run stopped by a callback while they are out, checkpointed there and
    resumed, ends as the in-process run does, exactly; the search then holds nothing asked ahead
    and its generator is where the in-process run's is."""
    from stable_baselines3.common.callbacks import BaseCallback

    class StopAfterFirst(BaseCallback):
        def _on_step(self):
            return self.locals["record"]["generation"] < 1

    straight = ESTrainer(tiny_es_agent(), ENV_ID, tiny_options(max_generations=3))
    full = straight.train()
    opts = tiny_options(max_generations=3, parallel_backend="processes", num_workers=2)
    first = ESTrainer(tiny_es_agent(), ENV_ID, opts, checkpoint_dir=tmp_path, callbacks=[StopAfterFirst()])
    assert first.train().num_generations == 1
    assert first.search.ahead is None
    one = ESTrainer(tiny_es_agent(), ENV_ID, tiny_options(max_generations=1))
    one.train()
    assert first.search.rng.bit_generator.state == one.search.rng.bit_generator.state
    resumed = ESTrainer(tiny_es_agent(seed=99), ENV_ID, opts, checkpoint_dir=tmp_path)
    res = resumed.train(resume=True)
    assert res.num_generations == 3
    assert res.column("fitness") == full.column("fitness")
    np.testing.assert_array_equal(res.column("critic_loss"), full.column("critic_loss"))
    np.testing.assert_array_equal(resumed.rl_actor_parameters, straight.rl_actor_parameters)
    np.testing.assert_array_equal(actor_params(resumed.agent), actor_params(straight.agent))
    # nothing left in flight: no generation sent out ahead, no evaluator kept open
    assert resumed.agent._pending is None and resumed.agent._local is None and resumed.search.ahead is None
    # the actors asked ahead were taken in the last generation: the generator is past them, as the
    # in-process run's is, and so is the checkpoint's (a longer resumed run draws new actors)
    assert resumed.search.ahead is None
    assert resumed.search.rng.bit_generator.state == straight.search.rng.bit_generator.state
    again = ESTrainer(tiny_es_agent(seed=99), ENV_ID, tiny_options(max_generations=4), checkpoint_dir=tmp_path)
    longer = ESTrainer(tiny_es_agent(), ENV_ID, tiny_options(max_generations=4))
    assert again.train(resume=True).column("fitness") == longer.train().column("fitness")


@pytest.mark.slow
def test_ray_backend_agrees_exactly():
    """Ray is optional; starting its local runtime takes about 20 s on two busy cores."""
    pytest.importorskip("ray")
    ref = _run_backend("none")
    got = _run_backend("ray")
    assert got[0].column("fitness") == ref[0].column("fitness")
    for a, b in zip(got[1:], ref[1:], strict=True):
        np.testing.assert_array_equal(a, b)


def test_in_process_evaluator_takes_any_callable():
    agent = tiny_es_agent()
    rng = np.random.default_rng(0)
    base = actor_params(agent)
    params = (base + 0.2 * rng.standard_normal((3, base.size))).astype(np.float32)
    seeds = [[1, 2], [3, 4], [5, 6]]
    with make_evaluator("none", lambda: gym.make(ENV_ID), agent.actor, 15) as ev:  # no pickling in-process
        ref = ev.evaluate(params, seeds)
    assert len(ref) == 3 and len(ref[0][0]) == 2 and ref[0][1].steps == 30
    assert pickle.loads(pickle.dumps(ref))[0][1].observations.shape == (30, 3)


def test_worker_that_cannot_start_reports_instead_of_hanging(tmp_path):
    import pickle
    import signal

    import cloudpickle

    from course_lib.training.es_rl import workers as parallel

    def no_env():
        raise OSError("no display")

    actor = parallel._actor_bytes(parallel.actor_copy(tiny_es_agent().actor))
    setup = tmp_path / "setup.pkl"
    setup.write_bytes(pickle.dumps((cloudpickle.dumps(no_env), actor, 10)))
    handler = signal.getsignal(signal.SIGINT)
    try:
        parallel._init_worker(str(setup))  # what a pool worker runs first
    finally:
        signal.signal(signal.SIGINT, handler)  # a worker ignores Ctrl-C; this process does not
    with pytest.raises(RuntimeError, match="no display"):
        parallel._run_task((np.zeros(3), [0]))


# ----------------------------------------------------------------------------- learning
@pytest.mark.slow
def test_learns_pendulum():
    """A few generations of ES-TD3 on Pendulum-v1 clearly beat the initial population (about 25 s)."""
    from course_lib.training.callbacks import evaluate_policy_returns

    cfg = load_config("es_td3", ENV_ID)
    agent = build_es_agent("td3", gym.make(ENV_ID), config=cfg, seed=0)
    opts = ESTrainingOptions.from_dict({**cfg["es"], "stop_training_criteria": "None"})
    trainer = ESTrainer(agent, ENV_ID, opts)
    result = trainer.train()
    first = result.generations[0]
    late_elite = np.mean(result.elite_mean_fitnesses[-3:])
    assert late_elite > first["elite_mean_fitness"] + 250, result.elite_mean_fitnesses
    assert late_elite > first["mean_fitness"] + 400
    # the gradient-trained actor, on episodes it never saw, is far better than the initial population
    trainer.load_actor_vector(trainer.policy_parameters("RLActor"))
    fresh = np.mean(evaluate_policy_returns(agent, gym.make(ENV_ID), 5, 200, seeds=range(100, 105)))
    assert fresh > first["mean_fitness"] + 500, (fresh, first["mean_fitness"])


# ----------------------------------------------------------------------------- CEM-RL's variant
def test_cem_rl_variant_trains_half_the_population_before_it_is_evaluated():
    from course_lib.training import ESTrainer

    agent = tiny_es_agent(seed=1)
    trainer = ESTrainer(agent, ENV_ID, tiny_options(seed=1, population_actor_steps=3))
    trainer.train()  # two generations: the buffer now holds enough to learn from
    own = trainer.actor_vector()
    population = trainer.sample_population(4)
    improved = trainer.improve_half(population, steps=3)
    assert improved.shape == population.shape
    assert not np.array_equal(improved[:2], population[:2]), "the first half takes gradient steps"
    np.testing.assert_array_equal(improved[2:], population[2:])  # the second half is left as sampled
    np.testing.assert_array_equal(trainer.actor_vector(), own)  # the TD3 actor is put back
    # a critic-guided step lowers the actor loss on the buffer, on average over the improved half
    batch = agent.replay_buffer.sample(256)

    def actor_loss(vector):
        trainer.load_actor_vector(vector)
        with th.no_grad():
            return float(-agent.critic.q1_forward(batch.observations, agent.actor(batch.observations)).mean())

    before = np.mean([actor_loss(v) for v in population[:2]])
    after = np.mean([actor_loss(v) for v in improved[:2]])
    trainer.load_actor_vector(own)
    assert after < before


def test_cem_rl_variant_is_reproducible_and_differs_from_the_original_loop():
    def run(**kw):
        agent = tiny_es_agent(seed=2)
        return train_es(agent, ENV_ID, tiny_options(seed=2, max_generations=3, **kw)).column("fitness")

    assert run(population_actor_steps=4) == run(population_actor_steps=4)
    assert run(population_actor_steps=4) != run()
    with pytest.raises(ValueError, match="population_actor_steps"):
        ESTrainingOptions(population_actor_steps=-1)
