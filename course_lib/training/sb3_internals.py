"""Every use of a private Stable-Baselines3 name in the course's training code, in one place.

The training code drives SB3 through its public interface (``learn``, callbacks, ``train``,
``get_parameters``/``set_parameters``, the replay buffer's ``add``) except where SB3 offers no
public way to do what the course needs; each function here is one such place, and says why
there is none (SB3 2.x). A new SB3 version that renames one of these breaks here, and the
tests that use it (the golden resume tests, ``tests/test_es_rl.py``) say so.

Importing this module imports nothing (not SB3 either): the functions take the objects.
"""

from __future__ import annotations

__all__ = [
    "count_episodes",
    "excluded_save_params",
    "extra_torch_variables",
    "set_update_counters",
    "setup_learn",
    "store_last_transition",
    "update_counters",
    "update_progress_remaining",
]


# ----------------------------------------------------------------------------- callbacks
def store_last_transition(model, rollout_locals: dict) -> None:
    """Store the step whose callback stopped training in ``model``'s replay buffer, as SB3 does
    for every other step (``rollout_locals``: the callback's ``locals`` in ``collect_rollouts``).

    Private because: SB3's ``collect_rollouts`` stores a step's transition only after
    ``callback.on_step()`` returned True, and its storing (the action rescaled, the terminal
    observation of a done step, VecNormalize's original values) is only in its own
    ``_store_transition``; no public method stores one step the way it does.
    """
    loc = rollout_locals
    model._store_transition(
        model.replay_buffer, loc["buffer_actions"], loc["new_obs"], loc["rewards"], loc["dones"], loc["infos"]
    )


# ----------------------------------------------------------------------------- checkpoints and resume
def extra_torch_variables(agent) -> list[str]:
    """The names of the tensors SB3 saves beside the state dicts (SAC's ``log_ent_coef``).

    Private because: ``get_parameters()`` gives the state dicts only; the list of the other
    tensors ``save`` keeps is the second half of ``_get_torch_save_params()``, the method each
    algorithm overrides to say what ``save`` writes, and no public name returns it.
    """
    return list(agent._get_torch_save_params()[1])


def update_counters(agent) -> dict[str, int]:
    """SB3's update and episode counts of ``agent`` (0 where the algorithm keeps none).

    Private because: SB3 keeps them as ``_n_updates`` and ``_episode_num``, with no public
    getter (the logger's ``train/n_updates`` is only written at a dump).
    """
    return {"n_updates": int(getattr(agent, "_n_updates", 0)), "episode_num": int(getattr(agent, "_episode_num", 0))}


def set_update_counters(agent, n_updates: int, episode_num: int) -> None:
    """Put back the counts :func:`update_counters` read, so that a resumed run continues as the
    uninterrupted one would have: the update count decides on which updates TD3 also trains the
    actor (``policy_delay``).

    Private because: SB3 offers no setter; only ``load`` restores them, by building a new agent
    from a zip, and the course restores a checkpoint into the agent as it was built (its
    optimisers and the course's hooks kept).
    """
    agent._n_updates = int(n_updates)
    agent._episode_num = int(episode_num)


# ----------------------------------------------------------------------------- ESTD3: an SB3 algorithm with its own learn()
def setup_learn(algorithm, total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar):
    """SB3's start of ``learn`` (logger, counters, the callbacks, ``_total_timesteps``) for an
    algorithm that runs its own loop; returns ``(total_timesteps, callback)``.

    Private because: SB3's own ``learn`` calls ``_setup_learn`` first; an algorithm that replaces
    ``learn`` (ESTD3, as CEM-RL's ``CEMRL(TD3)``) has only this to start it the same way.
    """
    return algorithm._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)


def update_progress_remaining(algorithm) -> None:
    """Move the learning-rate schedule's progress to ``num_timesteps`` of this ``learn``'s total.

    Private because: SB3 updates ``_current_progress_remaining`` inside ``collect_rollouts``,
    with ``_update_current_progress_remaining`` and the ``_total_timesteps`` that
    ``_setup_learn`` set; there is no public setter of the schedule's progress.
    """
    algorithm._update_current_progress_remaining(algorithm.num_timesteps, algorithm._total_timesteps)


def count_episodes(algorithm, episodes: int) -> None:
    """Add ``episodes`` to SB3's episode count (which the logger and a checkpoint read).

    Private because: SB3 counts episodes in ``collect_rollouts``, in ``_episode_num``, with no
    public counter; ESTD3 collects its episodes itself.
    """
    algorithm._episode_num += int(episodes)


def excluded_save_params(algorithm_class: type, algorithm, extra) -> list[str]:
    """What ``save`` leaves out of an ``algorithm_class`` instance's zip: what its SB3 base class
    leaves out, and ``extra`` (the attributes the subclass adds). For the subclass's override
    ``_excluded_save_params`` (``return excluded_save_params(ESTD3, self, ...)``).

    Private because: ``_excluded_save_params`` is how an SB3 algorithm says which attributes
    ``save`` must not pickle; ``save(exclude=...)`` only works where the caller knows, and
    every caller (SB3's own, the course's) saves an ESTD3 as any agent.
    """
    return [*super(algorithm_class, algorithm)._excluded_save_params(), *extra]
