"""SB3 callbacks that carry the original's training options: episodes, evaluation, stopping,
saving, checkpoints, the data logger and the progress bar.

:class:`RunMonitor` is what both training loops share: after each *unit* of training (an
episode of one SB3 agent, a generation of the evolution strategy) it checks the save and the
stop criterion (and the stop condition), records how training stopped, updates the progress
bar and writes checkpoints when due. :class:`TrainingMonitor` counts episodes of an SB3
off-policy agent; :class:`~course_lib.training.es_rl.GenerationMonitor` counts generations.
"""

from __future__ import annotations

import math
import pathlib
import sys
import time
import warnings

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from ..episodes import greedy, run_episode
from .checkpoints import (
    CHECKPOINT_FILES,
    CheckpointWarning,
    is_disk_full,
    rng_state,
    save_agent_state,
    save_replay_buffer,
    save_tree,
    write_checkpoint,
)
from .options import CommonOptions, Evaluator, TrainingOptions
from .results import CONDITION_HOLDS, RunResult, TrainingResult
from .sb3_internals import store_last_transition

__all__ = ["RunMonitor", "TrainingMonitor", "evaluate_policy_returns", "CHECKPOINT_FILES"]

#: The losses SB3's TD3 / DDPG / SAC log after each update, which the monitor averages per episode.
LOSS_KEYS = ("train/actor_loss", "train/critic_loss")


def evaluate_policy_returns(agent, env, num_episodes: int, max_steps: int, seeds=None) -> list[float]:
    """Greedy (deterministic) returns of ``agent`` on ``env``, one per episode."""
    act = greedy(agent)
    returns = []
    for i in range(num_episodes):
        seed = None if seeds is None else int(seeds[i])
        returns.append(run_episode(act, env, seed=seed, max_steps=max_steps).total_reward)
    return returns


class RunMonitor(BaseCallback):
    """The part of the training-options vocabulary that both loops share (see the module docstring).

    A subclass records its unit in ``result`` and then calls :meth:`end_of_unit`; it says what
    a unit is (:attr:`unit`, :meth:`units_done`), what a checkpoint holds
    (:meth:`checkpoint_files`) and, where it differs, how the stop condition is asked and the
    agent saved. Checkpoints fall due at the end of a unit and are written when the loop next
    starts a rollout (after the agent's updates for that unit), or at the end of training.
    """

    unit = "episode"
    progress_desc = "training"  # the progress bar's label
    #: The checkpoint file written last, which marks a complete checkpoint.
    marker = CHECKPOINT_FILES["state"]

    def __init__(
        self,
        options: CommonOptions,
        result: RunResult,
        checkpoint_dir=None,
        progress_bar: bool = True,
        max_units: int | None = None,
        stop_condition=None,
        verbose: int = 0,
    ):
        super().__init__(verbose)
        self.options, self.result = options, result
        self.checkpoint_dir = pathlib.Path(checkpoint_dir) if checkpoint_dir else None
        self.max_units = max_units
        self.stop_condition = stop_condition  # asked once the stop criterion is met
        self.show_progress = progress_bar
        self._bar = None
        self._checkpoint_due = False
        self._last_checkpoint = -math.inf  # perf_counter() of the last checkpoint written
        self._write_failed = False  # a checkpoint could not be written (said once)
        self._t0 = time.perf_counter()
        self._wall0 = result.wall_time_s

    # ------------------------------------------------------------------ what a subclass says
    def units_done(self) -> int:
        raise NotImplementedError

    def at_unit_boundary(self) -> bool:
        """Between two units (where a checkpoint can be resumed from exactly)."""
        return True

    def checkpoint_files(self) -> dict:
        """File name -> function that writes that file of a checkpoint (the marker aside)."""
        raise NotImplementedError

    def checkpoint_state(self) -> dict:
        """What the checkpoint's marker records of the loop (counters, seed, options)."""
        raise NotImplementedError

    def ask_stop_condition(self) -> bool:
        """Ask the stop condition about the agent; record the answer in ``info["stop_checks"]``."""
        passed, report = self.stop_condition(self.model)
        self._record_check(bool(passed), report)
        return bool(passed)

    def save_agent(self, path: pathlib.Path) -> None:
        self.model.save(path)

    def progress_postfix(self) -> dict:
        return {}

    def report_unit(self) -> None:
        """A line per unit for ``verbose >= 1`` (none by default)."""

    # ------------------------------------------------------------------ shared
    def wall_time(self) -> float:
        return self._wall0 + time.perf_counter() - self._t0

    def _record_check(self, passed: bool, report) -> None:
        entry = {self.unit: self.units_done(), "passed": passed, "report": report}
        self.result.info.setdefault("stop_checks", []).append(entry)

    def _on_training_start(self) -> None:
        self._t0 = time.perf_counter()
        self._wall0 = self.result.wall_time_s
        if self.show_progress:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=self.max_units, initial=self.units_done(), unit=self.unit, desc=self.progress_desc)

    def _on_rollout_start(self) -> None:
        if self._checkpoint_due and self.at_unit_boundary():
            self._checkpoint_due = False
            self.save_checkpoint()

    def _on_training_end(self) -> None:
        self.result.wall_time_s = self.wall_time()
        if self.checkpoint_dir is not None and (self.result.stopped_by or self.at_unit_boundary()):
            self.save_checkpoint()  # the end of training: always written
        if self._bar is not None:
            self._bar.close()

    def end_of_unit(self, budget_used: str | None = None) -> bool:
        """After a unit was recorded: save, stop, progress and checkpoint; False stops training.

        ``budget_used`` is the stop reason when the unit used up the loop's step budget.
        """
        o, r = self.options, self.result
        save_value = r.criterion_value(o.save_agent_criteria)
        if save_value is not None and save_value >= o.save_agent_value:
            folder = pathlib.Path(o.save_agent_directory)
            folder.mkdir(parents=True, exist_ok=True)
            self.save_agent(folder / f"Agent{self.units_done()}.zip")
        value = r.criterion_value(o.stop_training_criteria)
        met = value is not None and value >= o.stop_training_value
        if met and self.stop_condition is not None:
            met = self.ask_stop_condition()
        if met:
            reason = f"{o.stop_training_criteria} {value:.4g} >= {o.stop_training_value:.4g}"
            if self.stop_condition is not None:
                r.record_stop("condition", reason + CONDITION_HOLDS, o.stop_training_criteria)
            else:
                r.record_stop("criterion", reason, o.stop_training_criteria)
        elif self.max_units is not None and self.units_done() >= self.max_units:
            r.record_stop("limit", f"reached {self.units_done()} {self.unit}s")
        elif budget_used:
            r.record_stop("budget", budget_used)
        self.report_unit()
        if self._bar is not None:
            self._bar.set_postfix(self.progress_postfix(), refresh=False)
            self._bar.update(1)
        finished = bool(r.stopped_by)
        if not finished and self.checkpoint_dir is not None and self.units_done() % o.checkpoint_frequency == 0:
            if time.perf_counter() - self._last_checkpoint >= o.checkpoint_min_interval_s:
                self._checkpoint_due = True
        return not finished

    def save_checkpoint(self) -> pathlib.Path | None:
        """Write a checkpoint now (see :func:`~course_lib.training.checkpoints.write_checkpoint`).

        Where it cannot be written (a full disk, say), training goes on with a
        :class:`~course_lib.training.checkpoints.CheckpointWarning` (once a run), the previous
        checkpoint is kept and nothing half-written is left; returns ``None`` then.
        """
        if self.checkpoint_dir is None:
            raise ValueError("No checkpoint_dir was given.")
        self._last_checkpoint = time.perf_counter()
        self.result.wall_time_s = self.wall_time()
        try:
            return write_checkpoint(self.checkpoint_dir, self.checkpoint_files(), self.marker, self.checkpoint_state())
        except OSError as exc:
            if not self._write_failed:
                self._write_failed = True
                why = "the disk is full" if is_disk_full(exc) else (exc.strerror or str(exc))
                message = (
                    f"Could not write a checkpoint to {self.checkpoint_dir} ({why}); training goes on, and the "
                    f"last checkpoint there is kept."
                )
                warnings.warn(message, CheckpointWarning, stacklevel=2)
                if self._bar is not None:
                    print(message, file=sys.stderr)
            return None


class TrainingMonitor(RunMonitor):
    """The training-options vocabulary for one SB3 off-policy agent, episode by episode.

    After each finished episode it records the episode in a :class:`TrainingResult` (the data
    logger), logs ``charts/*`` and ``losses/*`` scalars to SB3's logger, runs the
    :class:`Evaluator` when due, saves the agent when the save criterion is met, writes a
    checkpoint when due, updates the progress bar and stops training when the stop criterion
    is met, ``max_episodes`` is reached or ``max_total_steps`` are used.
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
        logged_losses: dict | None = None,
    ):
        super().__init__(
            options,
            result,
            checkpoint_dir=checkpoint_dir,
            progress_bar=progress_bar,
            max_units=max_episodes or options.max_episodes,
            stop_condition=stop_condition,
            verbose=verbose,
        )
        self.evaluator, self.eval_env = evaluator, eval_env
        self.max_episodes = self.max_units
        self.max_total_steps = max_total_steps  # steps in this run; stop at the first episode end past it
        self._condition_asked_at = None
        # the losses of the update made just before a checkpoint, which the next step reads
        # from the logger: a resumed run is given them (see checkpoint_files)
        self._logged_losses = dict(logged_losses or {})
        self._reset_episode()

    # ------------------------------------------------------------------ episode bookkeeping
    def _reset_episode(self):
        self._ep_reward, self._ep_steps = 0.0, 0
        self._actor_losses, self._critic_losses = [], []

    def units_done(self) -> int:
        return self.result.episodes

    def at_unit_boundary(self) -> bool:
        return self._ep_steps == 0

    def _on_training_start(self) -> None:
        super()._on_training_start()
        self._steps_at_start = self.num_timesteps
        for key, value in self._logged_losses.items():
            self.model.logger.record(key, value)

    def _on_step(self) -> bool:
        if len(self.locals["dones"]) != 1:
            raise ValueError("TrainingMonitor counts episodes of a single environment; use n_envs=1.")
        self._ep_reward += float(self.locals["rewards"][0])
        self._ep_steps += 1
        values = self.model.logger.name_to_value
        if LOSS_KEYS[0] in values:
            self._actor_losses.append(float(values[LOSS_KEYS[0]]))
        if LOSS_KEYS[1] in values:
            self._critic_losses.append(float(values[LOSS_KEYS[1]]))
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
        budget = f"used the step budget of {self.max_total_steps} steps ({steps_done} steps)" if budget_used else None
        go_on = self.end_of_unit(budget)
        log.dump(self.num_timesteps)
        if not go_on and getattr(self.model, "replay_buffer", None) is not None:
            # SB3 stores a step's transition only after on_step returns True; store this last one
            # as SB3 does, so that neither the buffer nor the final checkpoint loses it.
            store_last_transition(self.model, self.locals)
        return go_on

    def ask_stop_condition(self) -> bool:
        """Asked once per evaluation for "EvaluationStatistic" (its value only changes then),
        once per episode for the other criteria."""
        if self.options.stop_training_criteria == "EvaluationStatistic":
            n = len(self.result.evaluation_statistics)
            due, self._condition_asked_at = n != self._condition_asked_at, n
            if not due:
                return False
        passed = super().ask_stop_condition()
        self.model.logger.record("charts/stop_check_passed", float(passed))
        return passed

    def progress_postfix(self) -> dict:
        r = self.result
        post = {"reward": f"{r.episode_rewards[-1]:.3g}", "avg": f"{r.average_rewards[-1]:.3g}"}
        if r.evaluation_statistics:
            post["eval"] = f"{r.evaluation_statistics[-1]:.3g}"
        return post

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_files(self) -> dict:
        """Agent, replay buffer, history, and what a resumed run needs to go on as this one
        would: the random generators, how the next episode begins, and the losses of the last
        update (in the logger until the next step reads them)."""
        model, result = self.model, self.result
        env = model.get_env()
        start = env.env_method("episode_start")[0] if env is not None and env.has_attr("episode_start") else None

        def buffer(path):
            if getattr(model, "replay_buffer", None) is not None:
                save_replay_buffer(model.replay_buffer, path)

        values = model.logger.name_to_value
        extra = {"episode_start": start, "logged_losses": {k: float(values[k]) for k in LOSS_KEYS if k in values}}
        names = CHECKPOINT_FILES
        return {
            names["agent"]: lambda path: save_agent_state(model, path),
            names["buffer"]: buffer,
            names["result"]: result.save,
            names["rng"]: lambda path: save_tree(path, {"rng": rng_state(model), **extra}),
        }

    def checkpoint_state(self) -> dict:
        model = self.model
        return {
            "num_timesteps": int(model.num_timesteps),
            "episodes": self.result.episodes,
            "seed": model.seed,
            "options": self.options.as_dict(),
        }
