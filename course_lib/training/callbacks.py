"""SB3 callbacks that carry the original's training options: episodes, evaluation, stopping,
saving, checkpoints, the data logger and the progress bar."""

from __future__ import annotations

import json
import math
import pathlib
import time

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from .options import Evaluator, TrainingOptions, criterion_value
from .results import TrainingResult

__all__ = ["TrainingMonitor", "evaluate_policy_returns", "CHECKPOINT_FILES"]

#: Files of a checkpoint directory.
CHECKPOINT_FILES = {"agent": "agent.zip", "buffer": "replay_buffer.pkl", "result": "result.json", "state": "state.json"}


def evaluate_policy_returns(agent, env, num_episodes: int, max_steps: int, seeds=None) -> list[float]:
    """Greedy (deterministic) returns of ``agent`` on ``env``, one per episode."""
    returns = []
    for i in range(num_episodes):
        obs, _ = env.reset(seed=None if seeds is None else int(seeds[i]))
        total = 0.0
        for _ in range(max_steps):
            action, _ = agent.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            if terminated or truncated:
                break
        returns.append(total)
    return returns


class TrainingMonitor(BaseCallback):
    """One callback for the whole training-options vocabulary.

    After each finished episode it records the episode in a :class:`TrainingResult` (the data
    logger), logs ``charts/*`` and ``losses/*`` scalars to SB3's logger, runs the
    :class:`Evaluator` when due, saves the agent when the save criterion is met, writes a
    checkpoint when due, updates the progress bar and stops training when the stop criterion
    is met or ``max_episodes`` is reached.
    """

    def __init__(
        self,
        options: TrainingOptions,
        result: TrainingResult,
        evaluator: Evaluator | None = None,
        eval_env=None,
        checkpoint_dir=None,
        progress_bar: bool = True,
        max_episodes: int | None = None,
        verbose: int = 0,
        max_total_steps: int | None = None,
        stop_condition=None,
    ):
        super().__init__(verbose)
        self.stop_condition = stop_condition  # extra check once the stop criterion is met (see train)
        self.options, self.result, self.evaluator, self.eval_env = options, result, evaluator, eval_env
        self.checkpoint_dir = pathlib.Path(checkpoint_dir) if checkpoint_dir else None
        self.max_episodes = max_episodes or options.max_episodes
        self.max_total_steps = max_total_steps  # steps in this run; stop at the first episode end past it
        self.show_progress = progress_bar
        self._bar = None
        self._checkpoint_due = False
        self._last_checkpoint = -math.inf  # perf_counter() of the last checkpoint written
        self._reset_episode()

    # ------------------------------------------------------------------ episode bookkeeping
    def _reset_episode(self):
        self._ep_reward, self._ep_steps = 0.0, 0
        self._actor_losses, self._critic_losses = [], []

    def _on_training_start(self) -> None:
        self._t0 = time.perf_counter()
        self._steps_at_start = self.num_timesteps
        self._wall0 = self.result.wall_time_s
        if self.show_progress:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=self.max_episodes, initial=self.result.episodes, unit="episode", desc="training")

    def _on_training_end(self) -> None:
        self.result.wall_time_s = self._wall0 + time.perf_counter() - self._t0
        if self._bar is not None:
            self._bar.close()

    def _on_step(self) -> bool:
        if len(self.locals["dones"]) != 1:
            raise ValueError("TrainingMonitor counts episodes of a single environment; use n_envs=1.")
        self._ep_reward += float(self.locals["rewards"][0])
        self._ep_steps += 1
        values = self.model.logger.name_to_value
        if "train/actor_loss" in values:
            self._actor_losses.append(float(values["train/actor_loss"]))
        if "train/critic_loss" in values:
            self._critic_losses.append(float(values["train/critic_loss"]))
        if not self.locals["dones"][0]:
            return True
        return self._on_episode_end()

    def _on_episode_end(self) -> bool:
        r = self.result
        mean = lambda v: float(np.mean(v)) if v else math.nan  # noqa: E731
        r.add_episode(self._ep_reward, self._ep_steps, self.num_timesteps, mean(self._actor_losses), mean(self._critic_losses))
        self._reset_episode()
        log = self.model.logger
        log.record("charts/episode_reward", r.episode_rewards[-1])
        log.record("charts/average_reward", r.average_rewards[-1])
        log.record("charts/episode_steps", r.episode_steps[-1])
        log.record("losses/actor", r.actor_losses[-1])
        log.record("losses/critic", r.critic_losses[-1])
        steps_done = self.num_timesteps - self._steps_at_start
        budget_used = self.max_total_steps is not None and steps_done >= self.max_total_steps
        ev = self.evaluator
        if ev is not None and self.eval_env is not None and (r.episodes % ev.evaluation_frequency == 0 or budget_used):
            seeds = None
            if ev.seed is not None:
                seeds = [ev.seed + 1000 * len(r.evaluation_statistics) + i for i in range(ev.num_episodes)]
            returns = evaluate_policy_returns(
                self.model, self.eval_env, ev.num_episodes, self.options.max_steps_per_episode, seeds
            )
            r.add_evaluation(r.episodes, ev.summarise(returns), returns)
            log.record("charts/evaluation_statistic", r.evaluation_statistics[-1])
        o = self.options
        save_value = criterion_value(o.save_agent_criteria, r)
        if save_value is not None and save_value >= o.save_agent_value:
            folder = pathlib.Path(o.save_agent_directory)
            folder.mkdir(parents=True, exist_ok=True)
            self.model.save(folder / f"Agent{r.episodes}.zip")
        stop_value = criterion_value(o.stop_training_criteria, r)
        stop = stop_value is not None and stop_value >= o.stop_training_value
        if stop and self.stop_condition is not None and self._condition_due(o.stop_training_criteria):
            stop, why = self.stop_condition(self.model)
            r.info.setdefault("stop_checks", []).append({"episode": r.episodes, "passed": bool(stop), "report": why})
            log.record("charts/stop_check_passed", float(stop))
        elif stop and self.stop_condition is not None:
            stop = False  # asked already about this evaluation
        if stop:
            r.stop_reason = f"{o.stop_training_criteria} {stop_value:.4g} >= {o.stop_training_value:.4g}"
            if self.stop_condition is not None:
                r.stop_reason += " and the stop condition holds"
        elif r.episodes >= self.max_episodes:
            r.stop_reason = f"reached {r.episodes} episodes"
        elif budget_used:
            r.stop_reason = f"used the step budget of {self.max_total_steps} steps ({steps_done} steps)"
        if self._bar is not None:
            post = {"reward": f"{r.episode_rewards[-1]:.3g}", "avg": f"{r.average_rewards[-1]:.3g}"}
            if r.evaluation_statistics:
                post["eval"] = f"{r.evaluation_statistics[-1]:.3g}"
            self._bar.set_postfix(post, refresh=False)
            self._bar.update(1)
        log.dump(self.num_timesteps)
        finished = bool(r.stop_reason)
        if finished:
            # SB3 stores a step's transition only after on_step returns True; store this last
            # one ourselves (SB3's own call) so that neither the buffer nor a checkpoint loses it.
            if getattr(self.model, "replay_buffer", None) is not None:
                loc = self.locals
                self.model._store_transition(
                    self.model.replay_buffer, loc["buffer_actions"], loc["new_obs"], loc["rewards"], loc["dones"], loc["infos"]
                )
            if self.checkpoint_dir is not None:
                self.save_checkpoint()
        elif self.checkpoint_dir is not None and r.episodes % o.checkpoint_frequency == 0:
            if time.perf_counter() - self._last_checkpoint >= o.checkpoint_min_interval_s:
                self._checkpoint_due = True  # written in _on_rollout_end, once the transition is stored
        return not finished

    def _condition_due(self, criterion: str) -> bool:
        """The stop condition is asked once per evaluation for "EvaluationStatistic" (its value
        only changes then), once per episode for the other criteria."""
        if criterion != "EvaluationStatistic":
            return True
        n = len(self.result.evaluation_statistics)
        due, self._condition_asked_at = n != getattr(self, "_condition_asked_at", None), n
        return due

    def _on_rollout_end(self) -> None:
        if self._checkpoint_due:
            self._checkpoint_due = False
            self.save_checkpoint()

    # ------------------------------------------------------------------ checkpoints
    def save_checkpoint(self) -> pathlib.Path:
        """Agent, replay buffer, history and counters, written so that a crash mid-write is harmless."""
        d = self.checkpoint_dir
        d.mkdir(parents=True, exist_ok=True)
        self._last_checkpoint = time.perf_counter()
        self.result.wall_time_s = self._wall0 + time.perf_counter() - self._t0
        tmp = d / "tmp"
        tmp.mkdir(exist_ok=True)
        self.model.save(tmp / CHECKPOINT_FILES["agent"])
        if getattr(self.model, "replay_buffer", None) is not None:
            self.model.save_replay_buffer(tmp / CHECKPOINT_FILES["buffer"])
        self.result.save(tmp / CHECKPOINT_FILES["result"])
        state = {
            "num_timesteps": int(self.model.num_timesteps),
            "episodes": self.result.episodes,
            "options": self.options.as_dict(),
        }
        (tmp / CHECKPOINT_FILES["state"]).write_text(json.dumps(state, indent=1))
        for name in CHECKPOINT_FILES.values():  # move into place: state.json last marks completion
            if (tmp / name).exists() and name != CHECKPOINT_FILES["state"]:
                (tmp / name).replace(d / name)
        (tmp / CHECKPOINT_FILES["state"]).replace(d / CHECKPOINT_FILES["state"])
        tmp.rmdir()
        return d


class CriticWarmup(BaseCallback):
    """Hold the actor still for the agent's first ``steps`` environment steps (counted by
    ``num_timesteps``, so that a resumed run holds it exactly as long) after a warm start, while
    the critic learns the values of the reward it is trained on now.

    An actor taken from an agent trained on another reward follows a critic that does not yet
    know the new reward, and it forgets what it could do before the critic catches up. TD3 and
    DDPG update the actor (and the target networks) only every ``policy_delay``-th critic update;
    this callback sets that to a number no run reaches for the warm-up and puts the agent's own
    value back afterwards. During the warm-up the targets stay where they started.
    """

    NEVER = 10**12

    def __init__(self, steps: int):
        super().__init__()
        if int(steps) < 0:
            raise ValueError(f"CriticWarmup needs a number of steps >= 0, got {steps!r}.")
        self.steps = int(steps)
        self._delay = None

    def _on_training_start(self) -> None:
        if self.model.num_timesteps < self.steps and hasattr(self.model, "policy_delay"):
            self._delay = self.model.policy_delay
            self.model.policy_delay = self.NEVER

    def _on_step(self) -> bool:
        if self._delay is not None and self.model.num_timesteps >= self.steps:
            self.model.policy_delay, self._delay = self._delay, None
        return True

    def _on_training_end(self) -> None:
        if self._delay is not None:
            self.model.policy_delay, self._delay = self._delay, None
