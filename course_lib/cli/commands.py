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
    from ..lessons.recipe import Stage, WarmStartError, train_recipe, train_stage, trained_by_es

    lesson = _lesson(args.lesson)
    one_stage = bool(args.original_reward or args.init_from or args.until_bar or args.until_no_falls)
    recipe = lesson.recipe
    if one_stage and args.from_stage:
        raise SystemExit(
            "error: --from-stage runs the lesson's recipe from that stage; --original-reward, --init-from, --until-bar and "
            "--until-no-falls train one stage of your own. Give one or the other."
        )
    if args.from_stage and args.from_stage > len(recipe):
        raise SystemExit(f"error: --from-stage {args.from_stage}: {lesson.name!r} has {len(recipe)} stage(s) (see `list`).")
    if args.confirm and not args.until_bar:
        raise SystemExit("error: --confirm N adds resets to --until-bar's check; give --until-bar as well.")
    if args.until_bar and args.until_no_falls:
        raise SystemExit("error: --until-bar and --until-no-falls are two stop rules; give one.")
    if args.original_reward and lesson.original_reward is None:
        raise SystemExit(f"error: --original-reward is for the legged lessons; {lesson.name!r} has the original's reward.")
    custom = Stage(  # the one stage the options describe, where they describe one
        "custom",
        "one stage, as the options say",
        original_reward=args.original_reward,
        warm_start=args.init_from is not None,
        until="bar" if args.until_bar else ("no_falls" if args.until_no_falls else None),
        confirm=args.confirm,
        check_episodes=args.until_no_falls or 10,
    )
    stages = (custom,) if one_stage else recipe[(args.from_stage or 1) - 1 :]
    config = lesson.load_config()
    es_somewhere = any(trained_by_es(lesson, s, config) for s in stages)
    if (args.workers is not None or args.ray_address) and not es_somewhere:
        raise SystemExit(
            f"error: --workers and --ray-address are for the ES-TD3 lessons (and for warm starts that the config trains by "
            f"the ES-RL loop); {lesson.name!r} trains one agent on one env here."
        )
    short = settings.short_mode()  # read once, before anything is built
    if args.publish:
        settings.pretrained_dir()  # where the agent goes: a bad folder is refused now, not after training
        if short:
            raise SystemExit("error: --publish is refused in short mode, whose agents are not trained: unset COURSE_SHORT.")
    ray_address, named_by = args.ray_address, "--ray-address"
    if ray_address is None and es_somewhere:  # $RAY_ADDRESS is the option's default
        ray_address, named_by = settings.ray_address(), f"${settings.RAY_ADDRESS_VARIABLE}"
    if ray_address:
        _check_ray_address(ray_address, named_by)
    init = None
    if args.init_from:
        init = pathlib.Path(args.init_from)
        if not init.is_file():
            what = "is a folder" if init.is_dir() else "does not exist"
            raise SystemExit(f"error: --init-from {init} {what}: pass an agent file (a .zip saved by the course).")
        _check_agent_file(lesson, init, "--init-from")
    run_dir = pathlib.Path(args.run_dir or f"runs/{lesson.pretrained}_seed{args.seed}")
    args.checkpoint_dir = run_dir  # for the message of an interrupted run
    loop = dict(progress=not args.no_progress, short=short, workers=args.workers, ray_address=ray_address, log=_log)
    t0 = time.perf_counter()
    if one_stage:
        try:
            outcome = train_stage(
                lesson,
                custom,
                seed=args.seed,
                run_dir=run_dir,
                init_from=init,
                resume=args.resume,
                overwrite=args.overwrite,
                max_episodes=args.max_episodes,
                **loop,
            )
        except WarmStartError as exc:
            raise SystemExit(
                f"error: --init-from {_brief(exc)}; pass an agent saved with lesson {lesson.name!r}'s network sizes."
            ) from None
        outcomes = [outcome]
    else:
        numbers = range(args.from_stage or 1, len(recipe) + 1)
        if init is not None and not recipe[numbers[0] - 1].warm_start:
            raise SystemExit(f"error: stage {numbers[0]} of {lesson.name!r} trains from scratch; it takes no --init-from.")
        result = train_recipe(
            lesson,
            seed=args.seed,
            run_dir=run_dir,
            stages=numbers,
            init_from=init,
            resume=args.resume,
            overwrite=args.overwrite,
            max_episodes=args.max_episodes,
            **loop,
        )
        outcomes = result.stages
    wall = time.perf_counter() - t0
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
    the original's reward: that of the ES-TD3 run it is compared with (the recipe's first stage)."""
    from ..agents.builders import build_agent
    from ..training import train
    from ..training.checkpoints import save_final

    lesson = _lesson(args.lesson)
    if lesson.baseline is None:
        raise SystemExit(f"error: lesson {lesson.name!r} has no plain-TD3 baseline (only the ES-TD3 lessons do).")
    output = pathlib.Path(args.output) if args.output else None
    if output is not None and output.is_dir():
        raise SystemExit(f"error: --output {output} is a folder; name the JSON file to write (e.g. {output / 'td3.json'}).")
    run_dir = pathlib.Path(args.run_dir or f"runs/{lesson.name}_td3_baseline_seed{args.seed}")
    if run_dir.exists() and not run_dir.is_dir():
        raise SystemExit(f"error: --run-dir {run_dir} is a file; name a folder for the checkpoints.")
    config, options = lesson.baseline(args.steps)
    env = lesson.make_env(**(lesson.original_reward or {}))  # the reward of the ES-TD3 run it is set beside (stage 1)
    agent = build_agent("td3", env, config=config, seed=args.seed)
    args.checkpoint_dir = run_dir  # for the message of an interrupted run
    result = train(
        agent,
        options=options,
        checkpoint_dir=run_dir,
        resume=args.resume,
        overwrite=args.overwrite,
        expect_seed=args.seed,
        progress_bar=not args.no_progress,
    )
    result.info["command"] = "python -m course_lib " + " ".join(shlex.quote(a) for a in args.argv)
    saved_in = save_final(agent, result, run_dir)
    path = saved_in / "final.result.json"
    if output is not None:
        path = result.save(output)
    print(result.summary())
    print(f"history written to {path}")
    return 0


def _check_ray_address(address: str, named_by: str = "--ray-address") -> None:
    """Exit with one line, within seconds, unless Ray is installed and ``address`` answers;
    ``named_by``: the option or the variable that named it, as the messages say."""
    import importlib.util

    if importlib.util.find_spec("ray") is None:
        leave_out = f"unset {named_by[1:]}" if named_by.startswith("$") else f"leave {named_by} out"
        raise SystemExit(
            f"error: {named_by} names a Ray cluster, which needs Ray, an optional dependency: `pip install ray`, or "
            f"{leave_out} (--workers N evaluates on this machine's cores)."
        )
    from ..training.es_rl.workers import check_ray_address

    try:
        check_ray_address(address, named_by=named_by)
    except (ConnectionError, ValueError) as exc:
        raise SystemExit(f"error: {_one_line(exc)}") from None
