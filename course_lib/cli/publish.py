"""``train --publish``: the trained agent (and, for a recipe, each earlier stage's shipped agent)
copied to ``pretrained/`` with the manifest entry that says how it was made."""

from __future__ import annotations

import json
import pathlib
import shlex
import time


def _publish(lesson, args, outcomes, wall: float, recipe_run: bool) -> None:
    """Ship the last stage's agent as the lesson's pretrained agent (and, for a recipe, every
    earlier stage's agent as its shipped stage file), with the manifest entry that says how."""
    import shutil

    from ..agents.builders import agent_algorithm
    from ..pretrained import library_versions, pretrained_dir, publish, sha256_of
    from ..torch_setup import portable_floats_set

    final = outcomes[-1]
    result = final.result
    versions = library_versions()
    stages = []
    for outcome in outcomes:
        record = outcome.record(lesson, args.seed)
        if recipe_run and outcome is not final and outcome.stage.shipped:
            target = pretrained_dir() / outcome.stage.shipped
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(outcome.folder / "final.zip", target)
            outcome.result.save(target.with_suffix(".result.json"))
            sidecar = {
                "description": f"stage {outcome.number} of {lesson.pretrained}: {outcome.stage.summary}",
                **record,
                "trained_on": time.strftime("%Y-%m-%d"),
                "versions": versions,
                "sha256": sha256_of(target),
                "history": target.with_suffix(".result.json").name,
            }
            target.with_suffix(".json").write_text(json.dumps(sidecar, indent=1, default=float) + "\n")
            record["file"] = f"{pathlib.Path(outcome.stage.shipped).as_posix()}"
        stages.append(record)
    command = "python -m course_lib " + " ".join(shlex.quote(a) for a in _reproducing_argv(args.argv))
    init = final.started_from
    entry = publish(
        lesson.pretrained,
        final.folder / "final.zip",
        {
            "lesson": lesson.name,
            "algorithm": agent_algorithm(lesson.algorithm),
            "method": lesson.algorithm,
            "env_id": lesson.env_id,
            "command": command,
            "seed": args.seed,
            "episodes": getattr(result, "episodes", None),
            "generations": getattr(result, "num_generations", None),
            "steps": result.total_steps,
            "wall_time_s": round(result.wall_time_s, 1),
            "wall_time_this_run_s": round(wall, 1),
            "stop_reason": result.stop_reason,
            "versions": versions,
            "portable_floats": portable_floats_set(),
            "evaluation": final.report,
            "bar": lesson.bar.description,
            "trained_on": time.strftime("%Y-%m-%d"),
            **({"stages": stages} if recipe_run else {}),
            **({"warm_start": _warm_start_record(pathlib.Path(init))} if init else {}),
        },
    )
    result.save(pretrained_dir() / f"{lesson.pretrained}.result.json")
    print(f"published {entry['file']} (sha256 {entry['sha256'][:12]}...)")
    if entry.get("replaced"):
        print(
            f"the manifest's records of the agent published before ({', '.join(entry['replaced'])}) describe that "
            "agent and were left out of the new entry; git keeps them"
        )


def _reproducing_argv(argv) -> list[str]:
    """The command line that reproduces the run: without ``--resume`` and ``--overwrite`` (a
    resumed run continues exactly) and without ``--run-dir`` (where the checkpoints went, a path
    of this machine that does not change the agent)."""
    kept, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a == "--run-dir":
            skip = True
        elif a not in ("--resume", "--overwrite") and not a.startswith("--run-dir="):
            kept.append(a)
    return kept


def _warm_start_record(path: pathlib.Path) -> dict:
    """What a warm-started agent started from: the file, its sha256 and, from the JSON file beside
    it (``<name>.json``), how that file was made."""
    from ..pretrained import sha256_of

    record = {"file": path.as_posix(), "sha256": sha256_of(path)}
    sidecar = path.with_suffix(".json")
    if sidecar.is_file():
        record = {**json.loads(sidecar.read_text()), **record}
    return record
