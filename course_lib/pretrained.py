"""Pretrained agents: the manifest, sha256 verification and one-call loading.

``pretrained/manifest.json`` maps each pretrained name to its file, sha256, the command that
trained it, the training budget used, library versions and its final evaluation. Every load
checks the file against the manifest, so a truncated or edited file is refused, not half-used.

Every defect raises :class:`PretrainedError` with one line that names it and says what to do
(the CLI prints that line): a missing or unreadable manifest, one that is not valid JSON or not
a JSON object, an unknown name, an entry that is not an object or lacks its ``file`` or
``sha256`` (or has one of another type), a missing file and a file whose sha256 differs.
"""

from __future__ import annotations

import hashlib
import json
import pathlib
import platform

from . import settings

__all__ = ["PretrainedError", "pretrained_dir", "load_manifest", "load_pretrained", "sha256_of", "library_versions", "publish"]


class PretrainedError(RuntimeError):
    """A pretrained agent cannot be loaded: a defect of the manifest (missing, unreadable, not
    valid JSON, a malformed entry), an unknown name, or a missing or corrupted file. The message
    is one line that names the defect and what to do."""


#: How to make a manifest and its agents again, when the repository's cannot be restored.
RETRAIN = "python -m course_lib train <lesson> --publish"


def pretrained_dir() -> pathlib.Path:
    """The ``pretrained/`` folder: the repository's, or the one ``$COURSE_PRETRAINED_DIR`` names
    (:func:`course_lib.settings.pretrained_dir`; a :class:`ValueError` where it names a file)."""
    return settings.pretrained_dir()


def sha256_of(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _restore(retrain: str | None = None) -> str:
    """What to do about a broken ``manifest.json``: restore it, or train again (``retrain``: the
    command for the one agent concerned; else every lesson's)."""
    where, folder = "", pretrained_dir()
    if folder != settings.REPOSITORY_PRETRAINED_DIR:
        where = f" ({settings.PRETRAINED_VARIABLE} is set to {folder}; unset it for the repository's pretrained/)"
    again = f"retrain it: {retrain}" if retrain else f"retrain and publish the agents with `{RETRAIN}`"
    return f"restore pretrained/manifest.json from the repository (`git checkout -- pretrained/manifest.json`){where}, or {again}"


def load_manifest(directory=None, missing_ok: bool = False) -> dict:
    """The manifest of ``directory`` (``pretrained_dir()`` by default): ``{name: entry}``.

    ``PretrainedError`` (one line: the defect, and to restore the file from the repository or
    retrain) when ``manifest.json`` is missing (unless ``missing_ok``: then ``{}``, as for the
    first agent published into a new folder), cannot be read, is not valid JSON or is not a JSON
    object. The entries are checked when one is loaded (:func:`load_pretrained`).
    """
    directory = pathlib.Path(directory) if directory else pretrained_dir()
    path = directory / "manifest.json"
    if not path.exists():
        if missing_ok:
            return {}
        raise PretrainedError(f"The pretrained-agent manifest {path} is missing: {_restore()}.")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise PretrainedError(f"The pretrained-agent manifest {path} cannot be read ({reason}): {_restore()}.") from exc
    try:
        manifest = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PretrainedError(f"{path} is not valid JSON ({exc}): {_restore()}.") from exc
    if not isinstance(manifest, dict):
        raise PretrainedError(
            f"{path} must hold a JSON object mapping each agent's name to its entry, not a {type(manifest).__name__}: "
            f"{_restore()}."
        )
    return manifest


def library_versions() -> dict[str, str]:
    import gymnasium
    import numpy
    import stable_baselines3
    import torch

    versions = {
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "torch": torch.__version__,
        "gymnasium": gymnasium.__version__,
        "stable-baselines3": stable_baselines3.__version__,
    }
    try:
        import mujoco

        versions["mujoco"] = mujoco.__version__
    except ImportError:  # pragma: no cover - mujoco is a core dependency
        pass
    return versions


def _lesson_of(name: str) -> str | None:
    """The lesson whose shipped agent is called ``name``, if one is."""
    from .lessons import LESSONS

    return next((lesson.name for lesson in LESSONS.values() if lesson.pretrained == name), None)


def _retrain_command(name: str, entry: dict | None = None) -> str:
    """The command that trains ``name`` again: the entry's, else the one of the lesson that ships it."""
    command = entry.get("command") if isinstance(entry, dict) else None
    if isinstance(command, str) and command.strip():
        return command
    return f"python -m course_lib train {_lesson_of(name) or '<lesson>'} --seed 0 --publish"


def _entry(name: str, directory: pathlib.Path) -> tuple[dict, pathlib.Path]:
    """The manifest entry of ``name`` and its file, checked: ``PretrainedError`` for each defect."""
    manifest = load_manifest(directory)
    path = directory / "manifest.json"
    if name not in manifest:
        known = ", ".join(sorted(manifest)) or "none"
        lesson = _lesson_of(name)
        if lesson is not None:
            raise PretrainedError(
                f"The manifest {path} has no entry for {name!r}, the agent of lesson {lesson} (Known: {known}): "
                f"{_restore(_retrain_command(name))}"
            )
        empty = f" The manifest {path} lists no agents: {_restore()}." if not manifest else ""
        raise PretrainedError(
            f"Unknown pretrained agent {name!r}. Known: {known} (`python -m course_lib list` names each lesson's agent).{empty}"
        )
    entry = manifest[name]
    command = _retrain_command(name, entry)
    if not isinstance(entry, dict):
        raise PretrainedError(
            f"The manifest entry of {name!r} in {path} must be a JSON object with its file and sha256, not a "
            f"{type(entry).__name__}: {_restore()}."
        )
    for key, what in (("file", "its file name in pretrained/"), ("sha256", "the file's sha256")):
        if key not in entry:
            raise PretrainedError(f"The manifest entry of {name!r} in {path} lacks {key!r} ({what}): {_restore()}.")
        if not isinstance(entry[key], str) or not entry[key].strip():
            raise PretrainedError(
                f"The manifest entry of {name!r} in {path} has {key}={entry[key]!r}, not {what} as a string: {_restore()}."
            )
    expected = entry["sha256"].strip().lower()
    if len(expected) != 64 or any(c not in "0123456789abcdef" for c in expected):
        raise PretrainedError(
            f"The manifest entry of {name!r} in {path} has sha256={entry['sha256']!r}, not 64 hexadecimal digits: {_restore()}."
        )
    file = directory / entry["file"]
    if not file.is_file():
        raise PretrainedError(f"The file of {name!r} is missing ({file}). Restore it with git, or retrain it: {command}")
    digest = sha256_of(file)
    if digest != expected:
        raise PretrainedError(
            f"{file} is corrupted or was changed: its sha256 is {digest[:12]}..., the manifest expects "
            f"{expected[:12]}.... Restore it with `git checkout -- {file.name}` in pretrained/, or retrain it: {command}"
        )
    return entry, file


def load_pretrained(name: str, env=None, directory=None):
    """Load a pretrained agent by name, verified against the manifest.

    Returns an SB3 model: ``action, _ = agent.predict(obs, deterministic=True)``. Pass
    ``env`` to continue training it. Raises :class:`PretrainedError` (one line: the defect and
    what to do) for a missing or broken manifest, an unknown name, a malformed entry, a missing
    or changed file, or a file SB3 cannot read.
    """
    from .agents.builders import ALGORITHMS

    directory = pathlib.Path(directory) if directory else pretrained_dir()
    entry, path = _entry(name, directory)
    algorithm = entry.get("algorithm")
    algo = ALGORITHMS.get(algorithm.lower()) if isinstance(algorithm, str) else None
    if algo is None:
        raise PretrainedError(
            f"The manifest entry of {name!r} names an unknown algorithm {algorithm!r} (known: {', '.join(sorted(ALGORITHMS))}): "
            f"{_restore()}."
        )
    try:
        return algo.load(path, env=env, device="cpu")  # the course's classes restore their rates and threshold
    except Exception as exc:  # a zip that passes the hash but SB3 can't read: version mismatch
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise PretrainedError(
            f"Could not load {path} with {algo.__name__}: {reason}. Versions used to train it: {entry.get('versions')}; "
            f"install those, or retrain it: {_retrain_command(name, entry)}"
        ) from exc


def publish(name: str, model_path, entry: dict, directory=None) -> dict:
    """Copy a trained agent into ``pretrained/`` and record it in the manifest.

    The new entry replaces the agent's old one whole. Returns it, with ``replaced``: the old
    entry's records that the new one does not have (those of the agent published before, such as
    measurements added by hand), for the caller to say so; ``replaced`` is not written."""
    import shutil

    directory = pathlib.Path(directory) if directory else pretrained_dir()
    directory.mkdir(parents=True, exist_ok=True)
    target = directory / f"{name}.zip"
    shutil.copyfile(model_path, target)
    manifest = load_manifest(directory, missing_ok=True)
    previous = manifest.get(name) or {}
    manifest[name] = {"file": target.name, "sha256": sha256_of(target), **entry}
    (directory / "manifest.json").write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return {**manifest[name], "replaced": sorted(set(previous) - set(manifest[name]))}
