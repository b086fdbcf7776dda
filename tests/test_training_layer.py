"""The training layer's shared parts: options, results and their stop state, the CEM object, ES-TD3
as an SB3 algorithm, checkpoints (the writer, restore_agent, resume) and short mode."""

import errno
import hashlib
import json
import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.callbacks import BaseCallback
from tiny_agents import ENV_ID, TINY  # tests/tiny_agents.py

import course_lib  # noqa: F401
from course_lib.agents import build_agent
from course_lib.training import (
    ESTD3,
    CheckpointError,
    CommonOptions,
    DiagonalCEM,
    ESResult,
    ESTrainer,
    ESTrainingOptions,
    TrainingOptions,
    TrainingResult,
    build_es_agent,
    is_short_mode,
    restore_agent,
    short_mode,
    train,
    train_es,
)
from course_lib.training.checkpoints import RunExistsError, read_checkpoint, save_agent_state, write_checkpoint
from course_lib.training.es_rl import ES_ALGORITHMS, cem_weights, update_distribution


def tiny_agent(seed=0, algorithm="td3", **config):
    return build_agent(algorithm, gym.make(ENV_ID, max_episode_steps=50), config={**TINY, **config}, seed=seed)


def tiny_es_agent(seed=0, algorithm="td3", **config):
    return build_es_agent(algorithm, gym.make(ENV_ID, max_episode_steps=50), config={**TINY, **config}, seed=seed)


def tiny_es(**kw):
    return ESTrainingOptions(**{"population_size": 4, "max_generations": 2, "max_steps_per_episode": 20, "train_epochs": 2, **kw})


def rewrite_checkpoint_file(path, text: str) -> None:
    """Change a checkpoint's file and its record in the marker, as a checkpoint written that way would be."""
    path.write_text(text)
    marker = path.parent / "state.json"
    record = json.loads(marker.read_text())
    record["files"][path.name] = {"bytes": path.stat().st_size, "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}
    marker.write_text(json.dumps(record))


def actor_params(agent):
    return th.nn.utils.parameters_to_vector(agent.actor.parameters()).detach().numpy().copy()


@pytest.fixture(autouse=True)
def full_mode(monkeypatch):
    monkeypatch.delenv("COURSE_SHORT", raising=False)


# ----------------------------------------------------------------------------- options
def test_one_options_vocabulary():
    assert isinstance(ESTrainingOptions(), CommonOptions) and isinstance(TrainingOptions(), CommonOptions)
    o = TrainingOptions.from_dict({"MaxEpisodes": 3, "MaxStepsPerEpisode": 20, "StopTrainingCriteria": "episodecount"})
    assert (o.max_episodes, o.max_steps_per_episode, o.stop_training_criteria) == (3, 20, "EpisodeCount")
    es = ESTrainingOptions.from_dict({"SaveAgentCriteria": "generationreward", "CheckpointMinIntervalS": 5})
    assert es.save_agent_criteria == "GenerationReward" and es.checkpoint_min_interval_s == 5.0
    with pytest.raises(ValueError, match="twice"):
        ESTrainingOptions.from_dict({"MaxGeneration": 3, "max_generations": 4})
    with pytest.raises(ValueError, match="save_agent_criteria"):
        TrainingOptions(save_agent_criteria="GenerationReward")  # an ES criterion
    with pytest.raises(ValueError, match="save_agent_criteria"):
        ESTrainingOptions(save_agent_criteria="EpisodeCount")
    with pytest.raises(TypeError):
        TrainingOptions(3)  # options are given by keyword
    with pytest.raises(ValueError, match="max_steps_per_episode"):
        ESTrainingOptions(max_steps_per_episode=True)
    with pytest.raises(TypeError, match="dict"):
        TrainingOptions.from_dict([("max_episodes", 3)])


def test_ray_address_option_goes_to_the_evaluator(monkeypatch):
    o = ESTrainingOptions.from_dict({"parallel_backend": "ray", "ray_address": "10.0.0.5:6379"})
    assert o.ray_address == "10.0.0.5:6379"
    with pytest.raises(ValueError, match="ray_address.*parallel_backend='ray'"):
        ESTrainingOptions(ray_address="10.0.0.5:6379")
    with pytest.raises(ValueError, match="ray_address"):
        ESTrainingOptions(parallel_backend="ray", ray_address="  ")

    from course_lib.training.es_rl import algorithm
    from course_lib.training.es_rl import workers as parallel

    seen = []

    def fake(backend, env_fn, actor, max_steps, num_workers=None, context="spawn", n_tasks=None, **kw):
        seen.append((backend, kw))
        return parallel.make_evaluator("none", env_fn, actor, max_steps)

    monkeypatch.setattr(algorithm, "make_evaluator", fake)
    train_es(tiny_es_agent(), ENV_ID, tiny_es(max_generations=1, parallel_backend="ray", ray_address="auto"))
    train_es(tiny_es_agent(), ENV_ID, tiny_es(max_generations=1))
    assert seen == [("ray", {"address": "auto"}), ("none", {"address": None})]


# ----------------------------------------------------------------------------- the CEM object
def test_diagonal_cem_ask_and_tell():
    cem = DiagonalCEM(np.array([1.0, 0.0]), np.array([4.0, 1.0]), elite=2, damping=1e-3)
    a = cem.ask(5000, np.random.default_rng(0))
    b = DiagonalCEM(np.array([1.0, 0.0]), np.array([4.0, 1.0]), elite=2).ask(5000, np.random.default_rng(0))
    np.testing.assert_array_equal(a, b)
    assert a.shape == (5000, 2) and a.dtype == np.float32
    np.testing.assert_allclose(a.std(axis=0), [2.0, 1.0], rtol=0.05)
    population = np.array([[1.0, 2.0], [0.0, 0.0], [3.0, -2.0]])
    order = cem.tell(population, [5.0, -1.0, 2.0])
    np.testing.assert_array_equal(order, [0, 2])
    mean, var = update_distribution([1.0, 0.0], population[[0, 2]], cem_weights(2), 1e-3)
    np.testing.assert_array_equal(cem.mean, mean)
    np.testing.assert_array_equal(cem.variance, var)
    assert cem.last_damping == 1e-3 and cem.damping == pytest.approx(0.95e-3 + 0.05e-5)
    state = cem.state_dict()
    other = DiagonalCEM(np.zeros(2), np.ones(2), elite=2)
    other.load_state_dict(state)
    np.testing.assert_array_equal(other.mean, cem.mean)
    assert other.damping == cem.damping
    with pytest.raises(ValueError, match="does not"):
        cem.tell(population[:, :1], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="NaN"):
        cem.tell(population, [1.0, math.nan, 0.0])
    with pytest.raises(ValueError, match="at least"):
        cem.tell(population[:1], [1.0])
    with pytest.raises(ValueError, match="variance"):
        DiagonalCEM(np.zeros(2), -np.ones(2), elite=1)
    with pytest.raises(ValueError, match="fit"):
        other.load_state_dict({"mean": np.zeros(3), "variance": np.ones(3), "damping": 0.0})


# ----------------------------------------------------------------------------- ES-TD3 as an SB3 algorithm
def test_estd3_is_an_sb3_algorithm(tmp_path):
    env = gym.make(ENV_ID)
    opts = tiny_es(seed=0)
    model = ESTD3(
        "MlpPolicy",
        env,
        es_options=opts,
        env_fn=ENV_ID,
        learning_starts=32,
        batch_size=32,
        buffer_size=5000,
        seed=0,
        policy_kwargs={"net_arch": [16]},
    )
    model.learn()
    assert model.search.generation == 2 and model.num_timesteps == 2 * 5 * 20 == model.replay_buffer.size()
    model.learn()  # continues the same search: already at max_generations
    assert model.search.generation == 2
    model.save(tmp_path / "es.zip")
    back = TD3.load(tmp_path / "es.zip")  # a plain TD3 zip: the search is not in it
    assert not any(hasattr(back, name) for name in ("search", "es_options", "env_fn"))
    np.testing.assert_array_equal(actor_params(back), actor_params(model))
    with pytest.raises(ValueError, match="env_fn"):
        ESTD3("MlpPolicy", env, es_options=opts, policy_kwargs={"net_arch": [16]}).learn()
    with pytest.raises(TypeError, match="ESTrainingOptions"):
        ESTD3("MlpPolicy", env, es_options={"population_size": 3})


@pytest.mark.parametrize("algorithm, cls", [("td3", TD3), ("ddpg", DDPG)])
def test_the_es_agent_is_built_as_one_and_trained_in_place(algorithm, cls, tmp_path):
    """build_es_agent builds the course's agent as an ESTD3 (same networks, same draws as
    build_agent's); train_es trains that object; its zip is a plain TD3/DDPG zip; an agent that
    is not an ESTD3 is refused with the line that says how to build one."""
    agent = tiny_es_agent(algorithm=algorithm)
    plain = tiny_agent(algorithm=algorithm)
    assert isinstance(agent, ESTD3) and isinstance(agent, type(plain)) and isinstance(agent, cls)
    np.testing.assert_array_equal(actor_params(agent), actor_params(plain))
    assert (agent.actor_learning_rate, agent.gradient_threshold) == (plain.actor_learning_rate, plain.gradient_threshold)
    seen = []

    def condition(model):  # asked of the agent itself, not a copy
        seen.append(model is agent)
        model.save(tmp_path / "asked.zip")  # what the command line's stop condition does
        return True, {}

    result = train_es(
        agent, ENV_ID, tiny_es(stop_training_criteria="GenerationReward", stop_training_value=-1e9), stop_condition=condition
    )
    assert seen == [True] and result.stopped_by == "condition"
    assert agent.num_timesteps == result.total_steps == 100 and agent.search.generation == 1
    back = type(plain).load(tmp_path / "asked.zip")  # the search, options and env factory are not in it
    assert not any(hasattr(back, name) for name in ("search", "es_options", "env_fn"))
    assert back.gradient_threshold == agent.gradient_threshold
    again = ES_ALGORITHMS[algorithm].load(tmp_path / "asked.zip", env=gym.make(ENV_ID))  # a saved agent, as an ES one
    assert isinstance(again, type(agent)) and train_es(again, ENV_ID, tiny_es(max_generations=1)).num_generations == 1
    with pytest.raises(TypeError, match="build_es_agent"):
        train_es(plain, ENV_ID, tiny_es())
    assert plain.num_timesteps == 0
    with pytest.raises(TypeError, match="TD3"):
        ESTrainer(build_agent("sac", gym.make(ENV_ID), config=TINY, seed=0), ENV_ID, tiny_es())
    with pytest.raises(ValueError, match="TD3 or DDPG"):
        build_es_agent("sac", gym.make(ENV_ID), config=TINY)
    with pytest.raises(TypeError, match="subclass of CourseTD3"):
        build_agent("td3", gym.make(ENV_ID), config=TINY, algorithm_class=SAC)


def test_es_save_agent_criterion_saves_the_returned_policy(tmp_path):
    agent = tiny_es_agent()
    opts = tiny_es(
        save_agent_criteria="GenerationReward",
        save_agent_value=-1e9,
        save_agent_directory=str(tmp_path),
        returned_policy="MeanPolicy",
    )
    trainer = ESTrainer(agent, ENV_ID, opts)
    trainer.train()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["Agent1.zip", "Agent2.zip"]
    np.testing.assert_array_equal(actor_params(TD3.load(tmp_path / "Agent2.zip")), trainer.mean.astype(np.float32))


class _Interrupt(BaseCallback):
    """Raises, as a crash would, once ``on_step`` has been called ``calls`` times."""

    def __init__(self, calls: int):
        super().__init__()
        self.calls = calls

    def _on_step(self) -> bool:
        if self.n_calls >= self.calls:
            raise KeyboardInterrupt
        return True


def test_interrupted_es_run_resumes_exactly(tmp_path):
    straight = ESTrainer(tiny_es_agent(), ENV_ID, tiny_es(max_generations=3, checkpoint_frequency=1))
    full = straight.train()
    with pytest.raises(KeyboardInterrupt):
        train_es(
            tiny_es_agent(),
            ENV_ID,
            tiny_es(max_generations=3, checkpoint_frequency=1),
            checkpoint_dir=tmp_path,
            callbacks=[_Interrupt(3)],
        )
    assert ESResult.load(tmp_path / "es_result.json").num_generations == 2
    agent = tiny_es_agent(seed=7)
    resumed = ESTrainer(agent, ENV_ID, tiny_es(max_generations=3, checkpoint_frequency=1), checkpoint_dir=tmp_path)
    res = resumed.train(resume=True)
    assert res.column("fitness") == full.column("fitness")
    np.testing.assert_array_equal(res.column("critic_loss"), full.column("critic_loss"))
    np.testing.assert_array_equal(actor_params(agent), actor_params(straight.agent))
    np.testing.assert_array_equal(resumed.rl_actor_parameters, straight.rl_actor_parameters)


def test_checkpoint_of_an_earlier_version_is_refused(tmp_path):
    """Earlier versions wrote pickles (``es_state.pkl``, ``rng_state.pkl``), which can run code
    when read: such a folder is neither resumed nor overwritten without being asked."""
    (tmp_path / "es_state.pkl").write_bytes(pickle.dumps({"generation": 1}))
    with pytest.raises(CheckpointError, match="incomplete|earlier version"):
        ESTrainer(tiny_es_agent(), ENV_ID, tiny_es(), checkpoint_dir=tmp_path).train(resume=True)
    with pytest.raises(RunExistsError, match="--resume.*--overwrite"):
        ESTrainer(tiny_es_agent(), ENV_ID, tiny_es(), checkpoint_dir=tmp_path).train()
    ESTrainer(tiny_es_agent(), ENV_ID, tiny_es(max_generations=1), checkpoint_dir=tmp_path).train(overwrite=True)
    assert not (tmp_path / "es_state.pkl").exists() and (tmp_path / "es_state.json").is_file()
    marker = json.loads((tmp_path / "es_state.json").read_text())
    marker["format"] = 2
    (tmp_path / "es_state.json").write_text(json.dumps(marker))
    with pytest.raises(CheckpointError, match="earlier version"):
        ESTrainer(tiny_es_agent(), ENV_ID, tiny_es(), checkpoint_dir=tmp_path).train(resume=True)


def test_results_round_trip_with_their_stop_state():
    """A result keeps how its run stopped through save and load; a field no version writes (an
    earlier version's ``total_env_steps``, a typo) is refused by name, not read."""
    base = {"window": 2, "wall_time_s": 1.0, "info": {}}
    r = TrainingResult.from_dict(
        {**base, "stop_reason": "AverageReward 3 >= 2", "stopped_by": "criterion", "stop_criterion": "AverageReward"}
    )
    assert TrainingResult.from_dict(r.to_dict()) == r
    assert (r.stopped_by, r.stop_criterion) == ("criterion", "AverageReward")
    with pytest.raises(TypeError, match="unknown fields"):
        TrainingResult.from_dict({**base, "episodez": []})
    with pytest.raises(TypeError, match=r"unknown fields \['total_env_steps'\]"):
        ESResult.from_dict({**base, "total_env_steps": 7, "generations": []})
    with pytest.raises(ValueError, match="stopped_by must be one of"):
        TrainingResult.from_dict({**base, "stopped_by": "luck"})


def test_es_result_plot_lives_in_viz():
    import matplotlib.pyplot as plt

    from course_lib.viz.plots import plot_es_fitness

    r = ESResult(window=2)
    for best in (1.0, 3.0):
        r.add_generation(
            {"best_fitness": best, "mean_fitness": 0.0, "elite_mean_fitness": 0.5, "rl_actor_fitness": 0.2, "total_steps": 10}
        )
    assert r.total_steps == 10 and r.column("total_steps") == [10, 10]
    fig = r.plot()
    assert len(fig.axes[0].lines) == 5
    fig2, ax = plt.subplots()
    assert plot_es_fitness(r, ax=ax) is fig2 and len(ax.lines) == 5
    plt.close(fig)
    plt.close(fig2)


# ----------------------------------------------------------------------------- checkpoints
def test_restore_agent_keeps_the_agents_rates_and_hooks(tmp_path):
    config = {
        **TINY,
        "agent": {**TINY["agent"], "actor_learning_rate": 5e-4, "critic_learning_rate": 1e-3},
        "gradient_threshold": 1.0,
    }
    trained = tiny_agent(seed=1, **config)
    train(
        trained,
        options=TrainingOptions(max_episodes=2, max_steps_per_episode=50, stop_training_criteria="None"),
        progress_bar=False,
    )
    save_agent_state(trained, tmp_path / "agent.pt")
    slower = {**config, "agent": {**config["agent"], "actor_learning_rate": 1e-4}}
    agent = tiny_agent(seed=2, **slower)
    optimiser = agent.actor.optimizer
    restore_agent(agent, tmp_path / "agent.pt")
    assert agent.actor.optimizer is optimiser and optimiser.param_groups[0]["lr"] == 1e-4  # the agent's own rate
    assert getattr(optimiser, "_course_gradient_threshold", None) is not None  # and its hooks
    for k, v in trained.policy.state_dict().items():
        assert th.equal(v, agent.policy.state_dict()[k]), k
    assert (agent.num_timesteps, agent._n_updates) == (trained.num_timesteps, trained._n_updates)
    assert agent.num_timesteps == 100 and agent._n_updates > 0
    assert optimiser.state_dict()["state"][0]["step"] == trained.actor.optimizer.state_dict()["state"][0]["step"]
    sac = build_agent("sac", gym.make(ENV_ID), config=TINY, seed=0)
    with pytest.raises(CheckpointError, match="policy|another agent"):
        restore_agent(sac, tmp_path / "agent.pt")
    with pytest.raises(CheckpointError, match="No agent file"):
        restore_agent(agent, tmp_path / "missing.pt")
    trained.save(tmp_path / "agent.zip")  # SB3's own format (with pickled entries) is not read
    with pytest.raises(CheckpointError, match="cannot be read"):
        restore_agent(agent, tmp_path / "agent.zip")


def test_restore_agent_puts_back_sac_entropy_coefficient(tmp_path):
    sac = build_agent(
        "sac", gym.make(ENV_ID, max_episode_steps=50), config={**TINY, "agent": {**TINY["agent"], "ent_coef": "auto"}}, seed=0
    )
    train(
        sac, options=TrainingOptions(max_episodes=2, max_steps_per_episode=50, stop_training_criteria="None"), progress_bar=False
    )
    save_agent_state(sac, tmp_path / "sac.pt")
    fresh = build_agent("sac", gym.make(ENV_ID), config={**TINY, "agent": {**TINY["agent"], "ent_coef": "auto"}}, seed=3)
    restore_agent(fresh, tmp_path / "sac.pt")
    assert isinstance(fresh, SAC) and fresh.log_ent_coef.item() == sac.log_ent_coef.item() != 0.0


def test_write_checkpoint_writes_the_marker_last(tmp_path):
    def text(content):
        return lambda path: path.write_text(content)

    write_checkpoint(tmp_path, {"a.txt": text("1")}, marker="state.json", state={"episodes": 1})
    marker = json.loads((tmp_path / "state.json").read_text())
    assert (tmp_path / "a.txt").read_text() == "1" and not (tmp_path / "tmp").exists()
    assert marker["episodes"] == 1 and marker["files"]["a.txt"]["bytes"] == 1 and len(marker["files"]["a.txt"]["sha256"]) == 64
    assert read_checkpoint(tmp_path)["episodes"] == 1

    def disk_full(path):
        path.write_bytes(b"x" * 1000)  # half a file, then the disk is full
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError, match="No space"):
        write_checkpoint(tmp_path, {"a.txt": text("2"), "b.txt": disk_full}, marker="state.json")
    assert (tmp_path / "a.txt").read_text() == "1" and read_checkpoint(tmp_path)["episodes"] == 1  # the last one stands
    assert not (tmp_path / "tmp").exists()  # and nothing half-written is left
    write_checkpoint(tmp_path, {"a.txt": text("3")}, marker="state.json")
    assert (tmp_path / "a.txt").read_text() == "3" and not (tmp_path / "tmp").exists()
    with pytest.raises(ValueError, match="marker"):
        write_checkpoint(tmp_path, {"state.json": text("{}")}, marker="state.json")


# ----------------------------------------------------------------------------- short mode
def test_short_mode_is_an_argument(monkeypatch):
    assert short_mode is is_short_mode and not is_short_mode()
    opts = TrainingOptions(max_episodes=300, max_steps_per_episode=100, stop_training_criteria="None")
    agent = build_agent("td3", gym.make(ENV_ID), config=TINY, seed=0)
    result = train(agent, options=opts, progress_bar=False, short=True)
    assert result.total_steps == 300 and result.info["short_mode"] is True
    r = train_es(tiny_es_agent(), ENV_ID, tiny_es(max_generations=50), short=True)
    assert r.num_generations == 2 and r.info["short_mode"] is True
    monkeypatch.setenv("COURSE_SHORT", "1")
    assert is_short_mode()
    r = train_es(tiny_es_agent(), ENV_ID, tiny_es(max_generations=3), short=False)
    assert r.num_generations == 3 and r.info["short_mode"] is False
    with pytest.raises(TypeError, match="short"):
        train(agent, options=opts, short="yes")


def test_train_rejects_bad_input(tmp_path):
    agent = tiny_agent()
    with pytest.raises(TypeError, match="TrainingOptions"):
        train(agent, options={"max_episodes": 3})
    with pytest.raises(TypeError, match="Evaluator"):
        train(agent, options=TrainingOptions(max_episodes=1), evaluator={"num_episodes": 1})
    with pytest.raises(ValueError, match="checkpoint_dir"):
        train(agent, options=TrainingOptions(max_episodes=1), resume=True)
    es_agent = tiny_es_agent()
    with pytest.raises(TypeError, match="ESTrainingOptions"):
        train_es(es_agent, ENV_ID, TrainingOptions())
    with pytest.raises(FileNotFoundError, match="Nothing to resume"):
        train_es(es_agent, ENV_ID, tiny_es(), checkpoint_dir=tmp_path, resume=True)
    with pytest.raises(ValueError, match="checkpoint_dir"):
        ESTrainer(es_agent, ENV_ID, tiny_es()).train(resume=True)
