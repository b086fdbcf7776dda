"""How ``benchmarks/bench.py`` writes what :mod:`measure` measured: formatting only, no timing.

The report (``benchmarks/README.md`` by default) is, in this order:

1. :data:`INTRO`: ``# Benchmarks``, what is measured and how, and how to run it;
2. ``## Results`` (:func:`results_section`, also printed to stdout): when, where and with which
   library versions it was measured, then four ``###`` sections, each a markdown table
   (:func:`markdown_table`; rates with thousands separators, ratios to two decimals, ``—`` where
   there is no value): environment steps per second (:func:`env_section`: :func:`env_table` and
   :data:`ENV_NOTES`), training steps per second (:func:`train_table` and the shared
   hyperparameters), torch threads (:func:`thread_table`) and ES-TD3 (:func:`es_table`);
3. any later ``## `` sections that other scripts wrote into the file (such as the one
   ``benchmarks/updates.py`` measures): a rewrite keeps them (:func:`later_sections`).

``--env-only`` rewrites only the introduction and the environment section
(:func:`replace_env_section`), with its own line saying how it was measured
(:func:`env_only_measured`), and keeps the rest.
"""

from __future__ import annotations

import datetime
import os
import platform
from collections.abc import Sequence

from measure import SEED, Budget, EnvResult, ESResult, TrainResult  # the sibling module (benchmarks/ on sys.path)

from course_lib.pretrained import library_versions
from course_lib.torch_setup import cpu_model

ENV_NOTES = """\
Steps (episodes): the timed steps and the episodes they made up (random actions end the legged
robots' episodes within 11-15 steps, so their resets count). The raw reference is the env's own
compiled model: the quadruped's carries the four foot-force sensors the env adds (2-3 % of a
physics step). Other work on the machine slows both sides alike only on average, so ratios from
a busy machine scatter by about ±0.05 between runs.

What an env step costs besides the physics, and what limits the ratio (microseconds from
`timeit` on this machine, best of several repeats; the table's own split is in its last column):

- **The physics is cheap.** An env step is 5 physics steps of 8-15 µs (the legged robots) or 10
  of 5 µs (the arm), 40-75 µs in all, so a ratio of 0.8 leaves 10-19 µs for everything else:
  Gymnasium's wrappers (about 1 µs), the action check (1-2 µs), recomputing the new state's
  frames and velocities (1-1.5 µs) and the observation, reward, termination and `info` of the
  step, each a handful of numpy calls on 2- to 44-element arrays at 0.2-1.2 µs a call.
- **The numbers must not change, so part of the work must stay in numpy.** The ball's position
  and velocity in the plate's frame and the plate's angles are 3x3 matrix products, which numpy
  computes with OpenBLAS's fused multiply-adds (plain Python arithmetic differs in the last bit in
  2 of 3 cases); the quadruped's control penalty is numpy's pairwise sum of 8 squares (a running
  sum differs in 2 of 5 cases). What the env computes in Python instead (Euler angles, the
  termination rules, the reward terms, the foot forces' normal and `math.hypot` friction) gives
  the same floats by construction.
- **Resets.** A reset (keyframe, draws, placing the feet on the floor, `mj_forward`, the first
  observation) costs 35-50 µs; with 11-15 steps per episode that is 3-4 µs per step for the legged
  robots.
- **The water tank** has no MuJoCo: its raw reference is the RK4 integration alone (about 11 µs),
  and the env's reward, generated from the step-response requirement, takes longer than that.

Before the env layer was reworked (December 2026) the same measure gave env/raw 0.28-0.38 (ball
balance 0.37, 0.38 with a random ball, quadruped 0.33, biped 0.35, water tank 0.28, in a run just
before the one in the table, on the same machine under the same load). What the rework changed,
keeping every observation, reward, termination and `info` the same to the bit: no `mj_forward`
after the physics steps (it costs about a physics step; the observation needs only kinematics,
centre-of-mass quantities and velocities, three calls of 1-1.5 µs together), the quadruped's foot
forces read once per agent step from contact sensors that keep a sample per physics step (read in
Python after each physics step they took 3-4 µs each, a third of the physics), an action check
with a fast path (from 20-30 µs to 1-2 µs), the ball's three 3x3 products as one, and views into
MuJoCo's arrays in place of name lookups and copies.
"""

INTRO = """\
# Benchmarks

How fast the course's environments and agents run, measured by `benchmarks/bench.py`, which
also wrote this file. For every lesson it measures:

1. **Environment steps per second.** The lesson's environment as learners get it
   (`gym.make(env_id)` with the lesson's `env_kwargs`: Gymnasium's wrappers, the action check,
   the reward and the info dict), and the env class alone (`env.unwrapped`), under random valid
   actions, resetting at episode end, beside the raw simulation of the same model replaying
   what the env did: the controls it gave the simulation, `frame_skip` physics steps per env
   step (`mujoco.mj_step(model, data, nstep=frame_skip)`; `integrate_tank` for the water tank),
   each episode started from the state the env's reset produced. Both sides simulate the same
   states and contacts. The steps are timed in pieces of 250, each piece through the made env,
   the unwrapped env and the raw simulation one after the other, and each piece counts with its
   fastest time over the rounds, so that other work on the machine slows all three alike. The
   ratio env/raw is
   the share of the environment's time spent simulating; the microseconds split an env step into
   the raw simulation, the env's own Python work (unwrapped less raw) and Gymnasium's wrappers
   (`gym.make` less unwrapped).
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

It then prints the update table (`updates.py`, section "Where an update's time goes") and the
recipe-time comparison against an earlier commit at one and two threads (`recipes.py`, section
"Recipe time, side by side"); those sections, with their notes, are written by their own
scripts (`--output`).

Run it from the repository root:

```bash
python benchmarks/bench.py                                 # full run, 20-30 minutes: rewrites its results section
python benchmarks/bench.py --no-recipes                    # without the recipe comparison, 6-11 minutes
python benchmarks/bench.py --quick --output bench_quick.md  # smoke run, 3-4 minutes
python benchmarks/bench.py --env-only                       # the environment part, about a minute: rewrites its section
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


def fmt_us(value: float | None) -> str:
    return "—" if value is None else f"{value:.1f}"


def env_table(results: Sequence[EnvResult]) -> str:
    rows = []
    for r in results:
        raw, own, wrappers = r.split_us()
        rows.append(
            [r.lesson, f"`{r.env_id}`", f"{r.steps:,} ({r.episodes:,})", fmt_rate(r.env_rate), fmt_rate(r.unwrapped_rate)]
            + [fmt_rate(r.raw_rate), f"**{fmt_ratio(r.ratio)}**", fmt_ratio(r.unwrapped_ratio)]
            + [f"{fmt_us(raw)} / {fmt_us(own)} / {fmt_us(wrappers)}", r.raw_description]
        )
    header = ["lesson", "env id", "steps (episodes)", "env (steps/s)", "unwrapped (steps/s)", "raw (steps/s)", "env/raw"]
    header += ["unwrapped/raw", "µs per step: raw / env's Python / wrappers", "raw reference"]
    return markdown_table(header, rows, [False, False, True, True, True, True, True, True, True, False])


ENV_HEADING = "### Environment steps per second"


def env_section(env_results: Sequence[EnvResult], measured: str = "") -> str:
    """The environment part of the report: its heading, the table and what limits the ratios."""
    lines = [ENV_HEADING, ""]
    if measured:
        lines += [measured, ""]
    lines += [env_table(env_results), "", ENV_NOTES]
    return "\n".join(lines).rstrip("\n")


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


def es_table(results: Sequence[ESResult]) -> str:
    rows = [
        [f"`{r.env_id}`", f"{r.steps_per_generation:,}", f"{r.generation_seconds:.2f}"]
        + [f"{r.one_worker_seconds:.3f}", f"{r.two_processes_seconds:.3f}", f"{r.speedup:.2f}"]
        for r in results
    ]
    header = ["env id", "env steps / generation", "generation (s)", "evaluation, 1 worker (s)", "2 processes (s)"]
    header.append("speed-up")
    return markdown_table(header, rows, [False, True, True, True, True, True])


def now() -> str:
    return datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")


def versions() -> str:
    return ", ".join(f"{name} {version}" for name, version in library_versions().items())


def results_section(
    env_results: Sequence[EnvResult],
    train_results: Sequence[TrainResult],
    budget: Budget,
    seconds: float,
    es_results: Sequence[ESResult] = (),
) -> str:
    """The measured part of the report (also printed to stdout)."""
    es_section = es_table(es_results) if es_results else ""
    return f"""\
## Results

Measured {now()} on {cpu_model()} ({os.cpu_count()} logical cores, {platform.system()}), {budget.name} run of {seconds:.0f} s.
Library versions: {versions()}.

{env_section(env_results)}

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


def env_only_measured(budget: Budget, seconds: float) -> str:
    """The line under the environment heading of an ``--env-only`` run of ``seconds``."""
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "unknown"
    return (
        f"Measured {now()} on {cpu_model()} ({os.cpu_count()} logical cores, {platform.system()}), "
        f"{budget.name} run (`--env-only`) of {seconds:.0f} s, {budget.env_steps:,} steps, "
        f"best of {budget.env_repeats}; load average {load} when it ended. Library versions: {versions()}."
    )


# ------------------------------------------------------------------- rewriting the report
def split_later_sections(report: str) -> tuple[str, str]:
    """``report`` cut before the first ``## `` heading after this script's ``## Results`` (such as
    the section ``benchmarks/updates.py`` measures): this script's part, and the sections after it
    (``""`` where there are none), which a rewrite keeps."""
    results = report.find("## Results")
    later = report.find("\n## ", results) if results >= 0 else -1
    return (report, "") if later < 0 else (report[: later + 1], report[later + 1 :])


def later_sections(report: str) -> str:
    """The sections after this script's part of ``report``, to append to a new one (``""`` if none)."""
    later = split_later_sections(report)[1].strip("\n")
    return "\n" + later + "\n" if later else ""


def full_report(section: str, old: str = "") -> str:
    """A new report: the introduction, ``section`` (:func:`results_section`) and the later
    sections of the ``old`` report."""
    return INTRO + "\n" + section + later_sections(old)


def replace_env_section(report: str, section: str) -> str:
    """``report`` with its introduction and environment section replaced (appended when absent);
    the other sections, also those after ``## Results``, are kept."""
    later = later_sections(report)
    report = split_later_sections(report)[0]
    results = report.find("## Results")
    rest = report[results:] if results >= 0 else "## Results\n"
    start = rest.find(ENV_HEADING)
    if start < 0:
        return INTRO + "\n" + rest.rstrip("\n") + "\n\n" + section + "\n" + later
    end = rest.find("\n### ", start + len(ENV_HEADING))
    tail = rest[end:].rstrip("\n") + "\n" if end >= 0 else ""
    return INTRO + "\n" + rest[:start] + section + "\n" + tail + later
