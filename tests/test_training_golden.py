"""Seeded training gives the recorded numbers: to float rounding on any x86 CPU, and exactly
where one run computes the same thing twice.

``tests/data/golden_training.json`` holds values recorded on one machine (an Intel Xeon) for
short seeded runs of each training kind (SB3 TD3 / DDPG / SAC through ``train``, and ES-TD3
through ``train_es``: the original loop, CEM-RL's variant, and a run resumed from a
checkpoint): the episode rewards, losses, fitnesses, counters and the final actor parameters.

*Tolerant*: the recorded floats. Another CPU takes other code paths in MKL (the BLAS under
torch), whose sums round differently in the last digits: for an episode of an earlier version of
the TD3 run an AMD EPYC gave -126.13943654438481 where the Xeon gave -126.13943684240803. So a
float is compared to ``RTOL * max|recorded|`` over its array (:func:`_assert_close`),
``RTOL = 1e-5``. Measured on the Xeon by forcing MKL's other code paths (``MKL_CBWR=COMPATIBLE``
and ``AVX2``, the paths another CPU takes), every run stays within 2.5 % of that tolerance; a real
change goes far outside it: a critic learning rate 0.1 % larger moves the TD3 run's critic losses
30 times the tolerance and its actor 100 times (:func:`test_the_tolerance_sees_a_small_real_change`).
Integers, booleans and counters are compared exactly.

*Exact*: a run interrupted and resumed from its checkpoint against the same run never
interrupted, both made in the same test on the same machine.

The runs use Pendulum-v1 (Gymnasium's, which does not change with the course) with tiny
networks, and agents with the course's own parts: critic paths, the per-parameter gradient
threshold, separate actor and critic learning rates, L2 factors, the output-layer
initialisation, Gaussian and Ornstein-Uhlenbeck exploration. To record the values again (only
when a change is *meant* to change the numbers), run ``python tests/test_training_golden.py``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import pathlib
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

import course_lib  # noqa: F401  (registers the environments)
from course_lib.agents import build_agent
from course_lib.training import ESTrainer, ESTrainingOptions, Evaluator, TrainingOptions, build_es_agent, train

GOLDEN = pathlib.Path(__file__).parent / "data" / "golden_training.json"
ENV_ID = "Pendulum-v1"

#: A TD3 / DDPG agent with the course's parts, small enough to store its actor whole.
COURSE_CONFIG = {
    "agent": {
        "actor_learning_rate": 5e-4,
        "critic_learning_rate": 1e-3,
        "buffer_size": 10_000,
        "batch_size": 32,
        "learning_starts": 50,
        "gamma": 0.98,
        "target_policy_noise": 0.4,
        "target_noise_clip": 1.0,
    },
    "exploration": {"type": "gaussian", "std": 0.5},
    "gradient_threshold": 1.0,
    "l2_regularization": {"actor": 1e-5, "critic": 2e-4},
    "networks": {
        "actor": [16],
        "critic": {"observation": [16], "action": [16], "joint": [], "merge": "add"},
        "output_init": 5e-3,
    },
}
SAC_CONFIG = {
    "agent": {
        "actor_learning_rate": 1e-4,
        "critic_learning_rate": 5e-4,
        "buffer_size": 10_000,
        "batch_size": 32,
        "learning_starts": 50,
        "ent_coef": "auto",
    },
    "gradient_threshold": 1.0,
    "networks": {"actor": [16], "actor_mean_head": [8], "actor_std": "softplus", "critic": {"joint": [16]}},
}
ES_CONFIG = {  # the ES tests' tiny TD3
    "agent": {"learning_rate": 1e-3, "buffer_size": 10_000, "batch_size": 32, "learning_starts": 32, "gamma": 0.98},
    "gradient_threshold": None,
    "networks": {"actor": [16], "critic": {"joint": [16]}},
}


def _env() -> gym.Env:
    """Pendulum with 60-step episodes (its own time limit: ``train`` keeps the agent's env)."""
    return gym.make(ENV_ID, max_episode_steps=60)


def _vector(module) -> list[float]:
    return [float(x) for x in th.nn.utils.parameters_to_vector(module.parameters()).detach().cpu().numpy()]


def _digest(agent) -> str:
    """sha256 of every tensor of the policy (actor, critics and their targets)."""
    h = hashlib.sha256()
    for name, tensor in sorted(agent.policy.state_dict().items()):
        h.update(name.encode())
        h.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


def _floats(values) -> list[float]:
    return [float(v) for v in values]


def _sb3_record(agent, result) -> dict:
    record = {
        "episode_rewards": _floats(result.episode_rewards),
        "episode_steps": [int(s) for s in result.episode_steps],
        "actor_losses": _floats(result.actor_losses),
        "critic_losses": _floats(result.critic_losses),
        "evaluation_statistics": _floats(result.evaluation_statistics),
        "total_steps": int(result.total_steps),
        "num_timesteps": int(agent.num_timesteps),
        "buffer_size": int(agent.replay_buffer.size()),
        "actor": _vector(agent.actor),
        "policy_sha256": _digest(agent),  # compared only between two runs on one machine
    }
    if hasattr(agent, "log_ent_coef"):
        record["ent_coef"] = float(agent.log_ent_coef.exp().item())
    return record


def _options(episodes: int, **kw) -> TrainingOptions:
    return TrainingOptions(
        max_episodes=episodes, max_steps_per_episode=60, score_averaging_window_length=2, stop_training_criteria="None", **kw
    )


def run_td3() -> dict:
    agent = build_agent("td3", _env(), config=COURSE_CONFIG, seed=5)
    evaluator = Evaluator(evaluation_frequency=2, num_episodes=1, seed=77)
    result = train(agent, options=_options(3), evaluator=evaluator, progress_bar=False)
    return _sb3_record(agent, result)


def run_ddpg() -> dict:
    config = {**COURSE_CONFIG, "exploration": {"type": "ou", "std": 0.3, "mean_attraction": 1.0, "dt": 0.05}}
    config["agent"] = {k: v for k, v in COURSE_CONFIG["agent"].items() if not k.startswith("target_")}
    config["agent"]["train_freq"] = 2
    agent = build_agent("ddpg", _env(), config=config, seed=6)
    result = train(agent, options=_options(3), progress_bar=False)
    return _sb3_record(agent, result)


def run_sac() -> dict:
    agent = build_agent("sac", _env(), config=SAC_CONFIG, seed=7)
    result = train(agent, options=_options(2), evaluator=Evaluator(evaluation_frequency=1, num_episodes=1), progress_bar=False)
    return _sb3_record(agent, result)


def run_td3_four() -> dict:
    """Four episodes straight: what the resumed run below must give."""
    agent = build_agent("td3", _env(), config=COURSE_CONFIG, seed=5)
    result = train(agent, options=_options(4, checkpoint_frequency=1), progress_bar=False)
    return _sb3_record(agent, result)


def _es_record(trainer, result) -> dict:
    agent = trainer.agent
    return {
        "fitness": [_floats(f) for f in result.column("fitness")],
        "critic_loss": _floats(result.column("critic_loss")),
        "actor_loss": _floats(result.column("actor_loss")),
        "mean_std": _floats(result.column("mean_std")),
        "damping": _floats(result.column("damping")),
        "gradient_steps": [int(g) for g in result.column("gradient_steps")],
        "rl_actor_in_elite": [bool(b) for b in result.column("rl_actor_in_elite")],
        "best_fitness": float(result.best_fitness),
        "num_timesteps": int(agent.num_timesteps),
        "buffer_size": int(agent.replay_buffer.size()),
        "actor": _vector(agent.actor),
        "rl_actor": _floats(trainer.rl_actor_parameters),
        "mean": _floats(trainer.mean),
        "variance": _floats(trainer.variance),
        "policy_sha256": _digest(agent),  # compared only between two runs on one machine
    }


def _es_options(**kw) -> ESTrainingOptions:
    base = dict(population_size=4, max_generations=2, max_steps_per_episode=20, train_epochs=2, seed=3)
    return ESTrainingOptions(**{**base, **kw})


def run_es() -> dict:
    agent = build_es_agent("td3", gym.make(ENV_ID), config=ES_CONFIG, seed=3)
    trainer = ESTrainer(agent, ENV_ID, _es_options())
    return _es_record(trainer, trainer.train())


def run_es_variant() -> dict:
    """CEM-RL's variant, uniform mixing, two episodes per actor, the mean returned, on an agent
    with the course's parts (critic paths, gradient threshold, L2, two learning rates)."""
    config = {**COURSE_CONFIG, "agent": {**COURSE_CONFIG["agent"], "learning_starts": 32}}
    config.pop("exploration")
    agent = build_es_agent("td3", gym.make(ENV_ID), config=config, seed=4)
    opts = _es_options(
        max_generations=3,
        population_actor_steps=3,
        population_update_method="UniformMixing",
        evaluations_per_individual=2,
        returned_policy="MeanPolicy",
        seed=4,
    )
    trainer = ESTrainer(agent, ENV_ID, opts)
    return _es_record(trainer, trainer.train())


def run_es_resumed(tmp) -> dict:
    first = build_es_agent("td3", gym.make(ENV_ID), config=ES_CONFIG, seed=3)
    ESTrainer(first, ENV_ID, _es_options(max_generations=2), checkpoint_dir=tmp).train()
    agent = build_es_agent("td3", gym.make(ENV_ID), config=ES_CONFIG, seed=99)
    trainer = ESTrainer(agent, ENV_ID, _es_options(max_generations=3), checkpoint_dir=tmp)
    return _es_record(trainer, trainer.train(resume=True))


RUNS = {
    "td3": run_td3,
    "ddpg": run_ddpg,
    "sac": run_sac,
    "td3_four": run_td3_four,
    "es": run_es,
    "es_variant": run_es_variant,
    "es_resumed": run_es_resumed,
}


def _run(name: str, tmp: pathlib.Path) -> dict:
    func = RUNS[name]
    return func(tmp) if name.endswith("resumed") else func()


#: Relative tolerance of a recorded float, against the largest magnitude in its array (see the
#: module docstring for why it is this).
RTOL = 1e-5
#: What only an exact comparison can check: not kept in the recorded file.
EXACT_ONLY = ("policy_sha256",)


def _recorded(record: dict) -> dict:
    """``record`` as the golden file keeps it (without what only an exact comparison checks)."""
    return {k: v for k, v in record.items() if k not in EXACT_ONLY}


def _assert_same(got, want, where: str, rtol: float = 0.0):
    """``got`` equals ``want``: exactly (``rtol=0``), or each float array within
    ``rtol * max|want|`` of its array; integers, booleans and strings always exactly."""
    if isinstance(want, dict):
        assert set(got) == set(want), f"{where}: keys {sorted(got)} != {sorted(want)}"
        for key in want:
            _assert_same(got[key], want[key], f"{where}.{key}", rtol)
    elif isinstance(want, list):
        assert len(got) == len(want), f"{where}: length {len(got)} != {len(want)}"
        if want and isinstance(want[0], list):
            for i, (g, w) in enumerate(zip(got, want, strict=True)):
                _assert_same(g, w, f"{where}[{i}]", rtol)
        elif rtol and want and isinstance(want[0], float):
            _assert_floats_close(np.asarray(got, dtype=float), np.asarray(want, dtype=float), where, rtol)
        else:
            np.testing.assert_array_equal(np.asarray(got), np.asarray(want), err_msg=where)
    elif isinstance(want, float):
        if rtol:
            _assert_floats_close(np.asarray([got], dtype=float), np.asarray([want], dtype=float), where, rtol)
        elif math.isnan(want):
            assert math.isnan(got), f"{where}: {got} != nan"
        else:
            assert got == want, f"{where}: {got!r} != {want!r}"
    else:
        assert got == want, f"{where}: {got!r} != {want!r}"


def _assert_floats_close(got: np.ndarray, want: np.ndarray, where: str, rtol: float) -> None:
    """NaN where NaN was recorded; elsewhere within ``rtol`` times the array's largest magnitude."""
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want), err_msg=f"{where}: NaN in other places")
    finite = ~np.isnan(want)
    if not finite.any():
        return
    scale = float(np.max(np.abs(want[finite])))
    np.testing.assert_allclose(got[finite], want[finite], rtol=0, atol=rtol * scale, err_msg=where)


def _assert_close(got: dict, want: dict, where: str) -> None:
    """A run's record against the recorded one, to float rounding on another CPU."""
    _assert_same(_recorded(got), want, where, RTOL)


@pytest.fixture(autouse=True)
def full_mode(monkeypatch):
    monkeypatch.delenv("COURSE_SHORT", raising=False)


@pytest.mark.parametrize("name", list(RUNS))
def test_seeded_training_gives_the_recorded_numbers(name, tmp_path):
    golden = json.loads(GOLDEN.read_text())
    _assert_close(_run(name, tmp_path), golden[name], name)


#: The TD3 run's episode rewards with portable floats (MKL_CBWR=COMPATIBLE and
#: ATEN_CPU_CAPABILITY=default), recorded on an Intel Xeon. MKL documents COMPATIBLE as one code
#: path on every x86 CPU; for an earlier version of this run (with a critic warm-up, since
#: removed) MKL's COMPATIBLE path alone gave its second episode the same to the last bit on an
#: Intel Xeon and an AMD EPYC (-126.13943645497784, where without it the Xeon gave
#: -126.13943684240803 and the EPYC -126.13943654438481). Torch's own kernels are held too: with
#: the Xeon's AVX-512 kernels this run's second episode is -141.43425050153746.
PORTABLE_TD3_REWARDS = [-396.08242988586426, -141.434245260054, -504.09004831314087]


def _portable_td3_rewards(**env_vars) -> list[float]:
    """The TD3 run's episode rewards in a fresh process (MKL reads its setting once) with
    COURSE_PORTABLE_FLOATS=1 and ``env_vars``."""
    code = (
        "import json, os, sys; sys.path.insert(0, 'tests'); os.environ.pop('COURSE_SHORT', None)\n"
        "import course_lib; course_lib.configure_torch(1)\n"
        "import test_training_golden as g; print(json.dumps(g.run_td3()['episode_rewards']))"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("MKL_CBWR", "ATEN_CPU_CAPABILITY")}
    env.update(COURSE_PORTABLE_FLOATS="1", **env_vars)
    root = pathlib.Path(__file__).resolve().parent.parent
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=root, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_portable_floats_give_one_answer_on_every_x86_cpu():
    """Exact between two runs on this machine: with its own instruction sets, and with MKL's
    and oneDNN's held to the baseline ones another CPU may be limited to (portable floats hold
    MKL's code path and torch's kernels; these ask more of them); tolerant against the recorded
    values (recorded on one machine)."""
    own = _portable_td3_rewards()
    restricted = _portable_td3_rewards(MKL_ENABLE_INSTRUCTIONS="SSE4_2", ONEDNN_MAX_CPU_ISA="SSE41")
    assert own == restricted
    _assert_same(own, PORTABLE_TD3_REWARDS, "portable td3", RTOL)


def test_the_tolerance_sees_a_small_real_change(monkeypatch):
    """The guard is not blind: a critic learning rate 0.1 % larger fails it."""
    config = {**COURSE_CONFIG, "agent": {**COURSE_CONFIG["agent"], "critic_learning_rate": 1.001e-3}}
    monkeypatch.setitem(globals(), "COURSE_CONFIG", config)
    golden = json.loads(GOLDEN.read_text())
    with pytest.raises(AssertionError):
        _assert_close(run_td3(), golden["td3"], "td3")


class _Interrupt(BaseCallback):
    """Stops training with an exception at a given step, as a crash or Ctrl-C would."""

    def __init__(self, at_step: int):
        super().__init__()
        self.at_step = at_step

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.at_step:
            raise KeyboardInterrupt(f"interrupted at step {self.num_timesteps}")
        return True


@pytest.mark.parametrize(
    "name, build, options, evaluator, at_step",
    [
        (
            "td3_four",
            lambda: build_agent("td3", _env(), config=COURSE_CONFIG, seed=5),
            _options(4, checkpoint_frequency=2),
            None,
            150,
        ),
        (
            "sac",
            lambda: build_agent("sac", _env(), config=SAC_CONFIG, seed=7),
            _options(2, checkpoint_frequency=1),
            Evaluator(evaluation_frequency=1, num_episodes=1),
            90,
        ),
    ],
)
def test_interrupted_run_resumes_as_the_uninterrupted_one(tmp_path, name, build, options, evaluator, at_step):
    """A run interrupted mid-episode and resumed from its last checkpoint (written between two
    episodes) gives, to the last bit, the numbers of the same run never interrupted (made here)."""
    uninterrupted = build()
    whole = train(uninterrupted, options=options, evaluator=evaluator, progress_bar=False)
    kw = dict(options=options, evaluator=evaluator, checkpoint_dir=tmp_path / "run", progress_bar=False)
    with pytest.raises(KeyboardInterrupt):
        train(build(), callbacks=[_Interrupt(at_step)], **kw)
    agent = build()  # a new process builds a fresh agent
    result = train(agent, resume=True, **kw)
    _assert_same(_sb3_record(agent, result), _sb3_record(uninterrupted, whole), f"{name} resumed")


def test_interrupted_es_run_resumes_as_the_uninterrupted_one(tmp_path):
    """Two generations, a checkpoint, a new process's trainer resuming to three: the numbers of
    three generations straight, to the last bit."""
    straight = build_es_agent("td3", gym.make(ENV_ID), config=ES_CONFIG, seed=3)
    trainer = ESTrainer(straight, ENV_ID, _es_options(max_generations=3))
    whole = _es_record(trainer, trainer.train())
    _assert_same(_run("es_resumed", tmp_path), whole, "es resumed")


def record(path: pathlib.Path = GOLDEN) -> dict:
    import tempfile

    os.environ.pop("COURSE_SHORT", None)
    th.set_num_threads(1)
    out = {}
    for name in RUNS:
        with tempfile.TemporaryDirectory() as tmp:
            out[name] = _recorded(_run(name, pathlib.Path(tmp)))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    record(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else GOLDEN)
