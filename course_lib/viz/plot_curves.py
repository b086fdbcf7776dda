"""Training curves: a gradient run's rewards and losses per episode, an evolution strategy's
fitness and search distribution per generation, and several runs against environment steps."""

from __future__ import annotations

import numpy as np

from .plot_axes import _axes, _finish_rows, _long_title, _two_rows


def plot_training(result, ax=None, title: str | None = None):
    """Episode reward, its moving average and the evaluation statistic against episodes."""
    fig, ax = _axes(ax)
    episodes = np.arange(1, result.episodes + 1)
    ax.plot(episodes, result.episode_rewards, color="tab:blue", alpha=0.45, lw=1, label="episode reward")
    ax.plot(episodes, result.average_rewards, color="tab:blue", lw=2, label=f"average reward ({result.window} episodes)")
    if result.evaluation_statistics:
        ax.plot(
            result.evaluation_episodes, result.evaluation_statistics, "o-", color="tab:orange", ms=5, label="evaluation statistic"
        )
    ax.set_xlabel("episode")
    ax.set_ylabel("reward")
    rewards = np.asarray(result.episode_rewards + result.evaluation_statistics, dtype=float)
    if rewards.size and np.nanmin(rewards) < 0 and np.nanmax(rewards) <= 0 and np.nanmin(rewards) < -100:
        ax.set_yscale("symlog", linthresh=1.0)  # penalty-only rewards span decades
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right")
    _long_title(ax, title or f"Training progress: {result.summary().split(';')[0]}")
    return fig


def plot_losses(result, title: str | None = None):
    """Mean actor and critic losses per training episode (NaN, not drawn, before learning starts).

    ``result`` is a :class:`~course_lib.training.TrainingResult`. The two losses have different
    scales, so each gets its own axes.
    """
    fig, (top, bottom) = _two_rows()
    episodes = np.arange(1, result.episodes + 1)
    top.plot(episodes, result.actor_losses, color="tab:blue", lw=1.2, label="actor loss")
    bottom.plot(episodes, result.critic_losses, color="tab:red", lw=1.2, label="critic loss")
    critic = np.asarray(result.critic_losses, dtype=float)
    if np.any(critic > 0) and np.nanmax(critic) > 100 * np.nanmin(critic[critic > 0]):
        bottom.set_yscale("log")  # critic losses shrink by decades once the values are learnt
    top.set(ylabel="actor loss")
    bottom.set(xlabel="episode", ylabel="critic loss")
    _finish_rows((top, bottom), title or "Losses logged during training (mean over each episode's updates)")
    return fig


def plot_es_fitness(result, ax=None, title: str | None = None):
    """An evolution-strategy run's fitness, generation by generation (what :meth:`ESResult.plot`
    draws): best, mean and elite-mean fitness, the moving average of the generation reward, and
    the fitness of the gradient-trained actor (lesson 3's TD3 actor, lesson 2's DDPG actor).

    ``result`` is a :class:`~course_lib.training.ESResult`.
    """
    from matplotlib.ticker import MaxNLocator

    own = ax is None
    fig, ax = _axes(ax)
    x = np.arange(1, result.num_generations + 1)
    if result.generations:
        ax.plot(x, result.mean_fitnesses, color="tab:blue", alpha=0.5, lw=1, label="population mean")
        ax.plot(x, result.elite_mean_fitnesses, color="tab:green", lw=1.2, label="elite mean")
        ax.plot(x, result.best_fitnesses, "o-", color="tab:blue", ms=3, lw=1, label="generation reward (best)")
        ax.plot(x, result.average_rewards, color="tab:orange", lw=2, label=f"average reward ({result.window} generations)")
        ax.plot(x, result.column("rl_actor_fitness"), "x", color="tab:red", ms=4, label="gradient-trained actor")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness (episode reward)")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # generations are whole numbers
    ax.grid(True, alpha=0.3)
    if own:  # beside the axes, where it hides no generation
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small", borderaxespad=0.0)
        fig.set_size_inches(10, 4)
        fig.set_layout_engine("constrained")
    else:
        ax.legend(loc="best", fontsize="small")
    _long_title(ax, title or f"Evolution strategy: {result.summary().split(';')[0]}")
    return fig


def plot_es_progress(result, title: str | None = None):
    """An evolution-strategy run, generation by generation: what :meth:`ESResult.plot` draws
    (top: best, mean and elite-mean fitness, their moving average, the TD3 actor's fitness) and
    how the search distribution narrows (bottom: the mean standard deviation of the actor
    parameters on a log scale, with the damping added to the variance, and a mark at each
    generation whose elite took in the gradient-trained TD3 actor).

    ``result`` is a :class:`~course_lib.training.ESResult`.
    """
    from matplotlib.ticker import MaxNLocator

    fig, (top, bottom) = _two_rows()
    result.plot(ax=top, title=title)
    top.set_xlabel("")
    x = np.arange(1, result.num_generations + 1)
    if result.generations:
        std = np.asarray(result.column("mean_std"), dtype=float)
        bottom.plot(x, std, "o-", color="tab:blue", ms=3, lw=1.4, label="mean standard deviation", gid="mean_std")
        damping = np.sqrt(np.asarray(result.column("damping"), dtype=float))
        bottom.plot(x, damping, color="0.5", ls="--", lw=1, label="sqrt(damping): the noise floor", gid="damping")
        chosen = np.asarray(result.column("rl_actor_in_elite"), dtype=bool)
        if chosen.any():
            bottom.plot(x[chosen], std[chosen], "*", color="tab:red", ms=9, label="TD3 actor in the elite", gid="rl_in_elite")
        if np.all(std > 0) and np.all(damping > 0):
            bottom.set_yscale("log")
    bottom.set(xlabel="generation", ylabel="std of the actor\nparameters")
    bottom.xaxis.set_major_locator(MaxNLocator(integer=True))  # generations are whole numbers
    _finish_rows((bottom,))
    return fig


def plot_learning_curves(results, ax=None, title: str | None = None):
    """Several training runs on the same axes, against environment steps.

    ``results`` maps a label to an :class:`~course_lib.training.ESResult` or a
    :class:`~course_lib.training.TrainingResult`. An evolution-strategy run is drawn as its
    generation reward (the best fitness of each generation, markers) and its moving average,
    at the env steps used by the end of that generation (``total_steps``); a gradient run
    as its episode rewards (faint), their moving average and, if any, its evaluation
    statistic, at the env steps by the end of each episode (``total_steps_at_episode``).
    Both count every step taken in the environment, so the x-axis compares the same budget.
    """
    own = ax is None
    fig, ax = _axes(ax)
    for i, (label, result) in enumerate(dict(results).items()):
        colour = f"C{i}"
        if hasattr(result, "generations"):  # ESResult
            x = np.asarray(result.column("total_steps"), dtype=float)
            ax.plot(x, result.best_fitnesses, "o", color=colour, ms=3.5, alpha=0.6, label=f"{label}: generation reward (best)")
            ax.plot(x, result.average_rewards, color=colour, lw=2, label=f"{label}: average ({result.window} generations)")
        elif hasattr(result, "total_steps_at_episode"):  # TrainingResult
            x = np.asarray(result.total_steps_at_episode, dtype=float)
            ax.plot(x, result.episode_rewards, color=colour, lw=0.8, alpha=0.35, label=f"{label}: episode reward")
            ax.plot(x, result.average_rewards, color=colour, lw=2, label=f"{label}: average ({result.window} episodes)")
            if result.evaluation_statistics:
                steps = [result.total_steps_at_episode[e - 1] for e in result.evaluation_episodes]
                ax.plot(steps, result.evaluation_statistics, "s--", color=colour, ms=5, label=f"{label}: evaluation statistic")
        else:
            raise TypeError(f"{label!r}: expected an ESResult or a TrainingResult, got {type(result).__name__}.")
    ax.set(xlabel="environment steps", ylabel="episode reward")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    ax.set_title(title or "Learning curves against environment steps", fontsize=10)
    if own:
        fig.set_layout_engine("constrained")  # room for the legend outside the axes
    return fig
