"""Where a gradient update's time goes: each lesson's SB3 update against a plain PyTorch update
of the same networks and against the FLOP limit of this machine, and the SB3 update split into
its parts.

For each lesson in :data:`course_lib.lessons.LESSONS` (at one torch thread, on the agent that
``build_agent`` makes from the lesson's config, its replay buffer filled with
``learning_starts + batch_size`` random steps) this measures, in one run:

1. **The course's update**: SB3's ``agent.train(gradient_steps=K, batch_size=agent.batch_size)``,
   milliseconds per update; and the same ``K`` updates as ``K`` calls of ``agent.train(1)``, one
   update per call as ``learn`` makes them with ``gradient_steps=1``.
2. **A plain PyTorch update** (:class:`PlainUpdate`) of the same networks and losses, written out
   in the style of CleanRL: the agent's layers (copies of its ``nn.Sequential`` and
   ``nn.Linear`` modules, so the same sizes, activations and starting weights), the same batch
   size, the same algorithm (TD3 and DDPG: the twin or single critic's squared error to the
   target with target policy smoothing, the actor every ``policy_delay`` updates, then the Polyak
   update of both targets; SAC: the twin soft-Q loss, the reparameterised actor loss and the
   entropy coefficient's loss, then the critic's Polyak update), plain ``torch.optim.Adam`` with
   the agent's learning rates and weight decay, batches drawn with ``torch.randint`` from tensors
   already in memory. It has not the course's per-parameter gradient threshold (the split below
   times it); the course's separate actor and critic rates cost nothing per update (SB3's
   ``_update_learning_rate``, overridden, sets them once per ``train`` call).
3. **The FLOP limit**: the floating-point operations of one update's matrix products
   (:func:`update_flops`) divided by the rate torch reaches in this run on the lesson's largest
   layer (:func:`gemm_rate`): the time an update would take if every product ran at that rate
   and nothing else cost anything.
4. **The split** of the course's update (:func:`instrumented`): ``time.perf_counter`` around
   the replay buffer's ``sample``, the forward passes (the actors' and critics' ``forward``, the
   TD3 critic's ``q1_forward``, the SAC actor's ``action_log_prob``), ``Tensor.backward``, the
   optimisers' ``step`` and ``zero_grad``, ``polyak_update`` and the course's optimiser step
   pre-hook (the gradient threshold, :mod:`course_lib.agents.gradients`), each
   part timed without the parts it calls; "other" is the rest of ``train`` (loss and target
   arithmetic, the noise, ``.item()``, the logger). The plain update is split the same way
   (:func:`instrumented_plain`), for a part-by-part comparison.

Counting the FLOPs: a ``Linear(in, out)`` on a batch of ``b`` rows is one ``b x in`` by
``in x out`` product, ``2 * b * in * out`` FLOPs (a multiply-add counts 2). Its backward computes
the weight's gradient (``out x b`` by ``b x in``, as many FLOPs) when the weight is trained and
the input's gradient (``b x out`` by ``out x in``, as many again) when anything before the layer
needs a gradient: the first layer of a network whose input is data computes no input gradient;
the critic in the actor's loss computes both, down to the action. Every network pass an update
makes is counted (target actor and critics, the critics on the batch, the actor and the critic
again for the actor's loss, the latter once every ``policy_delay`` updates); biases, activations,
losses and the optimiser's element-wise arithmetic are left out (well under 1 % of the products'
FLOPs here). ``tests/test_benchmark_updates.py`` checks the count against torch's own
``FlopCounterMode``: it is exactly the plain update's. SB3's update makes 0.2-0.9 % more where
the critic has separate paths: the course's critic is handed ``[s, a]`` concatenated and slices
it apart, so in the actor's loss, where the action needs a gradient, autograd also computes the
input gradient of the observation path's first layer, which nothing uses. The largest layer
runs the matrix products at about the best rate this machine reaches on the lesson's shapes
(smaller ones run slower), so the limit is an optimistic floor, not a target.

The variants alternate within each round (in a rotating order), and each counts its fastest
round, so that other work on the machine slows them alike. Run it from the repository root::

    python benchmarks/updates.py                      # every lesson, 1-2 minutes on 2 cores
    python benchmarks/updates.py --quick              # smoke run, under 20 s
    python benchmarks/updates.py --lessons watertank quadruped --repeats 9 --output updates.md

A report, not a test: nothing is asserted about the speeds.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import torch
from update_plain import (
    HALF_LOG_2PI,
    LOG_STD_MAX,
    LOG_STD_MIN,
    PlainDeterministicActor,
    PlainGaussianActor,
    PlainQ,
    PlainUpdate,
    chain_flops,
    largest_layer,
    linears,
    replay_tensors,
    update_flops,
)
from update_report import (
    HEADING,
    NOTES,
    SPLIT_COLUMNS,
    SUMMARY_COLUMNS,
    fmt_ms,
    machine_line,
    markdown_table,
    report,
    split_table,
    summary_table,
)
from update_split import PARTS, Timer, instrumented, instrumented_plain
from update_threads import thread_check, two_threads

__all__ = [
    "SEED",
    "PARTS",
    "SUMMARY_COLUMNS",
    "SPLIT_COLUMNS",
    "HEADING",
    "Budget",
    "FULL",
    "QUICK",
    "log",
    "linears",
    "chain_flops",
    "PlainQ",
    "PlainDeterministicActor",
    "LOG_STD_MIN",
    "LOG_STD_MAX",
    "HALF_LOG_2PI",
    "PlainGaussianActor",
    "PlainUpdate",
    "replay_tensors",
    "update_flops",
    "largest_layer",
    "gemm_rate",
    "Timer",
    "instrumented",
    "instrumented_plain",
    "UpdateResult",
    "build",
    "timed",
    "measure_lesson",
    "markdown_table",
    "summary_table",
    "fmt_ms",
    "split_table",
    "machine_line",
    "NOTES",
    "report",
    "main",
]

SEED = 0


@dataclass(frozen=True)
class Budget:
    """Updates per timing, rounds (the fastest counts) and GEMM repeats per round."""

    name: str
    updates: int
    repeats: int
    gemm_repeats: int
    thread_check_updates: int = 50  # updates compared at one and at two threads


FULL = Budget("full", updates=10, repeats=21, gemm_repeats=10)
QUICK = Budget("quick", updates=4, repeats=2, gemm_repeats=5, thread_check_updates=4)


def log(message: str) -> None:
    """Progress on stderr, so that stdout carries only the report."""
    print(message, file=sys.stderr, flush=True)


def gemm_rate(batch: int, n_in: int, n_out: int, repeats: int) -> float:
    """FLOP/s of a Linear layer's three products on this shape: ``torch.addmm`` of the
    ``batch x in`` input and the ``in x out`` (transposed) weight, and the backward's
    ``batch x out`` by ``out x in`` (input gradient) and ``out x batch`` by ``batch x in``
    (weight gradient). The fastest of ``repeats`` timings."""
    gen = torch.Generator().manual_seed(SEED)
    x, grad = torch.randn(batch, n_in, generator=gen), torch.randn(batch, n_out, generator=gen)
    weight, bias = torch.randn(n_out, n_in, generator=gen), torch.randn(n_out, generator=gen)
    out_in, out_w = torch.empty(batch, n_in), torch.empty(n_out, n_in)
    out = torch.empty(batch, n_out)

    def products() -> None:
        torch.addmm(bias, x, weight.t(), out=out)
        torch.mm(grad, weight, out=out_in)
        torch.mm(grad.t(), x, out=out_w)

    for _ in range(3):
        products()
    best = math.inf
    inner = 10
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(inner):
            products()
        best = min(best, (time.perf_counter() - start) / inner)
    return 3 * 2 * batch * n_in * n_out / best


# ---------------------------------------------------------------------------- measuring
@dataclass
class UpdateResult:
    lesson: str
    algorithm: str
    batch: int
    flops: float  # per update
    layer: tuple[int, int]  # the largest layer, (in, out)
    gemm_rate: float  # FLOP/s on it
    course_s: float  # per update, agent.train(K)
    course_single_s: float  # per update, K calls of agent.train(1)
    plain_s: float  # per update
    split_s: dict[str, float] = field(default_factory=dict)  # per update, of the fastest instrumented round
    split_total_s: float = 0.0  # per update, the instrumented agent.train(K)
    plain_split_s: dict[str, float] = field(default_factory=dict)  # the same for the plain update
    plain_split_total_s: float = 0.0
    losses: dict[str, float] = field(default_factory=dict)  # the plain update's last losses
    course_2_threads_s: float = math.nan  # per update, agent.train(K) at two torch threads
    same_at_2_threads: object = None  # update_threads.ThreadCheck

    @property
    def limit_s(self) -> float:
        return self.flops / self.gemm_rate


def build(lesson):
    """The lesson's agent (``build_agent`` from its config) with ``learning_starts + batch_size``
    random steps in its replay buffer and no update made yet."""
    from course_lib.agents.builders import agent_algorithm, build_agent

    algorithm = agent_algorithm(lesson.algorithm)
    agent = build_agent(algorithm, lesson.make_env(), config=lesson.load_config(), seed=SEED)
    steps = int(agent.learning_starts) + int(agent.batch_size)
    starts, agent.learning_starts = agent.learning_starts, steps  # every step random, no update while filling
    agent.learn(total_timesteps=steps, log_interval=None)
    agent.learning_starts = starts
    return agent, algorithm


def timed(fn: Callable[[], object]) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def measure_lesson(lesson, budget: Budget) -> UpdateResult:
    """All four measurements of one lesson, the variants alternating within each round."""
    agent, algorithm = build(lesson)
    plain = PlainUpdate(agent, algorithm)
    k, batch = budget.updates, int(agent.batch_size)
    layer = largest_layer(plain)
    losses: dict[str, torch.Tensor] = {}

    def course() -> None:
        agent.train(gradient_steps=k, batch_size=batch)

    def course_single() -> None:
        for _ in range(k):
            agent.train(gradient_steps=1, batch_size=batch)

    def run_plain() -> None:
        for _ in range(k):
            losses.update(plain.step())

    def split(instrument, fn) -> Callable[[], tuple[float, dict[str, float]]]:
        def run() -> tuple[float, dict[str, float]]:
            timer = Timer()
            with instrument(timer):
                total = timed(fn)
            timer.seconds["other"] = total - sum(timer.seconds.values())
            return total, {part: timer.seconds[part] for part in PARTS if part in timer.seconds}

        return run

    splits = {
        "split": split(lambda timer: instrumented(agent, timer), course),
        "plain split": split(lambda timer: instrumented_plain(plain, timer), run_plain),
    }
    for fn in (course, course_single, run_plain, *splits.values()):  # warm-up: the first calls allocate
        fn()
    two_threads(course)
    best = {"course": math.inf, "single": math.inf, "plain": math.inf, "gemm": 0.0, **dict.fromkeys(splits, math.inf)}
    best["2 threads"] = math.inf
    parts: dict[str, dict[str, float]] = {}
    variants = ["course", "single", "plain", "split", "plain split", "gemm", "2 threads"]
    for round_ in range(budget.repeats):
        for name in variants[round_ % len(variants) :] + variants[: round_ % len(variants)]:
            if name == "gemm":
                best["gemm"] = max(best["gemm"], gemm_rate(batch, *layer, repeats=budget.gemm_repeats))
            elif name == "2 threads":
                best[name] = min(best[name], two_threads(course))
            elif name in splits:
                total, seconds = splits[name]()
                if total < best[name]:
                    best[name], parts[name] = total, seconds
            else:
                fn = {"course": course, "single": course_single, "plain": run_plain}[name]
                best[name] = min(best[name], timed(fn))
    return UpdateResult(
        lesson=lesson.name,
        algorithm=algorithm,
        batch=batch,
        flops=update_flops(plain),
        layer=layer,
        gemm_rate=best["gemm"],
        course_s=best["course"] / k,
        course_single_s=best["single"] / k,
        plain_s=best["plain"] / k,
        split_s={part: seconds / k for part, seconds in parts["split"].items()},
        split_total_s=best["split"] / k,
        plain_split_s={part: seconds / k for part, seconds in parts["plain split"].items()},
        plain_split_total_s=best["plain split"] / k,
        losses={name: float(value) for name, value in losses.items()},
        course_2_threads_s=best["2 threads"] / k,
        same_at_2_threads=thread_check(agent, updates=budget.thread_check_updates),
    )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--lessons", nargs="+", metavar="NAME", help="only these lessons (default: all)")
    p.add_argument("--repeats", type=int, help="rounds per lesson; the fastest counts (default 21, 2 with --quick)")
    p.add_argument("--updates", type=int, help="updates per timing (default 10, 4 with --quick)")
    p.add_argument("--quick", action="store_true", help="a smoke run of under 20 s")
    p.add_argument("--output", type=pathlib.Path, help="also write the report to this file")
    args = p.parse_args(argv)
    import course_lib
    from course_lib.lessons import LESSONS

    course_lib.configure_torch(1)
    budget = QUICK if args.quick else FULL
    if args.repeats or args.updates:
        budget = dataclasses.replace(budget, updates=args.updates or budget.updates, repeats=args.repeats or budget.repeats)
    names = args.lessons or list(LESSONS)
    unknown = [name for name in names if name not in LESSONS]
    if unknown:
        p.error(f"unknown lessons {unknown}; lessons: {', '.join(LESSONS)}")
    start = time.perf_counter()
    results = []
    for name in names:
        log(f"{name}: filling the buffer, then {budget.repeats} rounds of {budget.updates} updates per variant ...")
        results.append(measure_lesson(LESSONS[name], budget))
    text = report(results, budget, time.perf_counter() - start)
    print(text)
    if args.output is not None:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(text + "\n")
        log(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
