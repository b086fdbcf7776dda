"""Recipe time, side by side: every lesson's training stages on a fixed budget, run by this
checkout and by an earlier commit of the course, alternating, on the same machine.

Each stage runs as its own command (``lesson.stage_command(n)``, the command a learner types for
that stage) with a fixed budget appended (``--max-episodes``: episodes for the SB3 stages,
generations for the evolution strategy's), in a fresh process, once in a checkout of the
baseline commit (``git worktree``, removed afterwards) and once in this one, one after the other,
``--repeats`` times; the table has the fastest wall time of each side and their ratio. The stop
rules stay as the stage has them (a stage whose stop criterion is met inside the budget runs its
bar checks, as the recipe does). Both sides use the config's defaults (worker processes) at one
torch thread, unless ``--threads N ...`` runs this checkout's commands at each ``N``: two threads change the
last digits of some lessons' updates (``updates.py``'s thread table says which), so a stage's
numbers, and where it stops, may differ between the sides.

Run it from the repository root::

    python benchmarks/recipes.py --baseline c33be56            # about 10-15 minutes
    python benchmarks/recipes.py --baseline c33be56 --threads 1 2   # this checkout at one and two threads
    python benchmarks/recipes.py --baseline c33be56 --quick    # smoke run, 2-3 minutes
    python benchmarks/recipes.py --baseline c33be56 --lessons watertank --repeats 3

It prints the table and, with ``--output``, writes it into that markdown file under
``## Recipe time, side by side`` (replacing that section). A report, not a test: nothing is
asserted about the speeds.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import platform
import shlex
import subprocess
import sys
import tempfile
import time

os.environ.pop("COURSE_SHORT", None)  # a fixed budget of the full recipe, not short mode's

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from course_lib.lessons import LESSONS  # noqa: E402
from course_lib.lessons.recipe import trained_by_es  # noqa: E402

#: The budget of each lesson's stages (``--max-episodes``): SB3 stages in episodes, ES stages in
#: generations; half a minute to two and a half minutes a stage on one core, so that the SB3
#: stages spend most of it in gradient updates (thousands of them) and the ES stages make two
#: generations, the second of which overlaps evaluation and learning. Each is short of the
#: stage's stop criterion, so both sides do the same work where their numbers agree (the water
#: tank's 9 episodes come before its first evaluation, which may stop it); the ES stages' bar
#: checks, asked once their criterion is met, are part of the recipe's time, and so is where a
#: side's numbers differ.
BUDGETS = {
    "ball_balance": (40,),
    "ball_balance_robust": (40,),
    "quadruped": (300, 2),
    "biped": (12, 2),
    "watertank": (9,),
}
QUICK_BUDGETS = {name: tuple(max(1, b // 6) if b > 2 else 1 for b in budgets) for name, budgets in BUDGETS.items()}
SECTION = "## Recipe time, side by side"
#: The course before the training-speed work (its ES loop evaluating, then learning; the
#: gradient threshold one tensor at a time): ``bench.py``'s default baseline.
RECIPE_BASELINE = "c33be56"


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--baseline", required=True, metavar="REV", help="the commit to compare with (any git revision)")
    p.add_argument("--lessons", nargs="+", metavar="NAME", choices=sorted(BUDGETS), help="only these lessons")
    p.add_argument("--repeats", type=int, default=1, help="runs of each stage on each side; the fastest counts (default 1)")
    p.add_argument("--quick", action="store_true", help="a sixth of the budget (a smoke run)")
    p.add_argument("--output", type=pathlib.Path, help="markdown file to write the section into")
    p.add_argument(
        "--threads",
        type=int,
        nargs="+",
        default=[1],
        metavar="N",
        help="torch threads of this checkout's runs, one run per count (the stage commands' --threads; default 1); "
        "the baseline runs at 1",
    )
    args = p.parse_args(argv)
    if args.repeats < 1:
        p.error("--repeats must be at least 1")
    if min(args.threads) < 1:
        p.error("--threads must be at least 1")
    return args


def stage_argv(lesson, n: int, budget: int, run_dir: pathlib.Path, threads: int = 1) -> list[str]:
    """Stage ``n``'s own command with the budget, a fresh run directory and ``--threads``, as an argv list."""
    words = shlex.split(lesson.stage_command(n))
    assert words[:3] == ["python", "-m", "course_lib"], words
    budget_words = ["--max-episodes", str(budget), "--no-progress", "--overwrite", "--run-dir", str(run_dir)]
    return [sys.executable, *words[1:], *budget_words, "--threads", str(threads)]


def time_stage(checkout: pathlib.Path, argv: list[str], log: pathlib.Path) -> float:
    """Wall time (s) of one stage command run in ``checkout`` (its ``course_lib`` first on the path)."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    start = time.perf_counter()
    with open(log, "w") as out:
        done = subprocess.run(argv, cwd=checkout, env=env, stdout=out, stderr=subprocess.STDOUT)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed in {checkout} (exit {done.returncode}); its output is in {log}.")
    return elapsed


def measure(baseline: pathlib.Path, names, budgets: dict, repeats: int, work: pathlib.Path, threads=(1,)) -> list[dict]:
    """For each lesson and stage, the fastest wall time of the baseline checkout (one torch
    thread) and of this one at each of ``threads`` (``current_s``: ``{threads: seconds}``)."""
    rows = []
    sides = [("baseline", baseline, 1), *((f"current_{t}", ROOT, t) for t in threads)]
    for name in names:
        lesson = LESSONS[name]
        for n, budget in enumerate(budgets[name], start=1):
            times: dict[str, list[float]] = {side: [] for side, _, _ in sides}
            for r in range(repeats):
                for side, checkout, side_threads in sides:
                    run_dir = work / f"{name}_stage{n}_{side}"
                    argv = stage_argv(lesson, n, budget, run_dir, side_threads)
                    t = time_stage(checkout, argv, work / f"{name}_stage{n}_{side}_{r}.log")
                    times[side].append(t)
                    print(f"{name} stage {n} ({budget}) {side}: {t:.1f} s", flush=True)
            rows.append(
                {
                    "lesson": name,
                    "stage": n,
                    "name": lesson.recipe[n - 1].name,
                    "budget": budget,
                    "es": trained_by_es(lesson, lesson.recipe[n - 1]),
                    "baseline_s": min(times["baseline"]),
                    "current_s": {t: min(times[f"current_{t}"]) for t in threads},
                }
            )
    return rows


def _threads_words(t: int) -> str:
    return f"{t} thread{'s' if t != 1 else ''}"


def table(rows: list[dict], rev: str, head: str, repeats: int, threads=(1,)) -> str:
    """The markdown section: the machine, both commits, one row per stage, a pair of columns
    (seconds, speed-up) per thread count of this checkout."""
    option = "" if tuple(threads) == (1,) else " --threads " + " ".join(str(t) for t in threads)
    counts = ", ".join(_threads_words(t) for t in threads)
    lines = [
        SECTION,
        "",
        f"Measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on {cpu_name()} ({os.cpu_count()} logical cores), "
        f"`python benchmarks/recipes.py --baseline {rev}{option}`: baseline `{rev}` (1 torch thread) against `{head}` "
        f"({counts}), fastest of {repeats} alternating run(s) of each stage's own command with the budget below.",
        "",
        "| lesson | stage | budget | baseline (s) | "
        + " | ".join(f"this checkout, {_threads_words(t)} (s) | speed-up" for t in threads)
        + " |",
        "| :--- | :--- | ---: | ---: | " + " | ".join("---: | ---:" for _ in threads) + " |",
    ]
    for r in rows:
        unit = "generations" if r["es"] else "episodes"
        cells = [f"{r['current_s'][t]:.1f} | **{r['baseline_s'] / r['current_s'][t]:.2f}**" for t in threads]
        lines.append(
            f"| {r['lesson']} | {r['stage']} ({r['name']}) | {r['budget']} {unit} | {r['baseline_s']:.1f} | "
            + " | ".join(cells)
            + " |"
        )
    total_b = sum(r["baseline_s"] for r in rows)
    totals = [sum(r["current_s"][t] for r in rows) for t in threads]
    lines.append(f"| all | | | {total_b:.1f} | " + " | ".join(f"{c:.1f} | **{total_b / c:.2f}**" for c in totals) + " |")
    return "\n".join(lines) + "\n"


def cpu_name() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def write_section(path: pathlib.Path, section: str) -> None:
    """Replace (or append) the section in ``path``, up to the next ``## `` heading."""
    text = path.read_text() if path.exists() else ""
    if SECTION in text:
        before, rest = text.split(SECTION, 1)
        after = rest.split("\n## ", 1)
        text = before + section + ("\n## " + after[1] if len(after) > 1 else "")
    else:
        text = text.rstrip("\n") + "\n\n" + section
    path.write_text(text)


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, check=True, capture_output=True, text=True).stdout.strip()


def compare(baseline: str, names=None, quick: bool = False, repeats: int = 1, threads=(1,)) -> str:
    """The section: every stage of ``names`` (default: all) in a checkout of ``baseline`` (a git
    revision) and in this one, alternating; ``SystemExit`` with a line for a revision that is not
    a commit of this repository."""
    try:
        rev = git("rev-parse", "--short", baseline)
    except subprocess.CalledProcessError:
        message = f"{baseline!r} is not a commit of this repository: give a git revision, e.g. --baseline HEAD~3."
        raise SystemExit(message) from None
    head = git("rev-parse", "--short", "HEAD") + ("+changes" if git("status", "--porcelain", "--untracked-files=no") else "")
    budgets = QUICK_BUDGETS if quick else BUDGETS
    with tempfile.TemporaryDirectory(prefix="recipes-bench-") as tmp:
        tmp = pathlib.Path(tmp)
        checkout = tmp / "baseline"
        git("worktree", "add", "--detach", str(checkout), rev)
        try:
            rows = measure(checkout, names or list(BUDGETS), budgets, repeats, tmp, threads)
        finally:
            git("worktree", "remove", "--force", str(checkout))
    return table(rows, rev, head, repeats, threads)


def main(argv=None) -> int:
    args = parse_args(argv)
    section = compare(args.baseline, args.lessons, args.quick, args.repeats, args.threads)
    print(section)
    if args.output:
        write_section(args.output, section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
