"""Speed report of every lesson: environment steps and training steps per second.

For each lesson in :data:`course_lib.lessons.LESSONS` this measures, in one run:

1. **Environment steps per second** of the lesson's environment (``gym.make(env_id)`` through
   the lesson's ``make_env``) under random valid actions, resetting at episode end, beside the
   raw simulation of the same model with the same actions and resets (``integrate_tank`` for
   the water tank, ``mujoco.mj_step`` for the same simulated time for MuJoCo lessons).
2. **Training steps per second** of the course's agent (``course_lib.training.train`` on
   ``build_agent``) beside stock SB3 with the same hyperparameters, and the course's agent at
   one and two torch threads.

It writes ``benchmarks/README.md`` (or ``--output``) and prints the results. Run it from the
repository root::

    python benchmarks/bench.py                                # full run, 4-9 minutes
    python benchmarks/bench.py --quick --output bench_quick.md  # smoke run, under 20 s

These are reports, not tests: nothing is asserted about the speeds.
"""

from __future__ import annotations

import argparse
import copy
import datetime
import math
import os
import pathlib
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

# Short mode cuts the course's training budget to a few hundred steps; a benchmark that sets
# its own budgets must not inherit it (e.g. from a shell that ran the notebook tests).
os.environ.pop("COURSE_SHORT", None)

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from course_lib.agents.builders import ALGORITHMS, build_agent, load_config  # noqa: E402
from course_lib.envs.water_tank import WaterTankEnv, integrate_tank  # noqa: E402
from course_lib.lessons import LESSONS, Lesson  # noqa: E402
from course_lib.pretrained import library_versions  # noqa: E402
from course_lib.training import TrainingOptions, train  # noqa: E402

DEFAULT_OUTPUT = pathlib.Path(__file__).resolve().parent / "README.md"
SEED = 0


# ---------------------------------------------------------------------------------- budgets
@dataclass(frozen=True)
class Budget:
    """How many steps each measurement runs; rates are the best over ``*_repeats`` timings."""

    name: str
    env_steps: int  # timed environment steps per repeat
    env_warmup: int  # untimed steps before the first timing
    env_repeats: int
    train_steps: int  # timed training steps, every one with a gradient update
    learning_starts: int  # random-action steps of the untimed warm-up ...
    warmup_updates: int  # ... followed by this many steps with updates
    train_repeats: int


FULL = Budget("full", env_steps=20_000, env_warmup=1_000, env_repeats=3, train_steps=1_500, learning_starts=100,
              warmup_updates=100, train_repeats=2)
QUICK = Budget("quick", env_steps=2_000, env_warmup=200, env_repeats=1, train_steps=300, learning_starts=100,
               warmup_updates=100, train_repeats=1)


def log(message: str) -> None:
    """Progress on stderr, so that stdout carries only the report."""
    print(message, file=sys.stderr, flush=True)


def timed(fn: Callable[[], object]) -> float:
    """Seconds ``fn()`` takes (``time.perf_counter``)."""
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


# ----------------------------------------------------------------------- raw simulations
@dataclass(frozen=True)
class RawReference:
    """The bare simulation under an environment: what stepping the model alone costs.

    ``prepare`` converts the environment's actions once, outside the timing, into what ``run``
    consumes; ``run(prepared, resets)`` advances the model once per action, over the same
    simulated time as one environment step, and resets it after step ``i`` when ``resets[i]``.
    """

    description: str
    prepare: Callable[[Sequence[np.ndarray]], list]
    run: Callable[[list, Sequence[bool]], None]


def water_tank_reference(env: WaterTankEnv) -> RawReference:
    """``integrate_tank(h, v, Ts)`` from the env's starting level ``h0``."""
    h0, dt = env.h0, env.Ts

    def run(volts: list[float], resets: Sequence[bool]) -> None:
        h = h0
        for v, reset in zip(volts, resets, strict=True):
            h = integrate_tank(h, v, dt)
            if reset:
                h = h0

    return RawReference(
        description=f"`integrate_tank(h, v, {dt})`",
        prepare=lambda actions: [float(a[0]) for a in actions],
        run=run,
    )


def mujoco_reference(env: gym.Env, model) -> RawReference:
    """``mujoco.mj_step`` on the env's model (own ``MjData``), for the env's step time."""
    import mujoco

    data = mujoco.MjData(model)
    dt = getattr(env, "dt", None)  # MujocoEnv: model.opt.timestep * frame_skip
    substeps = max(1, round(dt / model.opt.timestep)) if dt else int(getattr(env, "frame_skip", 1))

    def run(controls: list[np.ndarray], resets: Sequence[bool]) -> None:
        for ctrl, reset in zip(controls, resets, strict=True):
            data.ctrl[:] = ctrl
            mujoco.mj_step(model, data, nstep=substeps)
            if reset:
                mujoco.mj_resetData(model, data)

    return RawReference(
        description=f"`mujoco.mj_step(model, data, nstep={substeps})`",
        prepare=lambda actions: [np.asarray(a, dtype=np.float64) for a in actions],
        run=run,
    )


def _mujoco_model(env: gym.Env):
    """The env's ``mujoco.MjModel``, or ``None`` (also when MuJoCo is not installed)."""
    try:
        import mujoco
    except ImportError:
        return None
    model = getattr(env, "model", None)
    return model if isinstance(model, mujoco.MjModel) else None


def raw_reference(env: gym.Env) -> RawReference | None:
    """The raw simulation of ``env``'s model, or ``None`` where none is known."""
    unwrapped = env.unwrapped
    if isinstance(unwrapped, WaterTankEnv):
        return water_tank_reference(unwrapped)
    model = _mujoco_model(unwrapped)
    if model is not None:
        return mujoco_reference(unwrapped, model)
    return None


# ------------------------------------------------------------------ 1. environment steps
@dataclass
class EnvResult:
    lesson: str
    env_id: str
    steps: int
    env_rate: float
    raw_rate: float | None
    raw_description: str

    @property
    def ratio(self) -> float | None:
        return self.env_rate / self.raw_rate if self.raw_rate else None


def random_actions(env: gym.Env, n: int) -> list[np.ndarray]:
    """``n`` valid actions drawn from the action space (seeded)."""
    env.action_space.seed(SEED)
    return [env.action_space.sample() for _ in range(n)]


def run_env(env: gym.Env, actions: Sequence[np.ndarray]) -> list[bool]:
    """Step ``env`` through ``actions``, resetting at episode end; ``True`` where it reset."""
    env.reset(seed=SEED)
    resets = []
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        done = terminated or truncated
        if done:
            env.reset()
        resets.append(done)
    return resets


def environment_rates(lesson: Lesson, budget: Budget) -> EnvResult:
    """Steps per second of the lesson's env and of its raw simulation, same actions and resets."""
    env = lesson.make_env()
    actions = random_actions(env, budget.env_steps)
    run_env(env, actions[: budget.env_warmup])  # warm-up
    resets: list[bool] = []

    def env_pass():
        resets[:] = run_env(env, actions)

    env_time = min(timed(env_pass) for _ in range(budget.env_repeats))
    reference = raw_reference(env)
    raw_rate = None
    if reference is not None:
        prepared = reference.prepare(actions)
        reference.run(prepared[: budget.env_warmup], resets[: budget.env_warmup])  # warm-up
        raw_time = min(timed(lambda: reference.run(prepared, resets)) for _ in range(budget.env_repeats))
        raw_rate = budget.env_steps / raw_time
    env.close()
    return EnvResult(
        lesson=lesson.name,
        env_id=lesson.env_id,
        steps=budget.env_steps,
        env_rate=budget.env_steps / env_time,
        raw_rate=raw_rate,
        raw_description=reference.description if reference else "no raw reference known",
    )


# --------------------------------------------------------------------- 2. training steps
@dataclass
class TrainResult:
    lesson: str
    algorithm: str
    steps: int
    course_rate: float  # one torch thread
    stock_rate: float  # one torch thread
    course_rate_2_threads: float
    course_critic_parameters: int
    stock_critic_parameters: int
    settings: dict = field(default_factory=dict)  # shared hyperparameters, for the report

    @property
    def ratio(self) -> float:
        return self.course_rate / self.stock_rate

    @property
    def thread_ratio(self) -> float:
        return self.course_rate_2_threads / self.course_rate


def episode_limit(lesson: Lesson) -> int:
    """Steps per episode: the env's registered time limit (what stock SB3 sees), else the config's."""
    config = load_config(lesson.algorithm, lesson.env_id)
    return int(gym.spec(lesson.env_id).max_episode_steps or config.get("training", {}).get("max_steps_per_episode", 1000))


def stock_net_arch(config: dict) -> dict[str, list[int]]:
    """SB3's ``net_arch``: the actor's sizes and the critic's joint (trunk) sizes."""
    nets = config.get("networks", {})
    critic = nets.get("critic", {})
    joint = critic.get("joint", [256, 256]) if isinstance(critic, dict) else critic
    return {"pi": list(nets.get("actor", [256, 256])), "qf": list(joint)}


def course_agent(lesson: Lesson, budget: Budget):
    """The course's agent for the lesson, as the CLI builds it (with the budget's learning_starts)."""
    return build_agent(lesson.algorithm, lesson.make_env(), seed=SEED, learning_starts=budget.learning_starts)


def stock_settings(lesson: Lesson, budget: Budget) -> dict:
    """The course agent's hyperparameters as SB3 constructor arguments.

    They are read back from a built course agent, so stock SB3 gets exactly the values the
    builder derived from the config (noise scales converted to SB3's [-1, 1] actions).
    """
    agent = course_agent(lesson, budget)
    keys = set(load_config(lesson.algorithm, lesson.env_id).get("agent", {})) | {"learning_rate", "learning_starts"}
    keys -= {"policy_kwargs", "actor_learning_rate", "critic_learning_rate"}  # set otherwise, or not by stock SB3
    settings = {key: getattr(agent, key) for key in sorted(keys) if hasattr(agent, key)}
    if getattr(agent, "action_noise", None) is not None:
        settings["action_noise"] = agent.action_noise
    return settings


def stock_model(lesson: Lesson, settings: dict):
    """Stock SB3: the same algorithm class with ``"MlpPolicy"`` and the shared settings."""
    return ALGORITHMS[lesson.algorithm](
        "MlpPolicy",
        lesson.make_env(),
        policy_kwargs={"net_arch": stock_net_arch(load_config(lesson.algorithm, lesson.env_id))},
        seed=SEED,
        device="cpu",
        **copy.deepcopy(settings),  # each model its own action noise
    )


def critic_parameters(model) -> int:
    """Learnable parameters of the model's (twin) critic."""
    return sum(p.numel() for p in model.policy.critic.parameters())


def timed_learning(agent, learn: Callable[[int], object], budget: Budget) -> float:
    """Training steps per second of ``learn(steps)`` on ``agent``, after an untimed warm-up.

    The warm-up takes ``learning_starts`` random steps and then ``warmup_updates`` steps with
    updates; learning having started, ``learning_starts`` is set to 0 so that every timed
    step includes its gradient update.
    """
    learn(agent.learning_starts + budget.warmup_updates)
    agent.learning_starts = 0
    elapsed = timed(lambda: learn(budget.train_steps))
    return agent.num_timesteps / elapsed  # learn resets num_timesteps: steps of the timed call


def course_rate(lesson: Lesson, budget: Budget) -> float:
    """The course's way: ``train(build_agent(...))`` (two-path critic, gradient hooks, monitor)."""
    agent = course_agent(lesson, budget)
    limit = episode_limit(lesson)

    def learn(steps: int):
        episodes = math.ceil(steps / limit)
        options = TrainingOptions(max_episodes=episodes, max_steps_per_episode=limit, stop_training_criteria="None")
        train(agent, options=options, evaluator=None, progress_bar=False)

    return timed_learning(agent, learn, budget)


def stock_rate(lesson: Lesson, budget: Budget, settings: dict) -> float:
    """Stock SB3's way: ``model.learn(total_timesteps=N)`` without callbacks."""
    model = stock_model(lesson, settings)
    return timed_learning(model, lambda steps: model.learn(total_timesteps=steps), budget)


def with_threads(n: int, fn: Callable[[], float]) -> float:
    """``fn()`` with ``n`` torch threads, then back to one."""
    torch.set_num_threads(n)
    try:
        return fn()
    finally:
        torch.set_num_threads(1)


def training_rates(lesson: Lesson, budget: Budget) -> TrainResult:
    """Best rates over ``train_repeats`` rounds, each round course, stock, course at 2 threads."""
    settings = stock_settings(lesson, budget)
    course, stock, course_2 = [], [], []
    for _ in range(budget.train_repeats):  # interleaved, so that a busy moment hits all three
        course.append(course_rate(lesson, budget))
        stock.append(stock_rate(lesson, budget, settings))
        course_2.append(with_threads(2, lambda: course_rate(lesson, budget)))
    return TrainResult(
        lesson=lesson.name,
        algorithm=lesson.algorithm,
        steps=budget.train_steps,
        course_rate=max(course),
        stock_rate=max(stock),
        course_rate_2_threads=max(course_2),
        course_critic_parameters=critic_parameters(course_agent(lesson, budget)),
        stock_critic_parameters=critic_parameters(stock_model(lesson, settings)),
        settings=settings,
    )


# -------------------------------------------------------------------------------- report
INTRO = """\
# Benchmarks

How fast the course's environments and agents run, measured by `benchmarks/bench.py`, which
also wrote this file. For every lesson it measures:

1. **Environment steps per second.** The lesson's environment as learners get it
   (`gym.make(env_id)`, with Gymnasium's wrappers, the action check, the reward and the info
   dict) under random valid actions, resetting at episode end, beside the raw simulation of the
   same model with the same actions and resets: `integrate_tank(h, v, Ts)` for the water tank,
   `mujoco.mj_step` on the env's model for the same simulated time for MuJoCo lessons. The
   ratio env/raw is the share of the environment's time spent simulating.
2. **Training steps per second.** Environment steps of `model.learn` including their gradient
   updates (after an untimed warm-up of `learning_starts` random steps and a first few updates),
   of the course's agent, `course_lib.training.train(build_agent(...))` (two-path critic,
   per-parameter gradient threshold hooks, `TrainingMonitor` callback), beside stock SB3: the
   same algorithm with `"MlpPolicy"` (`net_arch`: the actor's sizes and the critic's joint
   sizes), the same hyperparameters and `model.learn(total_timesteps=N)` without callbacks.
   The ratio course/stock is what the course's way of training costs. Most of it is the
   network, not the machinery: the stock critic has only the joint layers, while the course's
   critic puts its observation and action layers in front of them, so it is deeper and has
   many more parameters (both counts are in the table).
3. **Torch threads.** The course's agent at one and at two torch threads: what a second
   thread buys for networks this small. The CLI defaults to `--threads 1`, which also leaves
   the other core to the rest of the machine. Everything else here runs at one thread.

Run it from the repository root:

```bash
python benchmarks/bench.py                                 # full run, 4-9 minutes: rewrites this file
python benchmarks/bench.py --quick --output bench_quick.md  # smoke run, under 20 s
```

The numbers are rates measured in one run on one machine (the best of a few repeats); other
work on the machine, its CPU and the library versions all move them, so compare only the
ratios, each taken between measurements of the same run.
"""


def fmt_rate(rate: float | None) -> str:
    return "—" if rate is None else f"{rate:,.0f}"


def fmt_ratio(ratio: float | None) -> str:
    return "—" if ratio is None else f"{ratio:.2f}"


def fmt_setting(value) -> str:
    if hasattr(value, "frequency") and hasattr(value, "unit"):  # SB3's TrainFreq
        return f"{value.frequency} {value.unit.value}"
    return repr(value) if isinstance(value, str) else str(value)


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]], right: Sequence[bool]) -> str:
    align = ["---:" if r else ":---" for r in right]
    lines = [header, align, *rows]
    return "\n".join("| " + " | ".join(cells) + " |" for cells in lines)


def env_table(results: Sequence[EnvResult]) -> str:
    rows = [
        [r.lesson, f"`{r.env_id}`", f"{r.steps:,}"]
        + [fmt_rate(r.env_rate), fmt_rate(r.raw_rate), fmt_ratio(r.ratio), r.raw_description]
        for r in results
    ]
    header = ["lesson", "env id", "steps", "env (steps/s)", "raw (steps/s)", "env/raw", "raw reference"]
    return markdown_table(header, rows, [False, False, True, True, True, True, False])


def train_table(results: Sequence[TrainResult]) -> str:
    rows = [
        [r.lesson, r.algorithm.upper(), f"{r.steps:,}", fmt_rate(r.course_rate), fmt_rate(r.stock_rate), fmt_ratio(r.ratio)]
        + [f"{r.course_critic_parameters:,} / {r.stock_critic_parameters:,}"]
        for r in results
    ]
    header = ["lesson", "algorithm", "timed steps", "course (steps/s)", "stock SB3 (steps/s)", "course/stock"]
    header += ["critic parameters (course / stock)"]
    return markdown_table(header, rows, [False, False, True, True, True, True, True])


def thread_table(results: Sequence[TrainResult]) -> str:
    rows = [
        [r.lesson, r.algorithm.upper(), fmt_rate(r.course_rate), fmt_rate(r.course_rate_2_threads), fmt_ratio(r.thread_ratio)]
        for r in results
    ]
    header = ["lesson", "algorithm", "1 thread (steps/s)", "2 threads (steps/s)", "2 threads / 1 thread"]
    return markdown_table(header, rows, [False, False, True, True, True])


def settings_lines(results: Sequence[TrainResult]) -> str:
    lines = []
    for r in results:
        shared = ", ".join(f"`{key}={fmt_setting(value)}`" for key, value in r.settings.items())
        lines.append(f"- {r.lesson}: {shared}")
    return "\n".join(lines)


def cpu_model() -> str:
    """The CPU's model name from ``/proc/cpuinfo``, else ``platform.processor()``."""
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def results_section(env_results, train_results, budget: Budget, seconds: float, es_section: str = "") -> str:
    """The measured part of the report (also printed to stdout)."""
    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    versions = ", ".join(f"{name} {version}" for name, version in library_versions().items())
    return f"""\
## Results

Measured {now} on {cpu_model()} ({os.cpu_count()} logical cores, {platform.system()}), {budget.name} run of {seconds:.0f} s.
Library versions: {versions}.

### Environment steps per second

{env_table(env_results)}

### Training steps per second

{train_table(train_results)}

Both sides share the seed ({SEED}), the episode length and these hyperparameters (read from the
course's built agent; noise in SB3's [-1, 1] action scale; `learning_starts` applies to the
warm-up, the timed steps all update):

{settings_lines(train_results)}

### Torch threads (course agent)

{thread_table(train_results)}

### ES-TD3 (population 25): generation wall time, and the population evaluated by 2 worker processes against 1

{es_section}

The actors are drawn from the initial distribution. At that stage the biped's episodes end
within a few steps, so its evaluation is mostly fixed costs; the speed-up shows on long episodes
(Pendulum's are 200 steps), and grows as the biped learns to stay up.
"""


# ---------------------------------------------------------------------------------- ES-RL
ES_CASES = (("course_lib/BipedWalk-v0", 400), ("Pendulum-v1", 200))  # (env id, steps per episode)


def es_generation_seconds(env_id: str, max_steps: int, generations: int) -> tuple[float, int]:
    """Mean wall time of one ES-TD3 generation (population 25, one train epoch, in-process)."""
    from course_lib.training.es_rl import ESTrainingOptions, train_es

    cfg = load_config("es_td3", env_id)
    agent = build_agent("td3", gym.make(env_id), config=cfg, seed=SEED)
    es = {**cfg["es"], "population_size": 25, "max_generations": generations, "max_steps_per_episode": max_steps}
    es.update(train_epochs=1, parallel_backend="none", progress_bar=False, verbose=0)
    es.update(stop_training_criteria="None", seed=SEED)
    result = train_es(agent, env_id, ESTrainingOptions.from_dict(es))
    return result.wall_time_s / generations, result.total_env_steps // generations


def population_evaluation_seconds(env_id: str, max_steps: int, backend: str, workers: int, repeats: int) -> float:
    """Best wall time of evaluating 25 actors (the initial distribution) with a warm evaluator."""
    from torch.nn.utils import parameters_to_vector

    from course_lib.training.parallel import make_evaluator

    cfg = load_config("es_td3", env_id)
    actor = build_agent("td3", gym.make(env_id), config=cfg, seed=SEED).actor
    mean = parameters_to_vector(actor.parameters()).detach().numpy()
    rng = np.random.default_rng(SEED)
    population = mean + 0.25 * rng.standard_normal((25, mean.size))
    seeds = [[1000 + i] for i in range(25)]
    with make_evaluator(backend, env_id, actor, max_steps, num_workers=workers) as evaluator:
        evaluator.evaluate(population[:workers], seeds[:workers])  # start the workers
        return min(timed(lambda: evaluator.evaluate(population, seeds)) for _ in range(repeats))


def es_table(generations: int, repeats: int) -> str:
    rows = []
    for env_id, max_steps in ES_CASES:
        log(f"ES-TD3 on {env_id}: generations, then 1 worker vs 2 worker processes ...")
        generation, steps = es_generation_seconds(env_id, max_steps, generations)
        one = population_evaluation_seconds(env_id, max_steps, "none", 1, repeats)
        two = population_evaluation_seconds(env_id, max_steps, "processes", 2, repeats)
        rows.append([f"`{env_id}`", f"{steps:,}", f"{generation:.2f}", f"{one:.3f}", f"{two:.3f}", f"{one / two:.2f}"])
    header = ["env id", "env steps / generation", "generation (s)", "evaluation, 1 worker (s)", "2 processes (s)"]
    header.append("speed-up")
    return markdown_table(header, rows, [False, True, True, True, True, True])


# ---------------------------------------------------------------------------------- main
def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--quick", action="store_true", help="fewer steps: a smoke run of under 20 s")
    p.add_argument("--output", type=pathlib.Path, default=DEFAULT_OUTPUT, help=f"report file (default {DEFAULT_OUTPUT})")
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    budget = QUICK if args.quick else FULL
    torch.set_num_threads(1)
    start = time.perf_counter()
    env_results, train_results = [], []
    for lesson in LESSONS.values():
        log(f"{lesson.name}: environment steps ...")
        env_results.append(environment_rates(lesson, budget))
        log(f"{lesson.name}: training steps ...")
        if lesson.algorithm in ALGORITHMS:  # ES-TD3 lessons are timed per generation below
            train_results.append(training_rates(lesson, budget))
    es_section = es_table(generations=2 if args.quick else 4, repeats=1 if args.quick else 3)
    section = results_section(env_results, train_results, budget, time.perf_counter() - start, es_section)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(INTRO + "\n" + section)
    print(section)
    log(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
