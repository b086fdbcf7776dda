"""1. Environment steps per second (:func:`environment_rates`, an :class:`EnvResult`): a lesson's
env made by ``gym.make`` and unwrapped, under seeded random actions, beside the raw simulation of
its model (:func:`raw_reference`) replaying what the env did from the env's episode starts.

Import it through :mod:`measure`, which first removes short mode (``COURSE_SHORT``) from the environment.
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
from measure_budgets import SEED, Budget, timed

from course_lib.envs.water_tank import WaterTankEnv, integrate_tank
from course_lib.lessons import Lesson


# ----------------------------------------------------------------------- raw simulations
@dataclass
class Recording:
    """What an env did under a list of actions, to replay on the bare model.

    ``controls[i]`` is what step ``i`` gave the simulation (``data.ctrl`` after the step for a
    MuJoCo env, the pump voltage for the water tank), ``resets[i]`` whether the episode ended
    there (and the env was reset), and ``states[i]`` the state step ``i`` started from (MuJoCo:
    ``qpos``, ``qvel`` and the solver's warm start; the tank: its level): after a reset, the
    state the env's reset produced. ``episodes[i]`` is the episode step ``i`` belongs to and
    ``models[e]`` what the env's reset of episode ``e`` left in the model's fields that an env
    may change per episode (:data:`EPISODE_MODEL_FIELDS`: the ball of the randomised ball balance).
    """

    controls: list
    resets: list[bool]
    states: list
    episodes: list[int] = field(default_factory=list)
    models: list[dict] = field(default_factory=list)


#: Model fields an env may set at its reset (KinovaBallBalanceEnv's ball: size, mass, inertia and
#: contact weights); the raw replay gives its own model each episode's values.
EPISODE_MODEL_FIELDS = ("geom_size", "geom_rbound", "geom_aabb", "body_mass", "body_inertia", "body_invweight0", "dof_invweight0")


@dataclass(frozen=True)
class RawReference:
    """The bare simulation under an environment: what stepping its model alone costs.

    ``record(env, actions)`` runs the unwrapped env once (untimed) and returns a
    :class:`Recording`; ``run(recording, start, stop)`` replays its steps ``start`` to ``stop``:
    the state of step ``start``, then the same controls for the same simulated time per step,
    each new episode from the state the env's reset produced (a copy, not the env's reset). Both
    sides simulate the same states, with the same contacts.
    """

    description: str
    record: Callable[[gym.Env, Sequence[np.ndarray]], Recording]
    run: Callable[[Recording, int, int], None]


def _record(env: gym.Env, actions: Sequence[np.ndarray], limit: int | None, state, control, model=None) -> Recording:
    """Run the unwrapped ``env`` through ``actions`` with episodes of at most ``limit`` steps (the
    registered time limit, which the unwrapped env does not apply); ``state()``,
    ``control(info)`` and ``model()`` (per episode, optional) read what the recording keeps."""
    rec = Recording([], [], [])
    env.reset(seed=SEED)
    if model is not None:
        rec.models.append(model())
    steps = 0
    for action in actions:
        rec.states.append(state())
        rec.episodes.append(len(rec.models) - 1)
        _, _, terminated, truncated, info = env.step(action)
        rec.controls.append(control(info))
        steps += 1
        done = terminated or truncated or steps == limit
        if done:
            env.reset()
            if model is not None:
                rec.models.append(model())
            steps = 0
        rec.resets.append(done)
    return rec


def water_tank_reference(env: WaterTankEnv, limit: int | None) -> RawReference:
    """``integrate_tank(h, v, dt, frame_skip)`` from each step's level."""
    dt, substeps = env.dt, env.frame_skip

    def record(env: WaterTankEnv, actions: Sequence[np.ndarray]) -> Recording:
        return _record(env, actions, limit, lambda: env.level, lambda info: info["voltage"])

    def run(rec: Recording, start: int, stop: int) -> None:
        h, states = rec.states[start], rec.states
        for i in range(start, stop):
            h = integrate_tank(h, rec.controls[i], dt, substeps)
            if rec.resets[i] and i + 1 < len(states):
                h = states[i + 1]

    return RawReference(f"`integrate_tank(h, v, {dt}, {substeps})`", record, run)


def mujoco_reference(env: gym.Env, model, limit: int | None) -> RawReference:
    """``mujoco.mj_step(model, data, nstep=frame_skip)`` on a copy of the env's model (each
    episode with the env's values of :data:`EPISODE_MODEL_FIELDS`) and its own ``MjData``."""
    import mujoco

    model = copy.copy(model)
    data = mujoco.MjData(model)
    substeps = int(env.frame_skip)

    def record(env: gym.Env, actions: Sequence[np.ndarray]) -> Recording:
        d, m = env.data, env.model
        return _record(
            env,
            actions,
            limit,
            lambda: (d.qpos.copy(), d.qvel.copy(), d.qacc_warmstart.copy()),
            lambda info: d.ctrl.copy(),
            lambda: {name: getattr(m, name).copy() for name in EPISODE_MODEL_FIELDS},
        )

    def start_episode(rec: Recording, i: int) -> None:
        for name, value in rec.models[rec.episodes[i]].items():
            getattr(model, name)[:] = value
        data.qpos[:], data.qvel[:], data.qacc_warmstart[:] = rec.states[i]

    def run(rec: Recording, start: int, stop: int) -> None:
        controls, resets = rec.controls, rec.resets
        start_episode(rec, start)
        for i in range(start, stop):
            data.ctrl[:] = controls[i]
            mujoco.mj_step(model, data, nstep=substeps)
            if resets[i] and i + 1 < len(resets):
                mujoco.mj_resetData(model, data)
                start_episode(rec, i + 1)

    return RawReference(f"`mujoco.mj_step(model, data, nstep={substeps})`", record, run)


def _mujoco_model(env: gym.Env):
    """The env's ``mujoco.MjModel``, or ``None`` (also when MuJoCo is not installed)."""
    try:
        import mujoco
    except ImportError:
        return None
    model = getattr(env, "model", None)
    return model if isinstance(model, mujoco.MjModel) else None


def raw_reference(env: gym.Env) -> RawReference | None:
    """The raw simulation of ``env``'s model (``env`` made by ``gym.make``), or ``None`` where none is known."""
    unwrapped = env.unwrapped
    limit = env.spec.max_episode_steps if env.spec is not None else None
    if isinstance(unwrapped, WaterTankEnv):
        return water_tank_reference(unwrapped, limit)
    model = _mujoco_model(unwrapped)
    if model is not None:
        return mujoco_reference(unwrapped, model, limit)
    return None


# ------------------------------------------------------------------ 1. environment steps
@dataclass
class EnvResult:
    lesson: str
    env_id: str
    steps: int
    episodes: int
    env_rate: float  # gym.make(env_id): what learners get
    unwrapped_rate: float  # env.unwrapped: the env class alone
    raw_rate: float | None
    raw_description: str

    @property
    def ratio(self) -> float | None:
        return self.env_rate / self.raw_rate if self.raw_rate else None

    @property
    def unwrapped_ratio(self) -> float | None:
        return self.unwrapped_rate / self.raw_rate if self.raw_rate else None

    def split_us(self) -> tuple[float | None, float | None, float]:
        """Microseconds per step: the raw simulation, the env's own Python work beside it
        (unwrapped less raw) and Gymnasium's wrappers (``gym.make`` less unwrapped)."""
        raw = 1e6 / self.raw_rate if self.raw_rate else None
        own = 1e6 / self.unwrapped_rate - raw if raw is not None else None
        return raw, own, 1e6 / self.env_rate - 1e6 / self.unwrapped_rate


def random_actions(env: gym.Env, n: int) -> list[np.ndarray]:
    """``n`` valid actions drawn from the action space (seeded)."""
    env.action_space.seed(SEED)
    return [env.action_space.sample() for _ in range(n)]


def run_env(env: gym.Env, actions: Sequence[np.ndarray], resets: Sequence[bool] | None = None, start: int = 0) -> list[bool]:
    """Step ``env`` through ``actions`` (the first one being step ``start``; at 0 the env is
    reset first), resetting at episode end; ``True`` where it reset. With ``resets`` (a
    recording's) the env is reset where they say instead: the unwrapped env, which has no time
    limit of its own, then ends its episodes where the registered one does."""
    if start == 0:
        env.reset(seed=SEED)
    done_at = []
    for i, action in enumerate(actions, start):
        _, _, terminated, truncated, _ = env.step(action)
        done = (terminated or truncated) if resets is None else resets[i]
        if done:
            env.reset()
        done_at.append(done)
    return done_at


ENV_CHUNK = 250  # steps per timed piece


def environment_rates(lesson: Lesson, budget: Budget) -> EnvResult:
    """Steps per second of the lesson's env (``gym.make``, and unwrapped) and of its raw
    simulation replaying the env's controls from the env's states.

    The steps are timed in pieces of ``ENV_CHUNK``: each piece first through the made env, then
    through the unwrapped one (a second instance, on the same trajectory) and then replayed on
    the bare model, so that other work on the machine hits all three alike; the whole run is
    repeated ``env_repeats`` times and each piece counts with its fastest time.
    """
    env, other = lesson.make_env(), lesson.make_env()
    unwrapped = other.unwrapped
    actions = random_actions(env, budget.env_steps)
    reference = raw_reference(env)
    recording = reference.record(lesson.make_env().unwrapped, actions) if reference is not None else None
    resets = run_env(env, actions)
    if recording is not None and recording.resets != resets:
        raise RuntimeError(f"{lesson.env_id}: the recording's episodes differ from the env's; is it deterministic?")
    run_env(env, actions[: budget.env_warmup])  # warm-up
    run_env(unwrapped, actions[: budget.env_warmup], resets)
    pieces = range(0, budget.env_steps, ENV_CHUNK)
    best = {kind: [math.inf] * len(pieces) for kind in ("env", "unwrapped", "raw")}
    for _ in range(budget.env_repeats):
        for k, start in enumerate(pieces):
            stop = min(start + ENV_CHUNK, budget.env_steps)
            chunk = actions[start:stop]
            best["env"][k] = min(best["env"][k], timed(functools.partial(run_env, env, chunk, None, start)))
            best["unwrapped"][k] = min(best["unwrapped"][k], timed(functools.partial(run_env, unwrapped, chunk, resets, start)))
            if reference is not None:
                best["raw"][k] = min(best["raw"][k], timed(functools.partial(reference.run, recording, start, stop)))
    env.close()
    other.close()
    n = budget.env_steps
    return EnvResult(
        lesson=lesson.name,
        env_id=lesson.env_id,
        steps=n,
        episodes=sum(resets) + 1,
        env_rate=n / sum(best["env"]),
        unwrapped_rate=n / sum(best["unwrapped"]),
        raw_rate=n / sum(best["raw"]) if reference is not None else None,
        raw_description=reference.description if reference else "no raw reference known",
    )
