"""The lessons' training recipes: every stage that makes a shipped agent, run by one function.

``lesson.train`` (the notebooks), ``python -m course_lib train <lesson>`` (the command line) and
each stage's own command train by :func:`course_lib.lessons.recipe.train_recipe`; these tests
check that the three give the same numbers, that an interrupted recipe resumes exactly, and that
each recipe's stages say what the shipped agents' records say. Short mode (token budgets) unless
a test says otherwise.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch as th

from course_lib.__main__ import build_parser
from course_lib.lessons import LESSONS
from course_lib.lessons.recipe import Stage, stage_dir, train_recipe
from course_lib.pretrained import load_manifest, pretrained_dir
from course_lib.training.checkpoints import NothingToResume, RunExistsError
from course_lib.training.es_rl.algorithm import ESTD3

TWO_STAGES = "quadruped"


def _numbers(outcome) -> dict:
    """What a stage computed: its history's rewards and the agent's actor, as plain numbers."""
    data = outcome.result.to_dict()
    if "generations" in data:  # every number of a generation but its clock time
        history = [{k: v for k, v in g.items() if k != "wall_time_s"} for g in data["generations"]]
    else:
        history = {k: data[k] for k in ("episode_rewards", "critic_losses", "actor_losses", "evaluation_rewards") if k in data}
    actor = th.nn.utils.parameters_to_vector(outcome.agent.actor.parameters()).detach().numpy()
    return {"history": json.dumps(history, sort_keys=True, default=float), "actor": actor, "steps": outcome.result.total_steps}


def _same(a: dict, b: dict, what: str) -> None:
    assert a["steps"] == b["steps"], what
    assert a["history"] == b["history"], f"{what}: the histories differ"
    np.testing.assert_array_equal(a["actor"], b["actor"], err_msg=f"{what}: the actors differ")


@pytest.mark.parametrize("name", list(LESSONS))
def test_each_stage_has_a_command_that_runs_it_alone(name):
    """Every stage's command parses to the options that make that stage (and nothing else)."""
    lesson = LESSONS[name]
    for number, stage in enumerate(lesson.recipe, start=1):
        words = lesson.stage_command(number).split()
        assert words[:3] == ["python", "-m", "course_lib"]
        args = build_parser().parse_args(words[3:])
        assert args.lesson == name and args.original_reward == stage.original_reward
        assert bool(args.init_from) == stage.warm_start
        assert args.until_bar == (stage.until == "bar") and args.confirm == stage.confirm
        assert (args.until_no_falls is not None) == (stage.until == "no_falls")
        if stage.warm_start:  # from the stage before's shipped file
            assert (pretrained_dir().parent / args.init_from).is_file()


@pytest.mark.parametrize("name", [n for n, lesson in LESSONS.items() if lesson.published])
def test_the_shipped_agents_record_names_its_recipe(name):
    """The manifest's command for the shipped agent is its recipe: the last stage's command, and
    for a warm start, the stage before's file (whose record names the first stage's command)."""
    lesson = LESSONS[name]
    entry = load_manifest()[lesson.pretrained]
    last = len(lesson.recipe)
    expected = lesson.stage_command(last).split()
    command = [w for w in entry["command"].split() if w not in ("--publish", "--no-progress")]
    options = build_parser().parse_args(command[3:])
    wanted = build_parser().parse_args(expected[3:])
    for key in ("original_reward", "init_from", "until_bar", "confirm", "seed"):
        assert getattr(options, key) == getattr(wanted, key), f"{name}: {key}"
    if last > 1:
        first = lesson.recipe[0]
        assert entry["warm_start"]["file"] == f"pretrained/{first.shipped}"
        recorded = build_parser().parse_args(entry["warm_start"]["command"].split()[3:])
        assert recorded.original_reward == first.original_reward


def test_a_recipe_refuses_a_run_directory_that_holds_one(tmp_path):
    lesson = LESSONS["watertank"]
    run = tmp_path / "run"
    run.mkdir()
    (run / "state.json").write_text("{}")  # a one-stage recipe's stage is trained in the run directory itself
    with pytest.raises(RunExistsError, match="--resume"):
        train_recipe(lesson, run_dir=run, short=True, progress=False, log=lambda m: None)
    with pytest.raises(NothingToResume, match="without --resume"):
        train_recipe(lesson, run_dir=tmp_path / "empty", resume=True, short=True, progress=False, log=lambda m: None)
    with pytest.raises(ValueError, match="stages 1 to 1"):
        train_recipe(lesson, run_dir=tmp_path / "x", stages=[2], short=True, progress=False)


def test_what_lesson_train_cannot_run_it_refuses_before_anything_is_built(tmp_path, monkeypatch):
    """The command line's refusals are the lesson layer's: ``lesson.train`` raises them (one line,
    naming the options) before a folder or an env is made; ``train`` prints them as its error."""
    from course_lib.lessons.recipe import TrainingRequestError

    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    water, biped = LESSONS["watertank"], LESSONS["biped"]
    run_dir = tmp_path / "run"
    cases = [
        (water, dict(workers=2), "--workers and --ray-address are for the ES-TD3 lessons"),
        (water, dict(stage={"original_reward": True}), "--original-reward is for the legged lessons"),
        (water, dict(stage={"confirm": 3}), "give --until-bar as well"),
        (biped, dict(stage={"until": "bar"}, from_stage=2), "train one stage of your own. Give one or the other"),
        (biped, dict(from_stage=3), r"--from-stage 3: 'biped' has 2 stage\(s\)"),
        (water, dict(init_from=tmp_path / "agent.zip"), "trains from scratch; it takes no init_from"),
        (water, dict(stages=[2]), "stages 1 to 1"),
    ]
    for lesson, options, message in cases:
        with pytest.raises(TrainingRequestError, match=message):
            lesson.train(run_dir=run_dir, short=True, progress=False, log=lambda m: None, **options)
    with pytest.raises(TrainingRequestError, match="no plain-TD3 baseline"):
        water.train_baseline(10, run_dir=run_dir)
    assert not run_dir.exists()


def test_one_stage_of_your_own_is_the_stage_trained_alone(tmp_path):
    """``lesson.train(stage={...})`` (the command line's one-stage options) trains that stage alone,
    in the run directory itself, with the numbers of :func:`train_stage`."""
    from course_lib.lessons.recipe import train_stage

    lesson = LESSONS["watertank"]
    quiet = dict(short=True, progress=False, max_episodes=2, log=lambda m: None)
    mine = lesson.train(seed=1, run_dir=tmp_path / "mine", stage={"until": None}, **quiet)
    assert len(mine.stages) == 1 and mine.stages[0].folder == tmp_path / "mine"
    alone = train_stage(lesson, Stage("custom", "one stage, as the options say"), seed=1, run_dir=tmp_path / "alone", **quiet)
    _same(_numbers(mine.stages[0]), _numbers(alone), "one stage")


def test_a_stage_is_checked_when_it_is_made():
    with pytest.raises(ValueError, match="until must be one of"):
        Stage("x", "y", until="forever")
    with pytest.raises(ValueError, match="until='bar'"):
        Stage("x", "y", confirm=3)


def test_an_interrupted_two_stage_recipe_resumes_exactly(tmp_path, monkeypatch):
    """Stage 2 interrupted after its first generation's checkpoint, the recipe run again with
    ``resume``: stage 1 is loaded (not trained again), stage 2 goes on from its checkpoint, and
    both stages end with the numbers of the same recipe run straight through."""
    lesson = LESSONS[TWO_STAGES]
    quiet = dict(short=True, progress=False, workers=0, log=lambda m: None)
    straight = train_recipe(lesson, run_dir=tmp_path / "straight", **quiet)

    original = ESTD3.run_generation
    calls = {"n": 0}

    def interrupted(self, evaluator):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt("Ctrl-C in generation 2")
        return original(self, evaluator)

    monkeypatch.setattr(ESTD3, "run_generation", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train_recipe(lesson, run_dir=tmp_path / "cut", **quiet)
    monkeypatch.setattr(ESTD3, "run_generation", original)
    said = []
    resumed = train_recipe(lesson, run_dir=tmp_path / "cut", resume=True, **{**quiet, "log": said.append})
    assert resumed.stages[0].loaded and not resumed.stages[1].loaded and resumed.stages[1].resumed
    assert any("resuming from its checkpoint" in line for line in said), said
    for a, b in zip(straight.stages, resumed.stages, strict=True):
        _same(_numbers(a), _numbers(b), f"stage {a.number}")
    again = train_recipe(lesson, run_dir=tmp_path / "cut", resume="auto", **quiet)  # all done: loaded, nothing trained
    assert all(s.loaded for s in again.stages)


@pytest.mark.parametrize("name", [n for n in LESSONS if n != "watertank"])
def test_the_command_line_trains_as_lesson_train_does(tmp_path, name):
    """``python -m course_lib train <lesson>`` (a fresh process) and ``lesson.train`` (the
    notebooks' call, here) give the same numbers in every stage for one seed: the first few hundred
    steps of each, in short mode."""
    lesson = LESSONS[name]
    env = {**os.environ, "COURSE_SHORT": "1", "COURSE_TORCH_THREADS": "1"}
    cli_dir = tmp_path / "cli"
    es = any(s.warm_start for s in lesson.recipe) or lesson.training_kind == "es"
    workers = ["--workers", "0"] if es else []  # the same numbers on any number of workers; none starts fastest
    done = subprocess.run(
        [sys.executable, "-m", "course_lib", "train", name, "--seed", "3", "--run-dir", str(cli_dir), "--no-progress", *workers],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    here = lesson.train(
        seed=3, run_dir=tmp_path / "here", short=True, progress=False, workers=0 if es else None, log=lambda m: None
    )
    from course_lib.lessons.recipe import _load_finished

    for outcome in here.stages:
        folder = stage_dir(cli_dir, outcome.number, outcome.stage, lesson)
        record = json.loads((folder / "stage.json").read_text())
        cli = _load_finished(lesson, folder, outcome.number, outcome.stage, record)
        _same(_numbers(outcome), _numbers(cli), f"{name} stage {outcome.number}")


def test_the_water_tanks_whole_recipe_trains_an_agent_that_meets_its_bar(tmp_path):
    """The water tank's recipe in full (not short mode), as a learner runs it, to the original's
    stop value: the shipped agent's command (seed 0, which reached it at episode 10 on an AMD
    EPYC; seeds 1, 3 and 4 within 60 episodes, seed 2 not within 600: pretrained/README.md)."""
    env = {**os.environ, "COURSE_SHORT": "0", "COURSE_TORCH_THREADS": "1"}
    run_dir = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "course_lib", "train", "watertank", "--seed", "0", "--run-dir", str(run_dir), "--no-progress"],
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout[done.stdout.index('{\n  "bar_passed"') :])
    assert report["bar_passed"] and report["evaluation"]["metrics"]["meets_requirement"], report
