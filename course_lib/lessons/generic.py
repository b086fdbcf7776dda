"""The course's one episode recorder and the 3-D viewers' trajectory of a recorded episode: the
work of :meth:`Lesson.simulate <course_lib.lessons.Lesson.simulate>` and
:meth:`Lesson.trajectory_of <course_lib.lessons.Lesson.trajectory_of>`, which a lesson's subclass
calls with its own options.

Every lesson's greedy episodes are recorded by :func:`record_episode`: a plain
:class:`~course_lib.lessons.Lesson` record uses it as it is; the walking and ball lessons call it
with their options (``record_qpos``, ``action_noise``, a per-state hook, reset options, more
entries of ``info``) and add their own derived series. A record's viewer trajectory (the states'
``qpos``: any MuJoCo lesson) is built by :func:`trajectory_of`, which the walking and ball lessons
call with their own series and paths.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..episodes import RECORDABLE, greedy, run_episode

__all__ = ["after_step", "episode_series", "record_episode", "trajectory_of"]


def _greedy(agent, action_space, seed: int | None, action_noise: float) -> Callable[[Any], Any]:
    """``act(obs)``: the agent's greedy action, times ``1 + action_noise * n`` (``n`` standard
    normal from a generator seeded by ``[seed, 7]``) and clipped to the bounds where
    ``action_noise`` is not 0."""
    if not action_noise:
        return greedy(agent)
    rng = np.random.default_rng(None if seed is None else [int(seed), 7])
    low, high = action_space.low, action_space.high

    def act(obs):
        action = agent.predict(obs, deterministic=True)[0]
        return np.clip(action * (1.0 + action_noise * rng.standard_normal(action.shape)), low, high).astype(action.dtype)

    return act


def record_episode(
    lesson,
    agent,
    env=None,
    seed: int | None = 0,
    *,
    record_qpos: bool = False,
    action_noise: float = 0.0,
    on_state: Callable[[int, Any, dict], None] | None = None,
    options: dict | None = None,
    state_info: Mapping[str, str] | None = None,
    step_info: Mapping[str, str] | None = None,
    time_info: str = "time",
) -> dict:
    """One greedy episode of ``lesson``'s env (``lesson.make_env()``, closed after, unless ``env``
    is given), reset by ``env.reset(seed=seed)`` (with ``options`` where given).

    Returns float arrays over states (one row per state, the reset's first) or steps (one row per
    step), and four scalars:

    * ``t`` (s, states): ``info[time_info]`` (``info["time"]`` unless ``time_info`` names another
      key) where the env's info reports it, else ``dt`` times the step number;
    * ``obs`` (states x observations) and ``action`` (steps x actions, as passed to the env), and
      each of their columns under the record's ``observation_names`` and ``action_names``;
    * ``reward`` (steps) and each of the record's ``reward_terms`` (steps, from ``info``, signed:
      they sum to the reward);
    * ``return`` (the sum of ``reward``), ``steps``, ``fell`` (the env ended the episode) and
      ``termination_reason`` (``info["termination_reason"]`` of the last step where the env ended
      the episode, else ``None``).

    Options:

    * ``record_qpos``: also ``qpos`` (states x nq), MuJoCo's ``data.qpos`` in each state, for the
      3-D views (:func:`trajectory_of`); a ``ValueError`` for an env without MuJoCo data;
    * ``action_noise``: each action perturbed to ``a (1 + action_noise n)``, ``n`` standard normal
      from a generator seeded by ``[seed, 7]`` (unseeded where ``seed`` is ``None``), kept within
      the action bounds. It stands in for another CPU's float rounding, so that a behaviour that
      holds only by one machine's arithmetic shows up;
    * ``on_state(step, obs, info)``: called in each state once it is recorded (``step`` 0 after
      the reset), before the next action: where work goes that acts on the simulation (a push);
    * ``state_info`` and ``step_info``: ``{key: info key}``, more entries of ``info`` recorded
      under ``key``, once per state (the reset's info first) or once per step.

    Two recorded series under one name (an observation named as a reward term, say) are a
    ``ValueError``.
    """
    own = env is None
    env = lesson.make_env() if own else env
    try:
        u = env.unwrapped
        if record_qpos and getattr(u, "data", None) is None:
            raise ValueError(f"record_qpos needs a MuJoCo env; {type(u).__name__} has no MuJoCo data.")
        qpos = []

        def each_state(step, obs, info):
            if record_qpos:
                qpos.append(u.data.qpos.copy())
            if on_state is not None:
                on_state(step, obs, info)

        act = _greedy(agent, env.action_space, seed, action_noise)
        hook = each_state if record_qpos or on_state is not None else None
        episode = run_episode(act, env, seed=seed, options=options, on_step=hook, record=RECORDABLE)
        dt = float(getattr(u, "dt", 1.0))
    finally:
        if own:
            env.close()
    infos, steps = episode.infos, episode.steps

    def per_state(key):
        return np.asarray([info[key] for info in infos], dtype=float)

    def per_step(key):
        return np.asarray([info[key] for info in infos[1:]], dtype=float)

    obs = np.asarray(episode.observations, dtype=float).reshape(steps + 1, -1)
    action = np.asarray(episode.actions, dtype=float).reshape(-1, len(lesson.action_names))
    t = per_state(time_info) if all(time_info in info for info in infos) else dt * np.arange(steps + 1)
    names = ["t", "obs", "action", *lesson.observation_names, *lesson.action_names, "reward", *lesson.reward_terms]
    names += [*(step_info or {}), *(state_info or {}), *(["qpos"] if record_qpos else []), "return", "steps", "fell"]
    names.append("termination_reason")
    shared = sorted(name for name, count in Counter(names).items() if count > 1)
    if shared:
        raise ValueError(f"lesson {lesson.name!r}: two recorded series would be called {', '.join(map(repr, shared))}.")
    run = {"t": t, "obs": obs, "action": action}
    run.update({name: obs[:, i] for i, name in enumerate(lesson.observation_names)})
    run.update({name: action[:, i] for i, name in enumerate(lesson.action_names)})
    run["reward"] = np.asarray(episode.rewards, dtype=float)
    run.update({term: per_step(term) for term in lesson.reward_terms})
    run.update({key: per_step(info_key) for key, info_key in (step_info or {}).items()})
    run.update({key: per_state(info_key) for key, info_key in (state_info or {}).items()})
    if record_qpos:
        run["qpos"] = np.asarray(qpos, dtype=float)
    run.update(
        {
            "return": float(np.sum(run["reward"])),
            "steps": int(steps),
            "fell": bool(episode.terminated),
            "termination_reason": episode.info.get("termination_reason") if episode.terminated else None,
        }
    )
    return run


def after_step(values) -> np.ndarray:
    """Per-step values (one row per step) as per-state rows: NaN first, step ``k`` on row ``k + 1``."""
    values = np.asarray(values, dtype=float)
    return np.concatenate([np.full((1, *values.shape[1:]), np.nan), values])


def episode_series(run: dict, observation_names, action_names, reward_terms) -> dict[str, np.ndarray]:
    """``obs/<name>``, ``action/<name>``, ``reward/<term>`` and ``reward/total`` series of a run,
    one row per state (what step ``k`` did sits on row ``k + 1``; row 0 holds NaN there)."""
    if "qpos" not in run:
        raise ValueError("the run has no qpos: record it with simulate(..., record_qpos=True) or lesson.recording().")
    obs = np.asarray(run["obs"], dtype=float)
    if obs.ndim != 2 or obs.shape[1] != len(observation_names):
        raise ValueError(f"expected {len(observation_names)} observations per step, got shape {obs.shape}.")
    series = {f"obs/{name}": obs[:, i] for i, name in enumerate(observation_names)}
    actions = after_step(np.asarray(run["action"], dtype=float).reshape(-1, len(action_names)))
    series.update({f"action/{name}": actions[:, i] for i, name in enumerate(action_names)})
    series.update({f"reward/{term}": after_step(run[term]) for term in reward_terms})
    series["reward/total"] = after_step(run["reward"])
    return series


def trajectory_of(lesson, run: dict, model, series: Mapping | None = None, paths=()):
    """The 3-D viewers' :class:`~course_lib.viz.recording.Trajectory` of a run of ``lesson``
    recorded with ``record_qpos=True``, for the MuJoCo ``model`` it ran on.

    One row per state (row 0 the reset's): ``run["t"]`` and ``run["qpos"]``; the series of
    :func:`episode_series` under the record's names (``obs/<name>``, ``action/<name>``,
    ``reward/<term>``, ``reward/total``; what step ``k`` did sits on row ``k + 1``, row 0 holds
    NaN there), then ``series`` (one row per state each); and for each body named in ``paths``
    its world path (one point per state), named after the body. A run without ``qpos`` is a
    ``ValueError``.
    """
    from ..viz.recording import Trajectory

    shared = episode_series(run, lesson.observation_names, lesson.action_names, lesson.reward_terms)
    trajectory = Trajectory(times=run["t"], qpos=run["qpos"], series={**shared, **(series or {})})
    for body in paths:
        trajectory.add_body_path(model, body)
    return trajectory
