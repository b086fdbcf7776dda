"""Pretrained agents: the manifest, sha256 verification and one-call loading.

``pretrained/manifest.json`` maps each pretrained name to its file, sha256, the command that
trained it, the training budget used, library versions and its final evaluation. Every load
checks the file against the manifest, so a truncated or edited file is refused, not half-used.
"""

from __future__ import annotations

import hashlib
import json
import os
import pathlib
import platform

__all__ = ["PretrainedError", "pretrained_dir", "load_manifest", "load_pretrained", "sha256_of", "library_versions", "publish"]


class PretrainedError(RuntimeError):
    """A pretrained agent cannot be loaded (unknown name, missing or corrupted file)."""


def pretrained_dir() -> pathlib.Path:
    """The ``pretrained/`` folder (``COURSE_PRETRAINED_DIR`` overrides it)."""
    override = os.environ.get("COURSE_PRETRAINED_DIR")
    if override:
        return pathlib.Path(override)
    return pathlib.Path(__file__).resolve().parent.parent / "pretrained"


def sha256_of(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def load_manifest(directory=None) -> dict:
    directory = pathlib.Path(directory) if directory else pretrained_dir()
    path = directory / "manifest.json"
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise PretrainedError(f"{path} is not valid JSON ({exc}); restore it from the repository.") from exc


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


def _entry(name: str, directory: pathlib.Path) -> tuple[dict, pathlib.Path]:
    manifest = load_manifest(directory)
    if name not in manifest:
        known = ", ".join(sorted(manifest)) or "none"
        raise PretrainedError(f"Unknown pretrained agent {name!r}. Known: {known}.")
    entry = manifest[name]
    path = directory / entry["file"]
    command = entry.get("command", "python -m course_lib train <lesson> --seed 0 --publish")
    if not path.is_file():
        raise PretrainedError(f"The file of {name!r} is missing ({path}). Restore it with git, or retrain it: {command}")
    digest = sha256_of(path)
    if digest != entry["sha256"]:
        raise PretrainedError(
            f"{path} is corrupted or was changed: its sha256 is {digest[:12]}..., the manifest expects "
            f"{entry['sha256'][:12]}.... Restore it with `git checkout -- {path.name}` in pretrained/, or retrain it: {command}"
        )
    return entry, path


def load_pretrained(name: str, env=None, directory=None):
    """Load a pretrained agent by name, verified against the manifest.

    Returns an SB3 model: ``action, _ = agent.predict(obs, deterministic=True)``. Pass
    ``env`` to continue training it.
    """
    from .agents.builders import ALGORITHMS, configure_loaded

    directory = pathlib.Path(directory) if directory else pretrained_dir()
    entry, path = _entry(name, directory)
    algo = ALGORITHMS.get(entry.get("algorithm", "").lower())
    if algo is None:
        raise PretrainedError(f"The manifest entry of {name!r} names an unknown algorithm {entry.get('algorithm')!r}.")
    try:
        model = algo.load(path, env=env, device="cpu")
    except Exception as exc:  # a zip that passes the hash but SB3 can't read: version mismatch
        raise PretrainedError(
            f"Could not load {path} with {algo.__name__}: {exc}. Versions used to train it: {entry.get('versions')}"
        ) from exc
    return configure_loaded(
        model,
        getattr(model, "gradient_threshold", 1.0),
        getattr(model, "actor_learning_rate", None),
        getattr(model, "critic_learning_rate", None),
    )


def publish(name: str, model_path, entry: dict, directory=None) -> dict:
    """Copy a trained agent into ``pretrained/`` and record it in the manifest."""
    import shutil

    directory = pathlib.Path(directory) if directory else pretrained_dir()
    directory.mkdir(parents=True, exist_ok=True)
    target = directory / f"{name}.zip"
    shutil.copyfile(model_path, target)
    manifest = load_manifest(directory)
    manifest[name] = {"file": target.name, "sha256": sha256_of(target), **entry}
    (directory / "manifest.json").write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return manifest[name]
