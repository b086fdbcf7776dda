"""benchmarks/report.py renders the speed report from hand-made results of benchmarks/measure.py:
every table has its columns and one row per result, the results section its headings in order,
and a rewrite keeps the sections other scripts wrote after ``## Results``. Nothing is measured."""

import importlib.util
import os
import pathlib
import sys

BENCHMARKS = pathlib.Path(__file__).resolve().parents[1] / "benchmarks"


def _load(name: str):
    """``benchmarks/<name>.py`` as module ``name`` (report.py imports its sibling ``measure``)."""
    if name in sys.modules and getattr(sys.modules[name], "__file__", None) == str(BENCHMARKS / f"{name}.py"):
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up by name
    sys.path.insert(0, str(BENCHMARKS))  # its sibling modules (measure_env, ...), as when run as a script
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(BENCHMARKS))
    return module


_short = os.environ.get("COURSE_SHORT")
measure = _load("measure")  # pops COURSE_SHORT: give it back to the rest of the session
report = _load("report")
if _short is not None:
    os.environ["COURSE_SHORT"] = _short

ENV = [
    measure.EnvResult("ball_balance", "course_lib/KinovaBallBalance-v0", 2000, 41, 8000.0, 9000.0, 12000.0, "`mj_step`"),
    measure.EnvResult("watertank", "course_lib/WaterTank-v0", 2000, 21, 20000.0, 25000.0, None, "no raw reference known"),
]
TRAIN = [
    measure.TrainResult("ball_balance", "sac", 300, 200.0, 400.0, 260.0, 70_000, 5_000, {"batch_size": 256, "ent_coef": "auto"}),
]
ES = [measure.ESResult("Pendulum-v1", 5000, 1.5, 0.6, 0.4)]


def _table(text: str, first_header: str) -> list[list[str]]:
    """The rows (header first, alignment row left out) of the markdown table whose header starts so."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"| {first_header} |"))
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip("|").split("|")])
    return [rows[0], *rows[2:]]


def test_env_table_has_a_row_per_result_and_dashes_without_raw_reference():
    header, *rows = _table(report.env_table(ENV), "lesson")
    assert len(header) == 10 and header[-1] == "raw reference"
    assert [len(row) for row in rows] == [10, 10]
    assert rows[0][:2] == ["ball_balance", "`course_lib/KinovaBallBalance-v0`"]
    assert rows[0][2:7] == ["2,000 (41)", "8,000", "9,000", "12,000", "**0.67**"]
    assert rows[1][5:8] == ["—", "**—**", "—"]  # no raw rate: no ratios
    assert rows[1][8].startswith("— / — / ")


def test_training_thread_and_es_tables():
    header, row = _table(report.train_table(TRAIN), "lesson")
    assert len(header) == len(row) == 7 and row[1:6] == ["SAC", "300", "200", "400", "0.50"] and row[6] == "70,000 / 5,000"
    header, row = _table(report.thread_table(TRAIN), "lesson")
    assert len(header) == len(row) == 5 and row[-1] == "1.30"
    header, row = _table(report.es_table(ES), "env id")
    assert header[-1] == "speed-up" and row == ["`Pendulum-v1`", "5,000", "1.50", "0.600", "0.400", "1.50"]
    assert report.settings_lines(TRAIN) == "- ball_balance: `batch_size=256`, `ent_coef='auto'`"


def test_results_section_has_every_heading_in_order():
    section = report.results_section(ENV, TRAIN, measure.QUICK, 12.0, ES)
    headings = [line for line in section.splitlines() if line.startswith("#")]
    assert headings[0] == "## Results" and headings[1] == report.ENV_HEADING
    assert [h.split(" (")[0] for h in headings[2:]] == ["### Training steps per second", "### Torch threads", "### ES-TD3"]
    assert "quick run of 12 s" in section and "`Pendulum-v1`" in section


def test_rewrites_keep_the_later_sections():
    later = "## Where an update's time goes\n\nkept\n"
    old = report.full_report(report.results_section(ENV, TRAIN, measure.QUICK, 1.0, ES)) + "\n" + later
    new = report.full_report(report.results_section(ENV[:1], TRAIN, measure.FULL, 2.0, ES), old)
    assert new.startswith(report.INTRO) and new.endswith(later) and new.count("## Results") == 1
    env_only = report.replace_env_section(old, report.env_section(ENV[1:], "Measured by hand."))
    assert env_only.endswith(later) and "Measured by hand." in env_only and "ball_balance | `course_lib" not in env_only
    assert "### Torch threads (course agent)" in env_only  # the other sections stay


def test_the_es_timings_take_each_lesson_s_es_stage_as_it_trains():
    """The ES cases are the lessons' ES stages with their own algorithm and config (the quadruped's
    warm start: DDPG, the warm start's rates and search), then the Pendulum demonstration."""
    from course_lib.lessons import LESSONS
    from course_lib.lessons.recipe import stage_config

    cases = {case.env.env_id: case for case in measure.es_cases()}
    assert list(cases)[-1] == "Pendulum-v1"
    biped, quadruped = cases["course_lib/BipedWalk-v0"], cases["course_lib/QuadrupedWalk-v0"]
    assert (biped.algorithm, quadruped.algorithm) == ("td3", "ddpg")
    warm = next(s for s in LESSONS["quadruped"].recipe if s.warm_start)
    assert quadruped.config == stage_config(LESSONS["quadruped"], warm)
    assert quadruped.config["agent"]["actor_learning_rate"] == quadruped.config["warm_start"]["agent"]["actor_learning_rate"]
    assert quadruped.max_steps == LESSONS["quadruped"].max_episode_steps and "es" in biped.config
