"""The shipped agents: verified loading, clear errors, and each lesson's success bar."""

import json
import shutil

import pytest

import course_lib
from course_lib.lessons import LESSONS, published_lessons
from course_lib.pretrained import PretrainedError, load_manifest, load_pretrained, pretrained_dir, sha256_of

MANIFEST = load_manifest()
#: First reset seed of the bar checks here: clear of the seeds the agents were selected on (the
#: CLI's 0, ..., its confirmation's 500000, ... and the training evaluator's 10000, ...).
TEST_SEED = 900_000


def test_published_lessons_match_the_manifest():
    # a lesson is marked published exactly when its agent is in the manifest
    assert {lesson.pretrained for lesson in published_lessons().values()} == set(MANIFEST)
    for lesson in published_lessons().values():
        assert lesson.pretrained in MANIFEST, f"pretrained/manifest.json lacks {lesson.pretrained}"
        entry = MANIFEST[lesson.pretrained]
        for key in ("file", "sha256", "command", "steps", "episodes", "wall_time_s", "versions", "evaluation"):
            assert key in entry, f"{lesson.pretrained}: manifest entry lacks {key!r}"
        assert entry["command"].startswith(f"python -m course_lib train {lesson.name} --seed ")
        assert entry["evaluation"]["passed"] is True
        assert sha256_of(pretrained_dir() / entry["file"]) == entry["sha256"]


@pytest.mark.parametrize("name", sorted(published_lessons()))
def test_pretrained_agent_meets_its_bar(name):
    lesson = LESSONS[name]
    agent = course_lib.load_pretrained(lesson.pretrained)
    report = lesson.evaluate(agent, seed=TEST_SEED)
    assert report["passed"], f"{lesson.pretrained} misses its bar ({lesson.bar.description}): {report}"


def test_watertank_td3_meets_the_requirement():
    from course_lib.lessons import watertank

    run = watertank.simulate(load_pretrained("watertank_td3"))
    m = run["metrics"]
    assert m["meets_requirement"]
    assert run["return"] == 0.0  # zero penalty: every sample inside the envelope
    assert m["rise_time"] <= 2.0 and m["overshoot"] <= 10.0 and m["undershoot"] <= 5.0
    assert m["settling_time"] <= 5.0
    late = run["t"] >= 5.0
    assert abs(run["h"][late] - 2.0).max() <= 0.02 * 1.0  # 2 % of the 1 m step
    action, state = load_pretrained("watertank_td3").predict(run_obs := [2, 1, 1, 1, 1, 1.0], deterministic=True)
    assert action.shape == (1,) and state is None and run_obs


def test_unknown_name_lists_the_known_ones():
    with pytest.raises(PretrainedError, match="Unknown pretrained agent 'nope'.*watertank_td3"):
        load_pretrained("nope")


def _copy_pretrained(tmp_path):
    d = tmp_path / "pretrained"
    shutil.copytree(pretrained_dir(), d)
    return d


def test_missing_file_says_how_to_get_it(tmp_path):
    d = _copy_pretrained(tmp_path)
    (d / MANIFEST["watertank_td3"]["file"]).unlink()
    with pytest.raises(PretrainedError, match="missing.*python -m course_lib train watertank"):
        load_pretrained("watertank_td3", directory=d)


def test_corrupted_file_is_refused(tmp_path):
    d = _copy_pretrained(tmp_path)
    f = d / MANIFEST["watertank_td3"]["file"]
    data = bytearray(f.read_bytes())
    data[len(data) // 2] ^= 0xFF
    f.write_bytes(bytes(data))
    with pytest.raises(PretrainedError, match="corrupted"):
        load_pretrained("watertank_td3", directory=d)


def test_broken_manifest_is_reported(tmp_path):
    d = _copy_pretrained(tmp_path)
    (d / "manifest.json").write_text("{not json")
    with pytest.raises(PretrainedError, match="not valid JSON"):
        load_pretrained("watertank_td3", directory=d)
    (d / "manifest.json").write_text(json.dumps({}))
    with pytest.raises(PretrainedError, match="Known: none"):
        load_pretrained("watertank_td3", directory=d)
