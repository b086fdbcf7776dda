"""Every defect of the pretrained-agent manifest raises PretrainedError, one line that names the
defect and what to do (restore pretrained/manifest.json, or retrain and publish)."""

import json
import re
import shutil

import pytest

from course_lib.pretrained import PretrainedError, load_manifest, load_pretrained, pretrained_dir, publish, sha256_of

NAME = "watertank_td3"
RESTORE = r"restore pretrained/manifest.json from the repository .*python -m course_lib train <lesson> --publish"


@pytest.fixture
def folder(tmp_path):
    """A pretrained folder with the water tank's agent and a manifest of its entry alone."""
    source = pretrained_dir()
    entry = load_manifest(source)[NAME]
    d = tmp_path / "pretrained"
    d.mkdir()
    shutil.copyfile(source / entry["file"], d / entry["file"])
    (d / "manifest.json").write_text(json.dumps({NAME: entry}))
    return d


def _entry(folder) -> dict:
    return json.loads((folder / "manifest.json").read_text())[NAME]


def _write(folder, manifest) -> None:
    (folder / "manifest.json").write_text(manifest if isinstance(manifest, str) else json.dumps(manifest))


def _error(folder, name=NAME) -> str:
    with pytest.raises(PretrainedError) as exc:
        load_pretrained(name, directory=folder)
    message = str(exc.value)
    assert "\n" not in message, message  # one line, as the CLI prints it
    return message


def test_the_folder_loads(folder):
    agent = load_pretrained(NAME, directory=folder)
    assert agent.predict([2, 1, 1, 1, 1, 1.0], deterministic=True)[0].shape == (1,)


def test_a_missing_manifest_says_to_restore_it(folder):
    (folder / "manifest.json").unlink()
    message = _error(folder)
    assert "manifest" in message and "is missing" in message and "Known: none" not in message
    assert "git checkout -- pretrained/manifest.json" in message and "--publish" in message


def test_a_missing_manifest_names_the_override(folder, monkeypatch):
    (folder / "manifest.json").unlink()
    monkeypatch.setenv("COURSE_PRETRAINED_DIR", str(folder))
    with pytest.raises(PretrainedError, match=f"is missing.*COURSE_PRETRAINED_DIR is set to {folder}"):
        load_pretrained(NAME)
    with pytest.raises(PretrainedError, match="is missing"):
        load_manifest()


def test_a_manifest_that_cannot_be_read(folder):
    (folder / "manifest.json").unlink()
    (folder / "manifest.json").mkdir()  # a folder where the file should be
    assert "cannot be read" in _error(folder)
    (folder / "manifest.json").rmdir()
    (folder / "manifest.json").write_bytes(b'{"\xff\xfe": 1}')  # not UTF-8
    assert "cannot be read" in _error(folder)


@pytest.mark.parametrize("text", ["{not json", "", '{"watertank_td3": {"file": "watertank_td3.zip",}}'])
def test_invalid_json(folder, text):
    _write(folder, text)
    message = _error(folder)
    assert "is not valid JSON" in message
    assert re.search(RESTORE, message)


@pytest.mark.parametrize("manifest", [[], ["watertank_td3"], "a string", 3, None], ids=["[]", "list", "str", "int", "null"])
def test_a_manifest_that_is_not_an_object(folder, manifest):
    _write(folder, json.dumps(manifest))
    assert "must hold a JSON object" in _error(folder)


@pytest.mark.parametrize("entry", ["watertank_td3.zip", ["watertank_td3.zip"], None, 7], ids=["str", "list", "null", "int"])
def test_an_entry_that_is_not_an_object(folder, entry):
    _write(folder, {NAME: entry})
    message = _error(folder)
    assert f"The manifest entry of {NAME!r}" in message and "must be a JSON object" in message


@pytest.mark.parametrize("key", ["file", "sha256"])
def test_an_entry_without_file_or_sha256(folder, key):
    entry = _entry(folder)
    del entry[key]
    _write(folder, {NAME: entry})
    message = _error(folder)
    assert f"lacks {key!r}" in message and "git checkout -- pretrained/manifest.json" in message


@pytest.mark.parametrize(
    "key, value, match",
    [
        ("file", 3, "file=3"),
        ("file", "", "file=''"),
        ("sha256", None, "sha256=None"),
        ("sha256", "abc123", "not 64 hexadecimal digits"),
        ("sha256", "z" * 64, "not 64 hexadecimal digits"),
    ],
)
def test_an_entry_with_a_malformed_file_or_sha256(folder, key, value, match):
    entry = _entry(folder)
    entry[key] = value
    _write(folder, {NAME: entry})
    assert match in _error(folder)


def test_an_uppercase_sha256_is_the_same_digest(folder):
    entry = _entry(folder)
    entry["sha256"] = entry["sha256"].upper()
    _write(folder, {NAME: entry})
    load_pretrained(NAME, directory=folder)


def test_a_missing_file_says_how_to_retrain(folder):
    (folder / _entry(folder)["file"]).unlink()
    message = _error(folder)
    assert "is missing" in message and "python -m course_lib train watertank" in message


def test_a_missing_file_without_a_command_names_the_lesson(folder):
    entry = _entry(folder)
    del entry["command"]
    _write(folder, {NAME: entry})
    (folder / entry["file"]).unlink()
    assert "python -m course_lib train watertank --seed 0 --publish" in _error(folder)


def test_a_changed_file_is_refused(folder):
    f = folder / _entry(folder)["file"]
    f.write_bytes(f.read_bytes()[:-10])
    message = _error(folder)
    assert "corrupted" in message and "python -m course_lib train watertank" in message


def test_an_unknown_name_lists_the_known_ones(folder):
    message = _error(folder, "nope")
    assert message.startswith("Unknown pretrained agent 'nope'. Known: watertank_td3")


def test_an_empty_manifest_says_it_lists_no_agents(folder):
    _write(folder, {})
    message = _error(folder, "nope")
    assert "Known: none" in message and "lists no agents" in message and "--publish" in message


def test_a_lessons_agent_missing_from_the_manifest_says_how_to_retrain_it(folder):
    _write(folder, {"other_agent": _entry(folder)})
    message = _error(folder)
    assert f"no entry for {NAME!r}, the agent of lesson watertank (Known: other_agent)" in message
    assert (
        "git checkout -- pretrained/manifest.json" in message
        and "python -m course_lib train watertank --seed 0 --publish" in message
    )


@pytest.mark.parametrize("algorithm", ["ppo", None, 3])
def test_an_unknown_algorithm(folder, algorithm):
    entry = _entry(folder)
    entry["algorithm"] = algorithm
    _write(folder, {NAME: entry})
    assert "unknown algorithm" in _error(folder)


def test_a_file_sb3_cannot_read(folder):
    entry = _entry(folder)
    f = folder / entry["file"]
    f.write_bytes(b"not a zip file\nat all")
    entry["sha256"] = sha256_of(f)
    _write(folder, {NAME: entry})
    message = _error(folder)
    assert "Could not load" in message and "retrain it" in message


def test_publishing_into_a_new_folder_makes_its_manifest(folder, tmp_path):
    new = tmp_path / "new"
    assert load_manifest(new, missing_ok=True) == {}
    entry = publish(
        "agent", folder / _entry(folder)["file"], {"algorithm": "td3", "command": "python -m course_lib train watertank"}, new
    )
    assert entry.pop("replaced") == []
    assert load_manifest(new) == {"agent": entry}
    load_pretrained("agent", directory=new)
    # a record added to the entry by hand describes that agent: publishing again says it is left out
    manifest = load_manifest(new)
    manifest["agent"]["held_out_evaluation"] = {"falls": 0}
    (new / "manifest.json").write_text(json.dumps(manifest))
    again = publish(
        "agent", folder / _entry(folder)["file"], {"algorithm": "td3", "command": "python -m course_lib train watertank"}, new
    )
    assert again["replaced"] == ["held_out_evaluation"] and "held_out_evaluation" not in load_manifest(new)["agent"]


def test_the_published_command_leaves_out_what_does_not_change_the_agent():
    from course_lib.cli.publish import _reproducing_argv

    argv = [
        "train",
        "biped",
        "--seed",
        "0",
        "--resume",
        "--run-dir",
        "/somewhere/run",
        "--workers",
        "0",
        "--run-dir=x",
        "--publish",
    ]
    assert _reproducing_argv(argv) == ["train", "biped", "--seed", "0", "--workers", "0", "--publish"]


def test_show_shipped_training_reports_a_missing_manifest(folder, monkeypatch, capsys):
    from course_lib.lessons import LESSONS, notebook

    (folder / "manifest.json").unlink()
    monkeypatch.setenv("COURSE_PRETRAINED_DIR", str(folder))
    assert notebook.show_shipped_training(LESSONS["watertank"], plot=False) is None
    out = capsys.readouterr().out
    assert "is missing" in out and out.count("\n") == 1


def test_every_shipped_history_records_how_its_run_stopped():
    """Each training history shipped beside an agent (``pretrained/**/*.result.json``) reads as
    the result class of its loop, with the stop state a resumed run reads (``stopped_by``, and the
    criterion where one was met): no file needs a reader of an earlier format."""
    from course_lib.training import TrainingResult
    from course_lib.training.es_rl.result import ESResult

    files = sorted(pretrained_dir().rglob("*.result.json"))
    assert len(files) >= 8
    for path in files:
        data = json.loads(path.read_text())
        cls = ESResult if "generations" in data else TrainingResult
        result = cls.load(path)
        assert result.stopped_by in ("criterion", "condition", "limit", "budget"), path
        assert bool(result.stop_criterion) == (result.stopped_by in ("criterion", "condition")), path
