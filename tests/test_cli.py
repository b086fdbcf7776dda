import json
import subprocess
import sys

import pytest

from course_lib.__main__ import main


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "course_lib", *args], capture_output=True, text=True, timeout=300)


def test_help_lists_the_commands():
    out = run_cli("--help")
    assert out.returncode == 0
    for word in ("train", "baseline", "simulate", "evaluate", "list"):
        assert word in out.stdout
    train_help = run_cli("train", "--help").stdout
    assert "--seed" in train_help and "--resume" in train_help and "--publish" in train_help
    assert "--until-bar" in train_help and "--confirm" in train_help


def test_unknown_lesson_is_a_clear_error():
    out = run_cli("train", "bogus", "--seed", "0")
    assert out.returncode != 0
    assert "unknown lesson 'bogus'" in out.stderr and "watertank" in out.stderr


def test_confirm_needs_until_bar_and_a_non_negative_count(tmp_path, capsys):
    run = ["train", "watertank", "--seed", "0", "--run-dir", str(tmp_path / "run"), "--no-progress"]
    with pytest.raises(SystemExit, match="give --until-bar as well"):
        main([*run, "--confirm", "10"])
    with pytest.raises(SystemExit) as exc:
        main([*run, "--until-bar", "--confirm", "-3"])
    assert exc.value.code == 2 and "--confirm: give a whole number of at least 0, not '-3'" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()  # refused before any training


def test_list(capsys):
    assert main(["list"]) == 0
    assert "course_lib/WaterTank-v0" in capsys.readouterr().out


def test_simulate_and_evaluate_pretrained(capsys, tmp_path):
    assert main(["simulate", "watertank", "--plot", str(tmp_path / "run.png")]) == 0
    out = capsys.readouterr().out
    assert '"meets_requirement": true' in out
    assert (tmp_path / "run.png").stat().st_size > 10_000
    assert main(["evaluate", "watertank"]) == 0
    assert "PASSED" in capsys.readouterr().out


def test_evaluate_untrained_fails_the_bar(capsys):
    assert main(["evaluate", "watertank", "--agent", "untrained"]) == 1
    assert "FAILED" in capsys.readouterr().out


def test_short_training_run_and_resume(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("COURSE_SHORT", "1")
    run_dir = tmp_path / "run"
    assert main(["train", "watertank", "--seed", "0", "--run-dir", str(run_dir), "--no-progress"]) == 0
    assert (run_dir / "final.zip").is_file() and (run_dir / "state.json").is_file()
    assert main(["train", "watertank", "--seed", "0", "--run-dir", str(run_dir), "--no-progress", "--resume"]) == 0
    out = capsys.readouterr().out
    assert "trained earlier, loaded" in out and "3 episodes" in out  # a finished recipe is not trained again
    with pytest.raises(SystemExit, match="short mode"):
        main(["train", "watertank", "--seed", "0", "--run-dir", str(run_dir), "--no-progress", "--publish"])
    before = (run_dir / "final.zip").read_bytes()
    with pytest.raises(SystemExit, match="already holds a run.*--resume.*--overwrite"):  # never overwritten unasked
        main(["train", "watertank", "--seed", "1", "--run-dir", str(run_dir), "--no-progress"])
    assert (run_dir / "final.zip").read_bytes() == before
    with pytest.raises(SystemExit, match="holds the run of seed 0.*--seed 0"):
        main(["train", "watertank", "--seed", "5", "--run-dir", str(run_dir), "--no-progress", "--resume"])
    assert main(["train", "watertank", "--seed", "1", "--run-dir", str(run_dir), "--no-progress", "--overwrite"]) == 0
    assert (run_dir / "final.zip").read_bytes() != before
    assert json.loads((run_dir / "state.json").read_text())["seed"] == 1


def test_td3_baseline_of_the_es_lesson(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("COURSE_SHORT", "1")
    out = tmp_path / "td3.json"
    assert (
        main(["baseline", "biped", "--steps", "200", "--run-dir", str(tmp_path / "run"), "--output", str(out), "--no-progress"])
        == 0
    )
    from course_lib.training import TrainingResult

    result = TrainingResult.load(out)
    assert result.total_steps >= 200 and "GlobalStepCount" in result.stop_reason
    assert result.info["command"].startswith("python -m course_lib baseline biped --steps 200")
    with pytest.raises(SystemExit, match="no plain-TD3 baseline"):
        main(["baseline", "watertank", "--steps", "10"])
    with pytest.raises(SystemExit) as exc:
        main(["baseline", "biped", "--steps", "0"])
    assert exc.value.code == 2 and "--steps: give a whole number of at least 1, not '0'" in capsys.readouterr().err
    with pytest.raises(SystemExit, match="--workers and --ray-address are for the ES-TD3 lessons"):
        main(["train", "watertank", "--workers", "2"])
    with pytest.raises(SystemExit, match="--workers and --ray-address are for the ES-TD3 lessons"):
        main(["train", "watertank", "--ray-address", "127.0.0.1:6379"])


def test_the_quadrupeds_warm_start_is_a_stage_of_the_es_loop(tmp_path, monkeypatch, capsys):
    from course_lib.lessons import LESSONS, Lesson
    from course_lib.training import ESResult

    monkeypatch.setenv("COURSE_SHORT", "1")
    asked = []  # the bar at the end (200 full episodes of a walker) is not what this test is about

    def check(self, agent, episodes=None, seed=0, stop_early=False, **kwargs):
        asked.append(type(agent).__name__)
        return {"passed": False, "episodes": 0}

    monkeypatch.setattr(type(LESSONS["quadruped"]), "check", check)  # the quadruped's record's class
    lesson_config = Lesson.load_config

    def small_buffer(self):  # the checkpoints would write a 1e6-transition buffer (~400 MB)
        config = lesson_config(self)
        config["agent"]["buffer_size"] = 10_000
        return config

    monkeypatch.setattr(Lesson, "load_config", small_buffer)
    run_dir = tmp_path / "stage2"
    walker = "pretrained/stages/quadruped_ddpg_original_reward.zip"
    argv = ["train", "quadruped", "--seed", "0", "--init-from", walker, "--run-dir", str(run_dir), "--no-progress"]
    assert main([*argv, "--workers", "0"]) == 0
    out = capsys.readouterr().out
    assert "Generation" in out and "generations" in out  # the ES loop's report, not SB3's episodes
    result = ESResult.load(run_dir / "final.result.json")
    assert 1 <= result.num_generations <= 2 and result.total_steps > 0
    assert asked == ["CourseESDDPG"]  # the loop's mean policy, in the lesson's DDPG agent built as the ES loop's
    with pytest.raises(SystemExit, match="trains one agent on one env"):  # stage 1 is plain DDPG
        main(["train", "quadruped", "--original-reward", "--workers", "0", "--run-dir", str(tmp_path / "stage1")])


class _Captured(Exception):
    """Stops the CLI at the start of ES training, once the trainer has been looked at."""


@pytest.mark.parametrize("original_reward", [False, True], ids=["course-reward", "original-reward"])
def test_the_es_workers_build_the_lessons_env(tmp_path, monkeypatch, original_reward):
    """The envs that evaluate an ES population are the lesson's: its record's env_kwargs, then
    the command line's (--original-reward's), as ``lesson.make_env`` merges them."""
    import dataclasses

    from course_lib.lessons import LESSONS
    from course_lib.training import ESTrainer

    monkeypatch.setenv("COURSE_SHORT", "1")
    record = {"stance_feedforward": True, "fall_penalty": 7.5}  # the biped's defaults: False, 200
    lesson = dataclasses.replace(LESSONS["biped"], env_kwargs=record)
    monkeypatch.setitem(LESSONS, "biped", lesson)
    seen = {}

    def look(trainer, resume=False, overwrite=False, expect_seed=None):
        seen["env_fn"], seen["agent_env"] = trainer.env_fn, trainer.agent.get_env().envs[0]
        raise _Captured

    monkeypatch.setattr(ESTrainer, "train", look)
    argv = ["train", "biped", "--workers", "0", "--run-dir", str(tmp_path / "run"), "--no-progress"]
    with pytest.raises(_Captured):
        main([*argv, "--original-reward"] if original_reward else [*argv, "--until-bar"])  # one stage, on either reward
    cli = dict(lesson.original_reward) if original_reward else {}
    expected = {**record, **cli}  # --original-reward's fall_penalty=0 wins over the record's
    env, reference = seen["env_fn"](), lesson.make_env(**cli)
    try:
        assert env.unwrapped.stance_feedforward is True
        assert env.unwrapped.fall_penalty == (0.0 if original_reward else 7.5)
        assert {k: env.spec.kwargs[k] for k in expected} == expected
        assert env.spec.kwargs == reference.spec.kwargs
        assert seen["agent_env"].unwrapped.spec.kwargs == env.spec.kwargs  # the agent's own env: the same
    finally:
        env.close()
        reference.close()


def test_simulate_every_lesson_with_a_figure(capsys, tmp_path):
    from course_lib.lessons import published_lessons

    for name in published_lessons():
        figure = tmp_path / f"{name}.png"
        assert main(["simulate", name, "--plot", str(figure)]) == 0
        assert '"return"' in capsys.readouterr().out
        assert figure.stat().st_size > 10_000


def test_unpublished_lesson_says_how_to_train(capsys):
    from course_lib.lessons import LESSONS

    for name, lesson in LESSONS.items():
        if not lesson.published:
            with pytest.raises(SystemExit, match=f"train {name} --seed 0"):
                main(["simulate", name])


def test_resume_from_a_corrupted_checkpoint_names_the_file_and_what_to_do(tmp_path, monkeypatch, capsys):
    from course_lib.__main__ import main

    monkeypatch.setenv("COURSE_SHORT", "1")
    run_dir = tmp_path / "run"
    assert main(["train", "watertank", "--seed", "0", "--run-dir", str(run_dir), "--no-progress"]) == 0
    for name in ("final.zip", "final.result.json", "stage.json"):  # as if interrupted after its last checkpoint
        (run_dir / name).unlink()
    agent_file = run_dir / "agent.pt"
    whole = agent_file.read_bytes()
    agent_file.write_bytes(whole[: len(whole) // 2])  # cut short
    with pytest.raises(SystemExit) as exc:
        main(["train", "watertank", "--seed", "0", "--run-dir", str(run_dir), "--resume", "--no-progress"])
    message = str(exc.value)
    assert str(agent_file) in message and "has changed" in message and "--overwrite" in message
    agent_file.write_bytes(whole)
    (run_dir / "replay_buffer.npz").unlink()
    with pytest.raises(SystemExit, match="replay_buffer.npz is missing"):
        main(["train", "watertank", "--seed", "0", "--run-dir", str(run_dir), "--resume", "--no-progress"])
