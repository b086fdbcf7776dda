"""The lesson and the agent a command names: the lesson by its name, the agent ``pretrained``,
``untrained`` or a saved ``.zip``, checked to be a readable agent of the lesson's algorithm and
spaces before it is used; each mistake is one line that says what to do."""

from __future__ import annotations

import pathlib
import warnings
import zipfile

from .messages import _brief


def _lesson(name: str):
    from ..lessons import LESSONS

    if name not in LESSONS:
        raise SystemExit(f"error: unknown lesson {name!r}. Lessons: {', '.join(LESSONS)} (see `python -m course_lib list`).")
    return LESSONS[name]


def _load_agent(lesson, agent_arg: str):
    from ..pretrained import PretrainedError, load_pretrained

    if agent_arg == "pretrained":
        if not lesson.published:
            raise SystemExit(
                f"error: lesson {lesson.name!r} ships no pretrained agent yet. Train one with "
                f"`python -m course_lib train {lesson.name} --seed 0`, "
                f"then pass --agent runs/{lesson.pretrained}_seed0/final.zip."
            )
        try:
            return load_pretrained(lesson.pretrained)
        except PretrainedError as exc:
            raise SystemExit(f"error: {exc}") from None
    from ..agents.builders import ALGORITHMS, agent_algorithm, build_agent

    if agent_arg == "untrained":
        config = lesson.load_config()
        return build_agent(agent_algorithm(lesson.algorithm), lesson.make_env(), config=config, seed=0)

    path = pathlib.Path(agent_arg)
    if not path.is_file():
        what = "is a folder" if path.is_dir() else "does not exist"
        raise SystemExit(f"error: --agent must be 'pretrained', 'untrained' or a saved agent .zip; {path} {what}.")
    _check_agent_file(lesson, path, "--agent")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return ALGORITHMS[agent_algorithm(lesson.algorithm)].load(path, device="cpu")
    except Exception as exc:  # SB3 raises several kinds for a broken file
        raise SystemExit(f"error: --agent {path} is not a readable agent file ({_brief(exc)}).") from None


def _saved_algorithm(data: dict) -> str:
    """The algorithm of an agent saved by SB3, from its saved attributes (DDPG is SB3's TD3 with one
    critic, no policy delay and no target noise)."""
    if "ent_coef" in data:
        return "sac"
    if "policy_delay" in data:
        ddpg = (
            data.get("policy_delay") == 1
            and not data.get("target_noise_clip")
            and (data.get("policy_kwargs") or {}).get("n_critics") == 1
        )
        return "ddpg" if ddpg else "td3"
    return "unknown"


def _check_agent_file(lesson, path: pathlib.Path, option: str) -> None:
    """Exit with one line unless ``path`` is a readable saved agent of ``lesson``'s algorithm and spaces."""
    from stable_baselines3.common.save_util import load_from_zip_file

    from ..agents.builders import agent_algorithm

    unreadable = f"error: {option} {path} is not a readable agent file"
    advice = "pass a .zip that the course saved (runs/<name>/final.zip or pretrained/<name>.zip)"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            data, _, _ = load_from_zip_file(path, device="cpu", print_system_info=False)
    except Exception as exc:  # not a zip, cut short, an entry that does not unpickle, ...
        why = "not a zip file, or one cut short" if isinstance(exc.__cause__, zipfile.BadZipFile) else _brief(exc)
        raise SystemExit(f"{unreadable} ({why}): {advice}.") from None
    spaces = [getattr((data or {}).get(key), "shape", None) for key in ("observation_space", "action_space")]
    if None in spaces:
        raise SystemExit(f"{unreadable} (no observation and action spaces in it): {advice}.")
    env = lesson.make_env()
    try:
        wanted = (agent_algorithm(lesson.algorithm), env.observation_space.shape, env.action_space.shape)
    finally:
        env.close()
    found = (_saved_algorithm(data), *spaces)
    if found != wanted:
        raise SystemExit(
            f"error: {option} {path} is a{'n' if found[0][0] in 'aeiou' else ''} {found[0].upper()} agent for observation "
            f"{found[1]}, action {found[2]}, not an agent of lesson {lesson.name!r} ({wanted[0].upper()}, observation "
            f"{wanted[1]}, action {wanted[2]}): pass one trained for it (`python -m course_lib train {lesson.name}` "
            f"saves runs/{lesson.pretrained}_seed0/final.zip)."
        )
