"""The commands of ``python -m course_lib``: ``list``, ``simulate``, ``evaluate``, ``train`` and
``baseline``, each a function of the parsed arguments that returns the exit status. Paths and
addresses are checked before anything is run."""

from __future__ import annotations

import json
import os
import pathlib
import shlex
import sys
import time

from .. import settings
from .agents import _check_agent_file, _lesson, _load_agent
from .messages import _brief, _one_line
from .publish import _publish


def cmd_list(args) -> int:
    from ..lessons import LESSONS

    for lesson in LESSONS.values():
        print(f"{lesson.name:<20} {lesson.algorithm.upper():<7} {lesson.env_id:<34} pretrained: {lesson.pretrained}")
    return 0


def _check_plot_path(text: str) -> None:
    """Exit with one line unless matplotlib can write a figure to ``text`` (checked before the episode runs)."""
    from matplotlib.figure import Figure

    path = pathlib.Path(text)
    formats = Figure().canvas.get_supported_filetypes()
    if path.is_dir():
        raise SystemExit(f"error: --plot {text} is a folder; name the figure's file (e.g. {path / 'episode.png'}).")
    if path.suffix.lstrip(".").lower() not in formats:
        raise SystemExit(
            f"error: --plot {text}: end the file name with .png, .svg or .pdf (matplotlib writes {', '.join(sorted(formats))})."
        )
    folder = path.parent
    if not folder.is_dir():
        raise SystemExit(f"error: --plot {text}: the folder {folder} does not exist; create it first or choose another.")
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise SystemExit(f"error: --plot {text}: cannot write there; choose a file in a folder you can write to.")


def cmd_simulate(args) -> int:
    lesson = _lesson(args.lesson)
    if args.plot:
        _check_plot_path(args.plot)
    agent = _load_agent(lesson, args.agent)
    run = lesson.simulate(agent, seed=args.seed)
    summary = {k: v for k, v in run.items() if isinstance(v, (int, float, bool, dict))}  # scalars and metrics
    print(json.dumps(summary, indent=2, default=float))
    if args.plot:
        fig = lesson.plot_run(run)
        fig.savefig(args.plot, dpi=120, bbox_inches="tight")
        print(f"saved {args.plot}")
    return 0


def cmd_evaluate(args) -> int:
    lesson = _lesson(args.lesson)
    agent = _load_agent(lesson, args.agent)
    episodes = args.episodes if args.episodes is not None else lesson.bar.episodes
    report = lesson.evaluate(agent, episodes=episodes, seed=args.seed)
    print(json.dumps(report, indent=2, default=float))
    print(f"bar: {lesson.bar.description}\n{'PASSED' if report['passed'] else 'FAILED'}")
    return 0 if report["passed"] else 1


def cmd_train(args) -> int:
    from ..lessons.recipe import TrainingRequestError, WarmStartError, default_run_dir

    lesson = _lesson(args.lesson)
    if args.until_bar and args.until_no_falls:
        raise SystemExit("error: --until-bar and --until-no-falls are two stop rules; give one.")
    one_stage = bool(args.original_reward or args.init_from or args.until_bar or args.until_no_falls or args.confirm)
    stage = None
    if one_stage:  # the one stage the options describe (a warm start where --init-from is given)
        until = "bar" if args.until_bar else ("no_falls" if args.until_no_falls else None)
        stage = dict(
            original_reward=args.original_reward, until=until, confirm=args.confirm, check_episodes=args.until_no_falls or 10
        )
    short = settings.short_mode()  # read once, before anything is built
    if args.publish:
        settings.pretrained_dir()  # where the agent goes: a bad folder is refused now, not after training
        if short:
            raise SystemExit("error: --publish is refused in short mode, whose agents are not trained: unset COURSE_SHORT.")
    init = pathlib.Path(args.init_from) if args.init_from else None
    if init is not None:
        if not init.is_file():
            what = "is a folder" if init.is_dir() else "does not exist"
            raise SystemExit(f"error: --init-from {init} {what}: pass an agent file (a .zip saved by the course).")
        _check_agent_file(lesson, init, "--init-from")
    run_dir = pathlib.Path(args.run_dir) if args.run_dir else default_run_dir(lesson, args.seed)
    args.checkpoint_dir = run_dir  # for the message of an interrupted run
    t0 = time.perf_counter()
    try:
        result = lesson.train(
            seed=args.seed,
            run_dir=run_dir,
            stage=stage,
            from_stage=args.from_stage,
            init_from=init,
            resume=args.resume,
            overwrite=args.overwrite,
            max_episodes=args.max_episodes,
            progress=not args.no_progress,
            short=short,
            workers=args.workers,
            ray_address=args.ray_address,
            log=_log,
        )
    except TrainingRequestError as exc:
        raise SystemExit(f"error: {_one_line(exc)}") from None
    except WarmStartError as exc:
        raise SystemExit(
            f"error: --init-from {_brief(exc)}; pass an agent saved with lesson {lesson.name!r}'s network sizes."
        ) from None
    wall = time.perf_counter() - t0
    outcomes = result.stages
    final = outcomes[-1]
    for outcome in outcomes:
        print(f"stage {outcome.number}: {outcome.result.summary()}" if len(outcomes) > 1 else outcome.result.summary())
    print(json.dumps({"bar_passed": final.report["passed"], "evaluation": final.report}, indent=2, default=float))
    if not args.publish:
        return 0
    if not final.passed:
        print(f"error: not publishing {lesson.pretrained}: it does not pass the bar ({lesson.bar.description}).", file=sys.stderr)
        return 1
    _publish(lesson, args, outcomes, wall, recipe_run=not one_stage)
    return 0


def _log(message: str) -> None:
    print(message, flush=True)


def cmd_baseline(args) -> int:
    """Plain TD3 on an ES-TD3 lesson's env, same networks and TD3 settings, for a step budget, on
    the original's reward (:func:`~course_lib.lessons.recipe.train_baseline`)."""
    from ..lessons.recipe import TrainingRequestError

    lesson = _lesson(args.lesson)
    output = pathlib.Path(args.output) if args.output else None
    if output is not None and output.is_dir():
        raise SystemExit(f"error: --output {output} is a folder; name the JSON file to write (e.g. {output / 'td3.json'}).")
    run_dir = pathlib.Path(args.run_dir or f"runs/{lesson.name}_td3_baseline_seed{args.seed}")
    if run_dir.exists() and not run_dir.is_dir():
        raise SystemExit(f"error: --run-dir {run_dir} is a file; name a folder for the checkpoints.")
    args.checkpoint_dir = run_dir  # for the message of an interrupted run
    try:
        result, _, saved_in = lesson.train_baseline(
            args.steps,
            seed=args.seed,
            run_dir=run_dir,
            resume=args.resume,
            overwrite=args.overwrite,
            progress=not args.no_progress,
            command="python -m course_lib " + " ".join(shlex.quote(a) for a in args.argv),
        )
    except TrainingRequestError as exc:
        raise SystemExit(f"error: {_one_line(exc)}") from None
    path = saved_in / "final.result.json"
    if output is not None:
        path = result.save(output)
    print(result.summary())
    print(f"history written to {path}")
    return 0
