"""Runs are never lost and checkpoints say when they are damaged: a new run refuses a folder that
holds a run, a damaged or incomplete checkpoint is refused by name, a folder that cannot be
written is found before training, a full disk leaves nothing half-written, and nothing in a
checkpoint is read by unpickling."""

import errno
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from tiny_agents import ENV_ID, TINY  # tests/tiny_agents.py

import course_lib  # noqa: F401
from course_lib.agents import build_agent
from course_lib.training import ESTrainingOptions, TrainingOptions, TrainingResult, build_es_agent, train, train_es
from course_lib.training import callbacks as callbacks_module
from course_lib.training.checkpoints import (
    CheckpointError,
    CheckpointWarning,
    RunExistsError,
    load_tree,
    read_checkpoint,
    save_final,
    save_tree,
)

OPTIONS = TrainingOptions(max_episodes=2, max_steps_per_episode=50, stop_training_criteria="None", checkpoint_frequency=1)


def tiny_agent(seed=0):
    return build_agent("td3", gym.make(ENV_ID, max_episode_steps=50), config=TINY, seed=seed)


def tiny_es_agent(seed=0):
    return build_es_agent("td3", gym.make(ENV_ID, max_episode_steps=50), config=TINY, seed=seed)


def tiny_es(**kw):
    return ESTrainingOptions(**{"population_size": 4, "max_generations": 1, "max_steps_per_episode": 20, "train_epochs": 2, **kw})


@pytest.fixture(autouse=True)
def full_mode(monkeypatch):
    monkeypatch.delenv("COURSE_SHORT", raising=False)


@pytest.fixture
def run(tmp_path):
    """A finished two-episode run's folder."""
    train(tiny_agent(), options=OPTIONS, checkpoint_dir=tmp_path / "run", progress_bar=False)
    return tmp_path / "run"


def resume(run_dir, episodes=3):
    options = TrainingOptions(**{**OPTIONS.as_dict(), "max_episodes": episodes})
    return train(tiny_agent(), options=options, checkpoint_dir=run_dir, resume=True, progress_bar=False)


# ----------------------------------------------------------------------------- never overwritten
def test_a_new_run_refuses_a_folder_that_holds_a_run(run):
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    with pytest.raises(RunExistsError, match="--resume.*--overwrite.*--run-dir"):
        train(tiny_agent(seed=1), options=OPTIONS, checkpoint_dir=run, progress_bar=False)
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == before  # untouched
    (run / "notes.txt").write_text("mine")
    train(tiny_agent(seed=1), options=OPTIONS, checkpoint_dir=run, progress_bar=False, overwrite=True)
    assert (run / "agent.pt").read_bytes() != before["agent.pt"]  # the new run's
    assert (run / "notes.txt").read_text() == "mine"  # and nothing but the old run's files went


def test_a_new_es_run_refuses_a_folder_that_holds_a_run(tmp_path):
    train_es(tiny_es_agent(), ENV_ID, tiny_es(), checkpoint_dir=tmp_path)
    with pytest.raises(RunExistsError, match="already holds a run"):
        train_es(tiny_es_agent(), ENV_ID, tiny_es(), checkpoint_dir=tmp_path)
    train_es(tiny_es_agent(), ENV_ID, tiny_es(), checkpoint_dir=tmp_path, overwrite=True)


# ----------------------------------------------------------------------------- damaged checkpoints
@pytest.mark.parametrize("name", ["replay_buffer.npz", "rng_state.npz", "agent.pt", "result.json"])
def test_a_missing_file_is_refused_by_name(run, name):
    (run / name).unlink()
    with pytest.raises(CheckpointError, match=f"{name} is missing.*--overwrite"):
        resume(run)


@pytest.mark.parametrize("name", ["replay_buffer.npz", "rng_state.npz", "agent.pt", "result.json"])
def test_a_changed_file_is_refused_by_name(run, name):
    data = bytearray((run / name).read_bytes())
    middle = len(data) // 2
    data[middle : middle + 4096] = bytes(b ^ 0xFF for b in data[middle : middle + 4096])  # 4 KB flipped, same size
    (run / name).write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match=f"{name} has changed"):
        resume(run)


def test_a_checkpoint_without_its_marker_is_incomplete(run):
    (run / "state.json").unlink()
    with pytest.raises(CheckpointError, match="incomplete.*state.json"):
        resume(run)
    with pytest.raises(RunExistsError):  # and still a run that a new one does not overwrite
        train(tiny_agent(), options=OPTIONS, checkpoint_dir=run, progress_bar=False)


def test_resume_of_a_folder_that_does_not_exist(tmp_path):
    with pytest.raises(CheckpointError, match="does not exist.*without --resume"):
        resume(tmp_path / "nowhere")


def test_an_undamaged_checkpoint_resumes(run):
    assert resume(run).episodes == 3 and read_checkpoint(run)["episodes"] == 3


# ----------------------------------------------------------------------------- no pickles
def test_nothing_in_a_checkpoint_is_a_pickle(run):
    th.load(run / "agent.pt", weights_only=True)
    for name in ("replay_buffer.npz", "rng_state.npz"):
        with np.load(run / name, allow_pickle=False) as data:
            for key in data.files:
                data[key]  # an object array would raise here


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")
def test_a_pickle_in_place_of_a_checkpoint_file_runs_no_code(run, tmp_path):
    flag = tmp_path / "payload-ran"

    class Payload:
        def __reduce__(self):
            return (open, (str(flag), "w"))

    (run / "agent.pt").write_bytes(pickle.dumps(Payload()))
    with pytest.raises(CheckpointError):
        resume(run)  # refused by its sha256 first
    # even with its record rewritten to match, the file is read without unpickling
    from course_lib.training.checkpoints import restore_agent

    with pytest.raises(CheckpointError, match="cannot be read"):
        restore_agent(tiny_agent(), run / "agent.pt")
    assert not flag.exists()


def test_the_replay_buffer_file_holds_only_its_filled_part(run):
    agent = tiny_agent()
    full = sum(getattr(agent.replay_buffer, k).nbytes for k in ("observations", "next_observations", "actions"))
    size = (run / "replay_buffer.npz").stat().st_size
    assert size < full / 20  # 100 transitions of a 10,000-transition buffer


def test_trees_keep_generators_arrays_and_tuples(tmp_path):
    tree = {"numpy": np.random.get_state(), "torch": th.get_rng_state(), "big": 2**100, "none": None, "nan": float("nan")}
    save_tree(tmp_path / "t.npz", tree)
    back = load_tree(tmp_path / "t.npz")
    assert back["numpy"][0] == "MT19937" and np.array_equal(back["numpy"][1], tree["numpy"][1])
    assert th.equal(back["torch"], tree["torch"]) and back["big"] == 2**100 and back["none"] is None
    with pytest.raises(TypeError, match="cannot be stored"):
        save_tree(tmp_path / "u.npz", {"x": object()})


# ----------------------------------------------------------------------------- writing
def test_an_unwritable_run_folder_is_found_before_training(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    agent = tiny_agent()
    with pytest.raises(CheckpointError, match="Cannot write to the run folder.*--run-dir"):
        train(agent, options=OPTIONS, checkpoint_dir=blocker / "run", progress_bar=False)
    assert agent.num_timesteps == 0  # nothing was trained for nothing
    with pytest.raises(CheckpointError, match="Cannot write"):
        train_es(tiny_es_agent(), ENV_ID, tiny_es(), checkpoint_dir=blocker / "run")


def test_a_full_disk_keeps_the_last_checkpoint_and_training_goes_on(tmp_path, monkeypatch):
    calls = {"n": 0}
    real = callbacks_module.save_replay_buffer

    def fills_the_disk(buffer, path):
        calls["n"] += 1
        if calls["n"] >= 2:  # the second checkpoint on
            path.write_bytes(b"x" * 4096)
            raise OSError(errno.ENOSPC, "No space left on device")
        real(buffer, path)

    monkeypatch.setattr(callbacks_module, "save_replay_buffer", fills_the_disk)
    options = TrainingOptions(**{**OPTIONS.as_dict(), "max_episodes": 3})
    with pytest.warns(CheckpointWarning, match="disk is full.*training goes on"):
        result = train(tiny_agent(), options=options, checkpoint_dir=tmp_path, progress_bar=False)
    assert result.episodes == 3  # training went on
    assert not (tmp_path / "tmp").exists()  # nothing half-written keeps the disk full
    assert read_checkpoint(tmp_path)["episodes"] == 1  # the checkpoint that could be written stands
    monkeypatch.setattr(callbacks_module, "save_replay_buffer", real)
    assert resume(tmp_path, episodes=2).episodes == 2


def test_the_final_agent_is_saved_elsewhere_when_its_folder_cannot_be_written(tmp_path, monkeypatch):
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path / "system-tmp"))
    (tmp_path / "system-tmp").mkdir()
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    agent = tiny_agent()
    with pytest.warns(CheckpointWarning, match="saved to .*instead"):
        folder = save_final(agent, TrainingResult(), blocker / "run")
    assert folder.parent == tmp_path / "system-tmp" and (folder / "final.zip").is_file()
    assert (folder / "final.result.json").is_file()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert save_final(agent, TrainingResult(), tmp_path / "ok") == tmp_path / "ok"
