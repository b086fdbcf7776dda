"""A lesson's training recipe: every stage that makes its shipped agent, in order.

A :class:`Stage` (:mod:`course_lib.lessons.stages`, the recipe as data, its names importable
here too) says what one training run does: on which reward, from which agent, until when.
:func:`train_stage` runs one stage (the CLI's ``train`` with explicit options is one
stage); :func:`train_recipe` runs a lesson's stages in order, each in its own folder of the run
directory, each started from the agent the stage before it saved, and resumes an interrupted
recipe where it stopped: a finished stage is loaded, the interrupted one goes on from its last
checkpoint (exactly: the golden resume tests), the rest run. ``lesson.train(...)`` and
``python -m course_lib train <lesson>`` both call :func:`train_recipe`, so a notebook, the
command line and the tests train by one recipe; the command line's one-stage options are its
``stage=`` keywords (:func:`custom_stage`), ``--from-stage`` its ``from_stage``, and what it
refuses (``workers`` for a lesson without an ES stage, a malformed or unreachable Ray address,
options that contradict each other) it refuses here, as a :class:`TrainingRequestError`.
:func:`train_baseline` trains an ES-TD3 lesson's plain-TD3 baseline (``python -m course_lib
baseline`` and the biped notebook's ``td3_baseline``).
"""

from __future__ import annotations

import json
import pathlib
import time
from collections.abc import Callable, Sequence

from .stages import (
    RecipeResult,
    Stage,
    StageOutcome,
    TrainingRequestError,
    WarmStartError,
    custom_stage,
    default_run_dir,
    stage_command,
    stage_dir,
)

__all__ = [
    "CONFIRM_SEED",
    "RecipeResult",
    "Stage",
    "StageOutcome",
    "TrainingRequestError",
    "WarmStartError",
    "bar_report",
    "custom_stage",
    "default_run_dir",
    "stage_command",
    "stage_config",
    "stage_dir",
    "train_baseline",
    "train_recipe",
    "train_stage",
]

#: First reset seed of the extra resets that ``confirm`` adds to a bar check: clear of the check's
#: own (0, 1, ...), of the training evaluator's (10000, ...) and of the tests' (900000, ...), so
#: that an agent is not chosen on the episodes it is later judged on.
CONFIRM_SEED = 500_000
#: A finished stage's record in its folder (seed, what it started from, what it reached).
STAGE_RECORD = "stage.json"


def _check_ray_address(address: str, named_by: str) -> None:
    """Refuse, within seconds, unless Ray is installed and ``address`` answers (``named_by``: the
    option or the variable that named it, as the messages say); a cluster that does not answer is
    Ray's ``ConnectionError``."""
    import importlib.util

    if importlib.util.find_spec("ray") is None:
        leave_out = f"unset {named_by[1:]}" if named_by.startswith("$") else f"leave {named_by} out"
        raise TrainingRequestError(
            f"{named_by} names a Ray cluster, which needs Ray, an optional dependency: `pip install ray`, or "
            f"{leave_out} (--workers N evaluates on this machine's cores)."
        )
    from ..training.es_rl.workers import check_ray_address

    try:
        check_ray_address(address, named_by=named_by)
    except ValueError as exc:  # not HOST:PORT
        raise TrainingRequestError(str(exc)) from None


def _es_backend(lesson, stages: Sequence[Stage], workers: int | None, ray_address: str | None) -> str | None:
    """The Ray address the ES stages among ``stages`` evaluate on (``ray_address``, else
    ``$RAY_ADDRESS``, checked; ``None``: this machine), refusing ``workers`` and ``ray_address``
    where no stage trains by the ES loop."""
    from .. import settings

    config = lesson.load_config()
    es_somewhere = any(trained_by_es(lesson, s, config) for s in stages)
    if (workers is not None or ray_address) and not es_somewhere:
        raise TrainingRequestError(
            f"--workers and --ray-address are for the ES-TD3 lessons (and for warm starts that the config trains by "
            f"the ES-RL loop); {lesson.name!r} trains one agent on one env here."
        )
    named_by = "--ray-address"
    if ray_address is None and es_somewhere:  # $RAY_ADDRESS is the option's default
        ray_address, named_by = settings.ray_address(), f"${settings.RAY_ADDRESS_VARIABLE}"
    if ray_address:
        _check_ray_address(ray_address, named_by)
    return ray_address


#: Resets of the bar check after a short-mode stage (a token budget's agent: a hint, not a verdict).
SHORT_BAR_EPISODES = 3


def bar_report(lesson, model, confirm: int = 0, early: bool = False, episodes: int | None = None) -> dict:
    """The lesson's bar on its own resets (seed 0; the tests draw others; ``episodes`` of them,
    default the bar's) and, where it passes and ``confirm`` is given, again on ``confirm`` fresh
    resets (seeds from :data:`CONFIRM_SEED`)."""
    report = lesson.evaluate(model, episodes=episodes, seed=0, stop_early=early)
    if report["passed"] and confirm:
        extra = lesson.evaluate(model, episodes=confirm, seed=CONFIRM_SEED, stop_early=early)
        report = {**report, "passed": extra["passed"], "confirmation": extra}
    return report


def _no_falls_report(lesson, model, episodes: int) -> dict:
    """Greedy episodes on resets ``0 .. episodes - 1``, stopped at the first fall: ``passed`` when none falls."""
    env = lesson.make_env()
    try:
        runs = lesson.runs(model, env, episodes, 0, max_falls=0)
    finally:
        env.close()
    falls = sum(bool(run["fell"]) for run in runs)
    return {"passed": falls == 0, "episodes": len(runs), "falls": falls, "steps": sum(run["steps"] for run in runs)}


def _stop_condition(lesson, stage: Stage, folder: pathlib.Path, log: Callable[[str], None]):
    """The stage's check, asked once the stop criterion is met (``None`` where it stops there):
    every agent asked about is saved under ``checks/`` to compare later."""
    if stage.until is None:
        return None
    checks = folder / "checks"

    def stop_condition(model):
        if stage.until == "bar":
            report = bar_report(lesson, model, stage.confirm, early=True)
        else:
            report = _no_falls_report(lesson, model, stage.check_episodes)
        checks.mkdir(parents=True, exist_ok=True)
        model.save(checks / f"step{model.num_timesteps}.zip")
        brief = {k: report.get(k) for k in ("passed", "episodes", "falls", "mean_return", "best_return", "min_travel_m")}
        brief = {k: v for k, v in brief.items() if v is not None}
        if "noisy" in report:
            brief["noisy_falls"] = report["noisy"]["falls"]
        if "confirmation" in report:
            brief["confirmation_falls"] = report["confirmation"]["falls"]
        log(f"stop criterion met at {model.num_timesteps} steps; check: {json.dumps(brief, default=float)}")
        return report["passed"], report

    return stop_condition


def train_stage(
    lesson,
    stage: Stage,
    *,
    seed: int = 0,
    run_dir,
    init_from=None,
    resume: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    short: bool | None = None,
    workers: int | None = None,
    ray_address: str | None = None,
    max_episodes: int | None = None,
    log: Callable[[str], None] = print,
    number: int = 1,
) -> StageOutcome:
    """Train one stage of ``lesson`` into ``run_dir`` and check the bar; returns its outcome.

    ``init_from`` (a saved agent of the lesson) is required for a ``warm_start`` stage and refused
    otherwise. ``resume`` continues the checkpoint in ``run_dir``; a new stage refuses a folder
    that holds a run unless ``overwrite``. ``workers``/``ray_address``: where the ES loop
    evaluates its population (the results are the same for any). ``max_episodes`` overrides the
    config's maximum episodes (generations for the ES loop). The agent and its history are saved
    as ``final.zip`` / ``final.result.json`` (:func:`~course_lib.training.checkpoints.save_final`).
    """
    from ..agents.builders import agent_algorithm, build_agent
    from ..training import ESTrainingOptions, Evaluator, TrainingOptions, build_es_agent, train, train_es
    from ..training.checkpoints import save_final

    if stage.warm_start != (init_from is not None):
        need = "needs the agent it starts from (init_from)" if stage.warm_start else "starts from scratch: give no init_from"
        raise ValueError(f"Stage {stage.name!r} of {lesson.name!r} {need}.")
    if stage.original_reward and lesson.original_reward is None:
        raise ValueError(f"Stage {stage.name!r}: {lesson.name!r} has the original's reward; it has no original_reward keywords.")
    folder = pathlib.Path(run_dir)
    config = stage_config(lesson, stage)
    es_loop = trained_by_es(lesson, stage, config)
    reward = dict(lesson.original_reward) if stage.original_reward else {}
    build = build_es_agent if es_loop else build_agent  # the ES loop's agent is an ESTD3 (TD3's or DDPG's)
    agent = build(agent_algorithm(lesson.algorithm), lesson.make_env(**reward), config=config, seed=seed)
    if stage.warm_start:  # every network from the saved agent, the rest as configured
        try:
            agent.set_parameters(str(init_from), exact_match=True, device="cpu")
        except Exception as exc:  # SB3 raises several kinds for a wrong or broken file
            raise WarmStartError(f"{init_from}: its networks are not {lesson.name!r}'s ({exc})") from None
    stop_condition = _stop_condition(lesson, stage, folder, log)
    t0 = time.perf_counter()
    common = dict(
        checkpoint_dir=folder, resume=resume, overwrite=overwrite, expect_seed=seed, stop_condition=stop_condition, short=short
    )
    if es_loop:
        es = {**config["es"], "seed": seed, "progress_bar": progress, "verbose": 0 if progress else 1}
        if max_episodes is not None:
            es["max_generations"] = max_episodes
        if ray_address:
            es.update(parallel_backend="ray", ray_address=ray_address)
            if workers is not None:
                es["num_workers"] = max(1, workers)
        elif workers is not None:
            es.update(parallel_backend="processes" if workers > 0 else "none", num_workers=max(1, workers))
        # every ES worker's env is the agent's: lesson.make_env(**reward), as a factory the workers can unpickle
        result = train_es(agent, lesson.env_maker(**reward), ESTrainingOptions.from_dict(es), **common)
    else:
        if max_episodes is not None:
            config["training"]["max_episodes"] = max_episodes
        evaluator = Evaluator.from_dict(config["evaluator"]) if config.get("evaluator") else None
        options = TrainingOptions.from_dict(config["training"])
        result = train(agent, options=options, evaluator=evaluator, progress_bar=progress, **common)
    wall = time.perf_counter() - t0
    saved_in = save_final(agent, result, folder)  # elsewhere, with a warning, where the folder cannot be written
    from ..training.sb3_loop import resolve_short

    quick = resolve_short(short)  # a token budget's agent: the bar on a few resets, as a hint
    episodes = min(SHORT_BAR_EPISODES, lesson.bar.episodes) if quick else None
    report = bar_report(lesson, agent, 0 if quick or stage.until != "bar" else stage.confirm, episodes=episodes)
    return StageOutcome(
        number, stage, agent, result, report, saved_in, wall, str(init_from) if init_from else None, resumed=resume
    )


def stage_config(lesson, stage: Stage) -> dict:
    """The config block that ``stage`` of ``lesson`` trains with (a copy): the lesson's
    (:meth:`~course_lib.lessons.record.Lesson.load_config`) and, for a warm start, the config's
    ``warm_start.agent`` options (slower learning rates, say) over its ``agent`` options and its
    ``warm_start_es`` options over its ``es`` options."""
    config = lesson.load_config()
    if stage.warm_start:
        config["agent"] = {**config.get("agent", {}), **config.get("warm_start", {}).get("agent", {})}
        if "es" in config or "warm_start_es" in config:
            config["es"] = {**config.get("es", {}), **config.get("warm_start_es", {})}
    return config


def trained_by_es(lesson, stage: Stage, config: dict | None = None) -> bool:
    """Does ``stage`` train by the evolution-strategy loop? For an ES lesson, and for a warm start
    whose config says ``warm_start: {method: es}`` (``config``: the lesson's, read where not given)."""
    if lesson.training_kind == "es":
        return True
    config = lesson.load_config() if config is None else config
    return stage.warm_start and config.get("warm_start", {}).get("method") == "es"


def _holds_run(folder: pathlib.Path) -> bool:
    """Does ``folder`` hold a stage's checkpoint or outputs (not merely other files)?"""
    from ..training.checkpoints import CHECKPOINT_FILES, ES_CHECKPOINT_FILES, RUN_OUTPUTS

    known = {*CHECKPOINT_FILES.values(), *ES_CHECKPOINT_FILES.values(), *RUN_OUTPUTS, STAGE_RECORD}
    return folder.is_dir() and any(p.name in known for p in folder.iterdir())


def _finished(folder: pathlib.Path, seed: int) -> dict | None:
    """The record of a stage that finished in ``folder`` with ``seed``, or None."""
    path = folder / STAGE_RECORD
    if not (path.is_file() and (folder / "final.zip").is_file()):
        return None
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return record if record.get("seed") == seed else None


def _load_finished(lesson, folder: pathlib.Path, number: int, stage: Stage, record: dict) -> StageOutcome:
    from ..agents.builders import ALGORITHMS, agent_algorithm
    from ..training import ESResult, TrainingResult

    algo = ALGORITHMS[agent_algorithm(lesson.algorithm)]
    agent = algo.load(folder / "final.zip", device="cpu")
    data = json.loads((folder / "final.result.json").read_text())
    result = (ESResult if "generations" in data else TrainingResult).from_dict(data)
    return StageOutcome(number, stage, agent, result, record["report"], folder, 0.0, record.get("started_from"), loaded=True)


def train_recipe(
    lesson,
    *,
    seed: int = 0,
    run_dir=None,
    stages: Sequence[int] | None = None,
    from_stage: int | None = None,
    stage: Stage | dict | None = None,
    init_from=None,
    resume: bool | str = False,
    overwrite: bool = False,
    progress: bool = True,
    short: bool | None = None,
    workers: int | None = None,
    ray_address: str | None = None,
    max_episodes: int | None = None,
    log: Callable[[str], None] = print,
) -> RecipeResult:
    """Train ``lesson`` by its recipe (``lesson.recipe``): its stages in order, each in
    ``run_dir/stage<N>_<name>``, each warm start from the agent the stage before saved there.

    ``stages``: the stage numbers to run (1-based, consecutive; default all). A first stage that
    warm-starts takes ``init_from``, else the agent of the stage before where it finished in
    ``run_dir`` with this seed, else that agent as shipped (its ``shipped`` file in the pretrained
    folder). ``resume``: ``True`` continues an interrupted recipe (a
    finished stage is loaded, the interrupted one resumes from its checkpoint, the rest are
    trained) and refuses a run directory with nothing to resume; ``"auto"`` does the same where
    there is something to resume and starts afresh where there is not (the notebooks);
    ``False`` refuses a run directory that holds a run, unless ``overwrite``. ``max_episodes``
    caps every stage (see :func:`train_stage`). ``from_stage=N``: stages ``N`` to the last
    (``--from-stage``).

    ``stage``: one stage of your own instead of the recipe (the command line's ``--original-reward``,
    ``--init-from``, ``--until-bar``, ``--confirm``, ``--until-no-falls``): a :class:`Stage`, or
    :func:`custom_stage`'s keywords (``original_reward``, ``until``, ``confirm``,
    ``check_episodes``; a warm start where ``init_from`` is given), trained by
    :func:`train_stage` in ``run_dir`` itself (``resume`` and ``overwrite`` as there;
    ``"auto"``: resume where ``run_dir`` holds its checkpoint).

    ``workers`` and ``ray_address`` are refused where no stage to run trains by the ES loop;
    ``ray_address`` defaults to ``$RAY_ADDRESS`` for the ES stages and is checked (it answers)
    before anything is built. A request that cannot run as asked is a
    :class:`TrainingRequestError` (a ``ValueError``).
    """
    from ..pretrained import pretrained_dir
    from ..training.checkpoints import NothingToResume, RunExistsError, checkpoint_exists

    recipe = lesson.recipe
    if isinstance(stage, dict):  # checked before the options it contradicts: --confirm alone says what it lacks
        stage = custom_stage(lesson, warm_start=init_from is not None, **stage)
    if stage is not None and (from_stage or stages is not None):
        raise TrainingRequestError(
            "--from-stage runs the lesson's recipe from that stage; --original-reward, --init-from, --until-bar and "
            "--until-no-falls train one stage of your own. Give one or the other."
        )
    if from_stage:
        if stages is not None:
            raise TrainingRequestError("give the stages to run (stages=[...]) or the first of them (from_stage), not both.")
        if from_stage > len(recipe):
            raise TrainingRequestError(f"--from-stage {from_stage}: {lesson.name!r} has {len(recipe)} stage(s) (see `list`).")
        stages = range(from_stage, len(recipe) + 1)
    run_dir = pathlib.Path(run_dir or default_run_dir(lesson, seed))
    quiet = dict(progress=progress, short=short, workers=workers, max_episodes=max_episodes, log=log)
    if stage is not None:  # one stage of the caller's own, in run_dir itself
        ray_address = _es_backend(lesson, [stage], workers, ray_address)
        if resume == "auto":
            resume = checkpoint_exists(run_dir, _marker(lesson, stage))
        outcome = train_stage(
            lesson,
            stage,
            seed=seed,
            run_dir=run_dir,
            init_from=init_from,
            resume=resume,
            overwrite=overwrite,
            ray_address=ray_address,
            **quiet,
        )
        return RecipeResult(lesson, [outcome])
    numbers = list(stages) if stages is not None else list(range(1, len(recipe) + 1))
    if not numbers or any(n < 1 or n > len(recipe) for n in numbers) or numbers != list(range(numbers[0], numbers[-1] + 1)):
        raise TrainingRequestError(
            f"{lesson.name!r} has stages 1 to {len(recipe)}; give consecutive stage numbers, not {list(numbers)}."
        )
    ray_address = _es_backend(lesson, [recipe[n - 1] for n in numbers], workers, ray_address)
    folders = {n: stage_dir(run_dir, n, recipe[n - 1], lesson) for n in numbers}
    held = [f for f in folders.values() if _holds_run(f)]
    if resume is True and not held:
        raise NothingToResume(f"{run_dir} holds no stage of {lesson.name!r} to resume; train it without --resume.")
    if not resume and held and not overwrite:
        raise RunExistsError(
            f"{run_dir} already holds a run ({', '.join(f.name for f in held)}). Continue it with --resume, or start afresh "
            "with --overwrite (which deletes it) or another --run-dir."
        )
    first = recipe[numbers[0] - 1]
    start = init_from
    if first.warm_start and start is None:  # the stage before's agent: trained in this run directory, else as shipped
        before = recipe[numbers[0] - 2] if numbers[0] > 1 else None
        previous = stage_dir(run_dir, numbers[0] - 1, before, lesson) if before is not None else None
        if previous is not None and _finished(previous, seed) is not None:
            start = previous / "final.zip"
        elif before is not None and before.shipped is not None:
            start = pretrained_dir() / before.shipped
        else:
            raise TrainingRequestError(
                f"Stage {numbers[0]} of {lesson.name!r} starts from an agent: give init_from (--init-from)."
            )
    elif not first.warm_start and start is not None:
        raise TrainingRequestError(
            f"Stage {numbers[0]} of {lesson.name!r} trains from scratch; it takes no init_from (--init-from)."
        )
    outcomes = []
    for n in numbers:
        stage, folder = recipe[n - 1], folders[n]
        if n > numbers[0]:
            start = outcomes[-1].folder / "final.zip"  # always from the file: a resumed recipe starts where a straight one does
        record = _finished(folder, seed) if resume else None
        if record is not None:
            log(f"stage {n} of {len(recipe)} ({stage.summary}): trained earlier, loaded from {folder}")
            outcomes.append(_load_finished(lesson, folder, n, stage, record))
            continue
        again = bool(resume) and checkpoint_exists(folder, _marker(lesson, stage))
        log(f"stage {n} of {len(recipe)}: {stage.summary}" + (f" (resuming from its checkpoint in {folder})" if again else ""))
        outcome = train_stage(
            lesson,
            stage,
            seed=seed,
            run_dir=folder,
            init_from=start if stage.warm_start else None,
            resume=again,
            overwrite=overwrite or (bool(resume) and not again),
            ray_address=ray_address,
            number=n,
            **quiet,
        )
        if outcome.folder == folder:
            record = {"seed": seed, "stage": stage.name, "started_from": outcome.started_from, "report": outcome.report}
            (folder / STAGE_RECORD).write_text(json.dumps(record, indent=1, default=float) + "\n")
        outcomes.append(outcome)
    return RecipeResult(lesson, outcomes)


def train_baseline(
    lesson,
    steps: int,
    *,
    seed: int = 0,
    run_dir=None,
    resume: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    command: str | None = None,
):
    """Plain TD3 on an ES-TD3 lesson's env for about ``steps`` env steps, with the same networks and
    TD3 settings (``lesson.baseline(steps)``: its config and ``TrainingOptions``), on the original's
    reward: that of the ES-TD3 run it is compared with (the recipe's first stage). ``run_dir``:
    checkpoints there (``resume``, ``overwrite``) and the agent and its history saved there as
    ``final.zip`` / ``final.result.json`` (``None``: neither); ``command``: recorded in the
    history's ``info``. Returns ``(TrainingResult, agent, folder saved in or None)``; a lesson
    without a baseline is a :class:`TrainingRequestError`."""
    from ..agents.builders import build_agent
    from ..training import train
    from ..training.checkpoints import save_final

    if lesson.baseline is None:
        raise TrainingRequestError(f"lesson {lesson.name!r} has no plain-TD3 baseline (only the ES-TD3 lessons do).")
    config, options = lesson.baseline(steps)
    env = lesson.make_env(**(lesson.original_reward or {}))  # the reward of the ES-TD3 run it is set beside (stage 1)
    agent = build_agent("td3", env, config=config, seed=seed)
    checkpoints = dict(checkpoint_dir=run_dir, resume=resume, overwrite=overwrite, expect_seed=seed) if run_dir else {}
    result = train(agent, options=options, progress_bar=progress, **checkpoints)
    if command is not None:
        result.info["command"] = command
    saved_in = save_final(agent, result, pathlib.Path(run_dir)) if run_dir else None
    return result, agent, saved_in


def _marker(lesson, stage: Stage) -> str:
    """The checkpoint marker a stage's training writes (the ES loop's or SB3's)."""
    from ..training.checkpoints import CHECKPOINT_FILES, ES_CHECKPOINT_FILES

    return ES_CHECKPOINT_FILES["state"] if trained_by_es(lesson, stage) else CHECKPOINT_FILES["state"]
