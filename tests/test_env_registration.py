"""The envs register themselves where they are defined: importing ``course_lib.envs`` (which
``import course_lib`` does) registers every course env id, and making any of them imports
neither the lessons, nor the training code, nor Stable-Baselines3 (an evaluation worker that
builds its env needs none of them). The lessons' records agree with those registrations.
"""

import json
import os
import subprocess
import sys
import textwrap

import gymnasium as gym
import pytest

import course_lib
from course_lib.envs import ENV_CLASSES, entry_point_of

HEAVY = ("course_lib.lessons", "course_lib.training", "course_lib.pretrained", "stable_baselines3", "torch")


def _fresh_python(code: str) -> dict:
    """Run ``code`` in a new interpreter (this one's environment and working directory) and return
    the JSON object it prints last."""
    result = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=300, env=os.environ.copy()
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_making_every_env_needs_only_course_lib_envs():
    report = _fresh_python(
        f"""
        import json, sys
        import course_lib.envs, gymnasium as gym

        ids = sorted(k for k in gym.registry if k.startswith("course_lib/"))
        for env_id in ids:
            env = gym.make(env_id)
            env.reset(seed=0)
            env.step(env.action_space.sample())
            env.close()
        heavy = sorted(m for m in sys.modules if m.split(".")[0] == "stable_baselines3" or m.startswith({HEAVY!r}))
        specs = {{k: [gym.spec(k).entry_point, gym.spec(k).max_episode_steps, gym.spec(k).kwargs] for k in ids}}
        print(json.dumps({{"ids": ids, "heavy": heavy, "specs": specs}}))
        """
    )
    assert report["ids"] == sorted(ENV_CLASSES)
    assert report["heavy"] == []
    for env_id, (entry_point, max_steps, kwargs) in report["specs"].items():
        env_class = ENV_CLASSES[env_id]
        assert (entry_point, max_steps, kwargs) == (entry_point_of(env_class), env_class.MAX_STEPS, {})


def test_import_course_lib_stays_light_and_its_names_still_load():
    report = _fresh_python(
        f"""
        import json, sys
        import course_lib

        light = sorted(m for m in sys.modules if m.split(".")[0] == "stable_baselines3" or m.startswith({HEAVY!r}))
        names = {{name: getattr(course_lib, name) is not None for name in course_lib.__all__}}
        print(json.dumps({{"light": light, "names": names, "lessons": "course_lib.lessons" in sys.modules}}))
        """
    )
    assert report["light"] == []
    assert report["names"] == dict.fromkeys(course_lib.__all__, True)
    assert report["lessons"]


def test_gymnasiums_module_prefix_imports_the_envs():
    report = _fresh_python(
        """
        import json, gymnasium as gym

        env = gym.make("course_lib.envs:course_lib/WaterTank-v0")
        print(json.dumps({"id": env.spec.id, "steps": env.spec.max_episode_steps}))
        """
    )
    assert report == {"id": "course_lib/WaterTank-v0", "steps": 100}


def test_lazy_names_are_the_modules_own():
    from course_lib import lessons, pretrained, training

    assert course_lib.LESSONS is lessons.LESSONS and course_lib.get_lesson is lessons.get_lesson
    assert course_lib.load_pretrained is pretrained.load_pretrained and course_lib.PretrainedError is pretrained.PretrainedError
    for name in ("Evaluator", "TrainingOptions", "TrainingResult", "short_mode", "train"):
        assert getattr(course_lib, name) is getattr(training, name)
    assert course_lib.register_envs is course_lib.envs.register_envs
    assert set(course_lib.__all__) <= set(dir(course_lib))
    with pytest.raises(AttributeError, match="has no attribute 'no_such_name'"):
        course_lib.no_such_name  # noqa: B018


def test_registering_again_changes_nothing_and_the_records_agree():
    from course_lib import lessons

    before = {env_id: gym.spec(env_id) for env_id in ENV_CLASSES}
    course_lib.register_envs()
    assert {env_id: gym.spec(env_id) for env_id in ENV_CLASSES} == before
    for lesson in lessons.LESSONS.values():
        spec = gym.spec(lesson.env_id)
        assert (lesson.entry_point, lesson.max_episode_steps) == (spec.entry_point, spec.max_episode_steps)
        assert lesson.env_spec is spec
