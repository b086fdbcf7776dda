"""Recipe time, side by side: every lesson's training stages on a fixed budget, run by this
checkout and by an earlier commit of the course, alternating, on the same machine.

Each stage runs as its own command (``lesson.stage_command(n)``, the command a learner types for
that stage) with a fixed budget appended (``--max-episodes``: episodes for the SB3 stages,
generations for the evolution strategy's), in a fresh process, once in a checkout of the
baseline commit (``git worktree``, removed afterwards) and once in this one, one after the other,
``--repeats`` times; the table has the fastest wall time of each side and their ratio. The stop
rules stay as the stage has them (a stage whose stop criterion is met inside the budget runs its
bar checks, as the recipe does). Both sides use the config's defaults (worker processes, one
torch thread).

Run it from the repository root::

    python benchmarks/recipes.py --baseline c33be56            # about 10-15 minutes
    python benchmarks/recipes.py --baseline c33be56 --quick    # smoke run, 2-3 minutes
    python benchmarks/recipes.py --lessons water_tank --repeats 3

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
#: generations; about half a minute to two minutes a stage on one core. Each is short of the
#: stage's stop criterion, so both sides do the same work (the water tank's 9 episodes come
#: before its first evaluation, which may stop it); the ES stages' bar checks, asked once their
#: criterion is met, are part of the recipe's time, and so is where a side's numbers differ.
BUDGETS = {
    "ball_balance": (12,),
    "ball_balance_robust": (12,),
    "quadruped": (40, 2),
    "biped": (12, 2),
    "watertank": (9,),
}
QUICK_BUDGETS = {name: tuple(max(1, b // 6) if b > 2 else 1 for b in budgets) for name, budgets in BUDGETS.items()}
SECTION = "## Recipe time, side by side"


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--baseline", required=True, metavar="REV", help="the commit to compare with (any git revision)")
    p.add_argument("--lessons", nargs="+", metavar="NAME", choices=sorted(BUDGETS), help="only these lessons")
    p.add_argument("--repeats", type=int, default=1, help="runs of each stage on each side; the fastest counts (default 1)")
    p.add_argument("--quick", action="store_true", help="a sixth of the budget (a smoke run)")
    p.add_argument("--output", type=pathlib.Path, help="markdown file to write the section into")
    args = p.parse_args(argv)
    if args.repeats < 1:
        p.error("--repeats must be at least 1")
    return args


def stage_argv(lesson, n: int, budget: int, run_dir: pathlib.Path) -> list[str]:
    """Stage ``n``'s own command with the budget and a fresh run directory, as an argv list."""
    words = shlex.split(lesson.stage_command(n))
    assert words[:3] == ["python", "-m", "course_lib"], words
    return [sys.executable, *words[1:], "--max-episodes", str(budget), "--no-progress", "--overwrite", "--run-dir", str(run_dir)]


def time_stage(checkout: pathlib.Path, argv: list[str], log: pathlib.Path) -> float:
    """Wall time (s) of one stage command run in ``checkout`` (its ``course_lib`` first on the path)."""
    env = {**os.environ, "PYTHONPATH": str(checkout), "COURSE_TORCH_THREADS": os.environ.get("COURSE_TORCH_THREADS", "1")}
    start = time.perf_counter()
    with open(log, "w") as out:
        done = subprocess.run(argv, cwd=checkout, env=env, stdout=out, stderr=subprocess.STDOUT)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed in {checkout} (exit {done.returncode}); its output is in {log}.")
    return elapsed


def measure(baseline: pathlib.Path, names, budgets: dict, repeats: int, work: pathlib.Path) -> list[dict]:
    """For each lesson and stage, the fastest wall time of the baseline checkout and of this one."""
    rows = []
    for name in names:
        lesson = LESSONS[name]
        for n, budget in enumerate(budgets[name], start=1):
            times = {"baseline": [], "current": []}
            for r in range(repeats):
                for side, checkout in (("baseline", baseline), ("current", ROOT)):
                    run_dir = work / f"{name}_stage{n}_{side}"
                    t = time_stage(checkout, stage_argv(lesson, n, budget, run_dir), work / f"{name}_stage{n}_{side}_{r}.log")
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
                    "current_s": min(times["current"]),
                }
            )
    return rows


def table(rows: list[dict], rev: str, head: str, repeats: int) -> str:
    """The markdown section: the machine, both commits, one row per stage."""
    lines = [
        SECTION,
        "",
        f"Measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on {cpu_name()} ({os.cpu_count()} logical cores), "
        f"`python benchmarks/recipes.py --baseline {rev}`: baseline `{rev}` against `{head}`, fastest of {repeats} "
        "alternating run(s) of each stage's own command with the budget below.",
        "",
        "| lesson | stage | budget | baseline (s) | this checkout (s) | speed-up |",
        "| :--- | :--- | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        unit = "generations" if r["es"] else "episodes"
        lines.append(
            f"| {r['lesson']} | {r['stage']} ({r['name']}) | {r['budget']} {unit} | {r['baseline_s']:.1f} | "
            f"{r['current_s']:.1f} | **{r['baseline_s'] / r['current_s']:.2f}** |"
        )
    total_b = sum(r["baseline_s"] for r in rows)
    total_c = sum(r["current_s"] for r in rows)
    lines.append(f"| all | | | {total_b:.1f} | {total_c:.1f} | **{total_b / total_c:.2f}** |")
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


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        rev = git("rev-parse", "--short", args.baseline)
    except subprocess.CalledProcessError:
        raise SystemExit(
            f"{args.baseline!r} is not a commit of this repository: give a git revision, e.g. --baseline HEAD~3."
        ) from None
    head = git("rev-parse", "--short", "HEAD") + ("+changes" if git("status", "--porcelain", "--untracked-files=no") else "")
    names = args.lessons or list(BUDGETS)
    budgets = QUICK_BUDGETS if args.quick else BUDGETS
    with tempfile.TemporaryDirectory(prefix="recipes-bench-") as tmp:
        tmp = pathlib.Path(tmp)
        baseline = tmp / "baseline"
        git("worktree", "add", "--detach", str(baseline), rev)
        try:
            rows = measure(baseline, names, budgets, args.repeats, tmp)
        finally:
            git("worktree", "remove", "--force", str(baseline))
    section = table(rows, rev, head, args.repeats)
    print(section)
    if args.output:
        write_section(args.output, section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
