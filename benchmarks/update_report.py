"""The markdown report of ``updates.py``: its heading, the machine it ran on, the summary table
(:data:`SUMMARY_COLUMNS`), the split table (:data:`SPLIT_COLUMNS`) and what the columns mean."""

from __future__ import annotations

import datetime
import os
import platform
from typing import TYPE_CHECKING

import numpy as np
import torch
from update_split import PARTS

if TYPE_CHECKING:
    from updates import Budget, UpdateResult


SUMMARY_COLUMNS = (
    "lesson",
    "algorithm",
    "batch",
    "MFLOP per update",
    "largest layer: GFLOP/s",
    "course ms",
    "course, 1 per call ms",
    "plain ms",
    "course/plain",
    "FLOP limit ms",
    "course/limit",
    "plain/limit",
)
SPLIT_COLUMNS = ("lesson", *PARTS, "instrumented ms")
THREAD_COLUMNS = ("lesson", "algorithm", "1 thread ms", "2 threads ms", "1 thread / 2 threads", "same numbers at 2 threads")
HEADING = "## Where an update's time goes"


# -------------------------------------------------------------------------------- report
def markdown_table(header, rows, right) -> str:
    lines = [list(header), ["---:" if r else ":---" for r in right], *rows]
    return "\n".join("| " + " | ".join(cells) + " |" for cells in lines)


def summary_table(results: list[UpdateResult]) -> str:
    rows = []
    for r in results:
        ms = [r.course_s * 1e3, r.course_single_s * 1e3, r.plain_s * 1e3]
        rows.append(
            [r.lesson, r.algorithm.upper(), str(r.batch), f"{r.flops / 1e6:.1f}"]
            + [f"{r.layer[0]}x{r.layer[1]}: {r.gemm_rate / 1e9:.1f}", *(f"{v:.2f}" for v in ms)]
            + [f"**{r.course_s / r.plain_s:.2f}**", f"{r.limit_s * 1e3:.2f}"]
            + [f"{r.course_s / r.limit_s:.1f}", f"{r.plain_s / r.limit_s:.1f}"]
        )
    return markdown_table(SUMMARY_COLUMNS, rows, [False, False] + [True] * (len(SUMMARY_COLUMNS) - 2))


def fmt_ms(seconds: float) -> str:
    ms = seconds * 1e3
    return f"{ms:.2f}" if abs(ms) >= 0.1 else f"{ms:.3f}"


def split_table(results: list[UpdateResult]) -> str:
    """Per lesson, the course's split and below it the plain update's (``<lesson>, plain``)."""
    rows = []
    for r in results:
        for label, split, total in (
            (r.lesson, r.split_s, r.split_total_s),
            (f"{r.lesson}, plain", r.plain_split_s, r.plain_split_total_s),
        ):
            cells = [f"{fmt_ms(split[p])} ({100 * split[p] / total:.0f} %)" if p in split else "—" for p in PARTS]
            rows.append([label, *cells, fmt_ms(total)])
    return markdown_table(SPLIT_COLUMNS, rows, [False] + [True] * (len(SPLIT_COLUMNS) - 1))


def thread_table(results: list[UpdateResult]) -> str:
    """Per lesson, the course's update at one and at two torch threads, and whether the two
    compute the same parameters (``update_threads.thread_check``)."""
    rows = [
        [r.lesson, r.algorithm.upper(), f"{r.course_s * 1e3:.2f}", f"{r.course_2_threads_s * 1e3:.2f}"]
        + [f"**{r.course_s / r.course_2_threads_s:.2f}**", str(r.same_at_2_threads)]
        for r in results
    ]
    return markdown_table(THREAD_COLUMNS, rows, [False, False, True, True, True, False])


def machine_line(budget: Budget, seconds: float) -> str:
    import stable_baselines3

    from course_lib.torch_setup import cpu_model

    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "unknown"
    mkl = os.environ.get("MKL_CBWR") or "unset"
    return (
        f"Measured {now} on {cpu_model()} ({os.cpu_count()} logical cores, {platform.system()}), "
        f"torch {torch.__version__} at {torch.get_num_threads()} thread(s), `MKL_CBWR` {mkl}; {budget.name} run of "
        f"{seconds:.0f} s, {budget.updates} updates per timing, fastest of {budget.repeats} rounds; load average {load} "
        f"when it ended. Python {platform.python_version()}, numpy {np.__version__}, "
        f"stable-baselines3 {stable_baselines3.__version__}."
    )


NOTES = """\
Columns: *course* is SB3's `agent.train(gradient_steps=K)` on the course's agent (`build_agent`),
*course, 1 per call* the same updates as `K` calls of `agent.train(gradient_steps=1)` (what
`learn` does with `gradient_steps=1`), *plain* the same networks and losses in plain PyTorch
with `torch.optim.Adam` and no hooks; milliseconds per update. *MFLOP per update*: the matrix
products' floating-point operations (a multiply-add counts 2); *largest layer*: its shape and the
rate torch's `addmm`/`mm` reach on it, forward and backward, in this run; *FLOP limit*: the update
at that rate. The split: milliseconds per update of the instrumented `agent.train(K)` (its
fastest round) and the share of each part; each part without the timed parts it calls (the
optimiser step without its hooks); *other* is the rest of `train`: loss and target arithmetic,
target-policy noise, `.item()` and the logger.

The threads: *1 thread* is the table's *course* column, *2 threads* the same `agent.train(K)`
at two torch threads in the same rounds; *same numbers at 2 threads*: whether the same updates
from the same state and random draws give every parameter the same bits at both thread counts
(`benchmarks/update_threads.py`; otherwise the largest difference)."""


def report(results: list[UpdateResult], budget: Budget, seconds: float) -> str:
    """The markdown report: heading, machine, the two tables and what the columns mean."""
    return "\n\n".join(
        [
            HEADING,
            machine_line(budget, seconds),
            summary_table(results),
            "The split of the course's update (ms per update, share of the update):",
            split_table(results),
            "The course's update at one and at two torch threads:",
            thread_table(results),
            NOTES,
        ]
    )
