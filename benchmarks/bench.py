"""Speed report of every lesson: environment steps, training steps, gradient updates and recipes.

The command line of the benchmark: for each lesson in :data:`course_lib.lessons.LESSONS` it
measures, in one run, the environment steps per second (beside the raw simulation of the same
model), the training steps per second of the course's agent (beside stock SB3, and at one and two
torch threads) and an ES-TD3 generation; ``benchmarks/measure.py`` says what is measured and how,
``benchmarks/report.py`` how it is written. Then it prints the update table of ``updates.py``
(each lesson's update against a plain PyTorch one and the FLOP limit, its split, and one against
two threads) and the recipe-time comparison of ``recipes.py`` (every stage on a fixed budget, in a
checkout of ``--baseline``, by default :data:`recipes.RECIPE_BASELINE`, and in this one).

It writes its results section into ``benchmarks/README.md`` (or ``--output``), keeping the
sections after ``## Results`` that other scripts wrote there (the update and recipe sections,
written by ``updates.py --output`` and ``recipes.py --output`` with their notes), and prints
everything. Run it from the repository root::

    python benchmarks/bench.py                                # full run, 20-30 minutes
    python benchmarks/bench.py --no-recipes                   # without the recipes, 6-11 minutes
    python benchmarks/bench.py --quick --output bench_quick.md  # smoke run, 3-4 minutes (recipes on a sixth of their budget)
    python benchmarks/bench.py --env-only                      # environment steps only, about a minute

These are reports, not tests: nothing is asserted about the speeds.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

# Short mode cuts the course's training budget to a few hundred steps; a benchmark that sets
# its own budgets must not inherit it (e.g. from a shell that ran the notebook tests).
# (measure.py does the same, for whoever imports it alone.)
os.environ.pop("COURSE_SHORT", None)

import torch  # noqa: E402
from measure import ENV_ONLY, FULL, QUICK, environment_rates, es_timings, log, training_rates  # noqa: E402
from recipes import RECIPE_BASELINE, compare  # noqa: E402
from report import env_only_measured, env_section, full_report, replace_env_section, results_section  # noqa: E402
from updates import FULL as UPDATES_FULL  # noqa: E402
from updates import QUICK as UPDATES_QUICK  # noqa: E402
from updates import measure_lesson  # noqa: E402
from updates import report as update_report  # noqa: E402

from course_lib.lessons import LESSONS  # noqa: E402
from course_lib.lessons.recipe import trained_by_es  # noqa: E402

DEFAULT_OUTPUT = pathlib.Path(__file__).resolve().parent / "README.md"


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--quick", action="store_true", help="fewer steps: a smoke run of under 20 s")
    p.add_argument("--output", type=pathlib.Path, default=DEFAULT_OUTPUT, help=f"report file (default {DEFAULT_OUTPUT})")
    p.add_argument(
        "--env-only",
        action="store_true",
        help="only the environment steps: replace that section (and the introduction) of the report, keep the rest",
    )
    p.add_argument("--lessons", nargs="+", metavar="NAME", help="only these lessons (with --env-only; default: all)")
    p.add_argument(
        "--baseline",
        default=RECIPE_BASELINE,
        metavar="REV",
        help=f"the commit the recipe times are compared with (default {RECIPE_BASELINE})",
    )
    p.add_argument(
        "--threads",
        type=int,
        nargs="+",
        default=[1, 2],
        metavar="N",
        help="torch threads of this checkout's recipe runs, one run per count (default: 1 and 2)",
    )
    p.add_argument("--no-recipes", action="store_true", help="leave out the recipe-time comparison")
    return p.parse_args(argv)


def env_only(args) -> int:
    """``--env-only``: the environment steps of the lessons, written into their section of the report."""
    budget = QUICK if args.quick else ENV_ONLY
    lessons = [LESSONS[name] for name in args.lessons] if args.lessons else list(LESSONS.values())
    start = time.perf_counter()
    results = []
    for lesson in lessons:
        log(f"{lesson.name}: environment steps ...")
        results.append(environment_rates(lesson, budget))
    section = env_section(results, env_only_measured(budget, time.perf_counter() - start))
    old = args.output.read_text() if args.output.is_file() else ""
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(replace_env_section(old, section))
    print(section)
    log(f"wrote the environment section of {args.output}")
    return 0


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.env_only:
        return env_only(args)
    budget = QUICK if args.quick else FULL
    torch.set_num_threads(1)
    start = time.perf_counter()
    env_results, train_results = [], []
    for lesson in LESSONS.values():
        log(f"{lesson.name}: environment steps ...")
        env_results.append(environment_rates(lesson, budget))
        log(f"{lesson.name}: training steps ...")
        if any(not trained_by_es(lesson, stage) for stage in lesson.recipe):  # the ES stages: per generation, below
            train_results.append(training_rates(lesson, budget))
    es_results = es_timings(generations=2 if args.quick else 4, repeats=1 if args.quick else 3)
    section = results_section(env_results, train_results, budget, time.perf_counter() - start, es_results)
    old = args.output.read_text() if args.output.is_file() else ""
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(full_report(section, old))
    print(section)
    log(f"wrote {args.output}")
    update_budget = UPDATES_QUICK if args.quick else UPDATES_FULL
    update_start, updates = time.perf_counter(), []
    for lesson in LESSONS.values():
        log(f"{lesson.name}: gradient updates ...")
        updates.append(measure_lesson(lesson, update_budget))
    print(update_report(updates, update_budget, time.perf_counter() - update_start))
    if not args.no_recipes:
        log(f"recipes: every stage at {args.baseline} and here, alternating ...")
        print(compare(args.baseline, quick=args.quick, threads=args.threads))
    return 0


if __name__ == "__main__":
    sys.exit(main())
