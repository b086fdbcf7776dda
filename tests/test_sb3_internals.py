"""The training code uses Stable-Baselines3's private names in one module only:
:mod:`course_lib.training.sb3_internals`, where each use says why SB3 has no public way."""

import pathlib
import re

import gymnasium as gym
from tiny_agents import ENV_ID, TINY  # tests/tiny_agents.py

import course_lib
from course_lib.agents import build_agent
from course_lib.training import sb3_internals

TRAINING = pathlib.Path(course_lib.__file__).parent / "training"


def sb3_private_names() -> set[str]:
    """The private names (methods and attributes) of SB3's TD3, DDPG and SAC agents as the course builds them."""
    names = set()
    for algorithm in ("td3", "ddpg", "sac"):
        agent = build_agent(algorithm, gym.make(ENV_ID), config=TINY, seed=0)
        names |= {n for n in dir(agent) if n.startswith("_") and not n.startswith("__")}
    return names


def test_only_sb3_internals_uses_sb3s_private_names():
    names = sb3_private_names()
    assert {"_store_transition", "_n_updates", "_episode_num", "_setup_learn"} <= names
    pattern = re.compile(r"\.(" + "|".join(sorted(map(re.escape, names))) + r")\b|[\"'](" + "|".join(sorted(names)) + r")[\"']")
    found = {}
    for path in sorted(TRAINING.rglob("*.py")):
        if path.name == "sb3_internals.py":
            continue
        for number, line in enumerate(path.read_text().splitlines(), 1):
            if pattern.search(line):
                found[f"{path.relative_to(TRAINING)}:{number}"] = line.strip()
    assert found == {}
    used = set(pattern.findall((TRAINING / "sb3_internals.py").read_text()))
    assert {a or b for a, b in used} == {
        "_store_transition",
        "_get_torch_save_params",
        "_n_updates",
        "_episode_num",
        "_setup_learn",
        "_update_current_progress_remaining",
        "_total_timesteps",
        "_excluded_save_params",
    }
    public = {n for n, v in vars(sb3_internals).items() if callable(v) and not n.startswith("_")}
    assert set(sb3_internals.__all__) == public
