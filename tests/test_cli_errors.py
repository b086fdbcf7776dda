"""The command line's answer to a user's mistake: a non-zero exit, one line on stderr that says
what to do, and no traceback (tracebacks are for bugs)."""

import importlib.util
import os
import pathlib
import signal
import socket
import subprocess
import sys
import time
import zipfile

import pytest
import torch

import course_lib.cli.parser as cli  # build_parser binds each command to its function: patch them here
from course_lib.__main__ import main
from course_lib.torch_setup import THREADS_VARIABLE, environment_threads

HAS_RAY = importlib.util.find_spec("ray") is not None


def cli_error(capsys, argv) -> tuple[int, str]:
    """Run ``main(argv)``, which must exit: its exit code and what a shell would show on stderr."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    code, err = exc.value.code, capsys.readouterr().err
    if isinstance(code, str):  # Python prints a SystemExit's message on stderr and exits with 1
        code, err = 1, err + code + "\n"
    return code, err


def assert_one_line(code: int, err: str, *words: str) -> str:
    assert code not in (0, None), err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def run_cli(*args, env=None, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "course_lib", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, **(env or {})},
    )


def assert_process_one_line(out: subprocess.CompletedProcess, *words: str) -> str:
    assert "Traceback" not in out.stdout + out.stderr, out.stderr
    return assert_one_line(out.returncode, out.stderr, *words)


@pytest.fixture
def torch_threads():
    """Put torch's thread count back after a test that lets the CLI set it."""
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


# ----------------------------------------------------------------------------- numeric options
@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["train", "watertank", "--seed", "-1"], "--seed"),
        (["train", "watertank", "--seed", str(2**32)], "--seed"),
        (["simulate", "watertank", "--seed", "abc"], "--seed"),
        (["train", "watertank", "--threads", "0"], "--threads"),
        (["simulate", "watertank", "--threads", "100000"], "--threads"),
        (["train", "watertank", "--max-episodes", "-5"], "--max-episodes"),
        (["train", "watertank", "--max-episodes", "0"], "--max-episodes"),
        (["train", "watertank", "--max-episodes", "1.5"], "--max-episodes"),
        (["evaluate", "watertank", "--episodes", "-3"], "--episodes"),
        (["evaluate", "watertank", "--episodes", "0"], "--episodes"),
        (["train", "biped", "--workers", "-1"], "--workers"),
        (["train", "watertank", "--until-bar", "--confirm", "-1"], "--confirm"),
        (["baseline", "biped", "--steps", "0"], "--steps"),
    ],
)
def test_numeric_options_are_checked_by_the_parser(capsys, tmp_path, argv, option):
    run_dir = tmp_path / "run"
    extra = ["--run-dir", str(run_dir)] if argv[0] in ("train", "baseline") else []
    code, err = cli_error(capsys, [*argv, *extra])
    line = assert_one_line(code, err, f"argument {option}:", "give a whole number", f"`python -m course_lib {argv[0]} --help`")
    assert code == 2  # argparse's usage error
    assert repr(argv[argv.index(option) + 1]) in line  # the value given
    assert not run_dir.exists()


def test_a_usage_error_in_a_subprocess_is_one_line():
    out = run_cli("train", "watertank", "--seed", "-1")
    assert out.returncode == 2
    assert_process_one_line(out, "--seed", "from 0 to 4294967295", "not '-1'")
    assert_process_one_line(run_cli(), "required")  # no command at all


def test_given_counts_are_used_even_when_small(capsys):
    assert main(["evaluate", "watertank", "--episodes", "1"]) == 0
    assert '"episodes": 1,' in capsys.readouterr().out


# ----------------------------------------------------------------------------- COURSE_TORCH_THREADS
@pytest.mark.parametrize("value", ["abc", "0", "-2", "2.5", "5000"])
@pytest.mark.parametrize(
    "argv",
    [
        ["list"],
        ["simulate", "watertank"],
        ["evaluate", "watertank"],
        ["train", "watertank"],
        ["baseline", "biped", "--steps", "10"],
    ],
)
def test_a_bad_thread_variable_is_one_line_for_every_command(capsys, monkeypatch, tmp_path, torch_threads, argv, value):
    monkeypatch.setenv(THREADS_VARIABLE, value)
    run_dir = tmp_path / "run"
    extra = ["--run-dir", str(run_dir)] if argv[0] in ("train", "baseline") else []
    code, err = cli_error(capsys, [*argv, *extra])
    assert_one_line(code, err, f"{THREADS_VARIABLE}={value!r}", "whole number from 1 to 1024", "unset it")
    assert not run_dir.exists()


def test_a_bad_thread_variable_in_a_subprocess_is_one_line():
    out = run_cli("list", env={THREADS_VARIABLE: "abc"})
    assert out.returncode == 1 and out.stdout == ""
    assert_process_one_line(out, f"{THREADS_VARIABLE}='abc'")


def test_the_thread_variable_is_the_default_of_threads(capsys, monkeypatch, torch_threads):
    monkeypatch.setenv(THREADS_VARIABLE, "2")
    assert main(["evaluate", "watertank", "--episodes", "1"]) == 0
    assert torch.get_num_threads() == 2
    assert main(["evaluate", "watertank", "--episodes", "1", "--threads", "1"]) == 0  # the option wins
    assert torch.get_num_threads() == 1
    monkeypatch.setenv(THREADS_VARIABLE, "bad")
    assert main(["evaluate", "watertank", "--episodes", "1", "--threads", "1"]) == 0  # and the variable is not read
    monkeypatch.setenv(THREADS_VARIABLE, "")
    assert environment_threads() == 1  # empty: unset
    capsys.readouterr()


# ----------------------------------------------------------------------------- --agent and --init-from
@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (
            ["evaluate", "watertank", "--agent", "pretrained/quadruped_ddpg.zip"],
            ["is a DDPG agent for observation (44,), action (8,)", "not an agent of lesson 'watertank' (TD3, observation (6,)"],
        ),
        (
            ["simulate", "quadruped", "--agent", "pretrained/watertank_td3.zip"],
            ["is a TD3 agent for observation (6,), action (1,)", "not an agent of lesson 'quadruped' (DDPG"],
        ),
        (
            ["evaluate", "ball_balance", "--agent", "pretrained/biped_es_td3.zip"],
            ["is a TD3 agent for observation (29,), action (6,)", "not an agent of lesson 'ball_balance' (SAC"],
        ),
        (
            ["simulate", "biped", "--agent", "pretrained/ball_balance_sac.zip"],
            ["is a SAC agent for observation (22,), action (2,)", "not an agent of lesson 'biped' (TD3"],
        ),
    ],
)
def test_an_agent_of_another_lesson_is_refused(capsys, argv, words):
    code, err = cli_error(capsys, argv)
    assert_one_line(code, err, "--agent", *words, "python -m course_lib train")


def test_an_agent_of_another_lesson_in_a_subprocess_is_one_line():
    out = run_cli("evaluate", "watertank", "--agent", "pretrained/quadruped_ddpg.zip")
    assert_process_one_line(out, "is a DDPG agent", "not an agent of lesson 'watertank'")


def test_a_broken_agent_file_is_refused(capsys, tmp_path):
    cut = tmp_path / "cut.zip"
    cut.write_bytes(open("pretrained/watertank_td3.zip", "rb").read()[:5000])
    text = tmp_path / "notes.zip"
    text.write_text("not an agent")
    empty = tmp_path / "empty.zip"
    with zipfile.ZipFile(empty, "w") as archive:
        archive.writestr("readme.txt", "nothing here")
    for path in (cut, text, empty):
        code, err = cli_error(capsys, ["evaluate", "watertank", "--agent", str(path)])
        assert_one_line(code, err, f"--agent {path} is not a readable agent file", "pass a .zip")
    code, err = cli_error(capsys, ["simulate", "watertank", "--agent", str(tmp_path)])
    assert_one_line(code, err, f"{tmp_path} is a folder")
    code, err = cli_error(capsys, ["simulate", "watertank", "--agent", str(tmp_path / "missing.zip")])
    assert_one_line(code, err, "does not exist")


def test_the_lessons_own_agent_file_is_accepted(capsys):
    assert main(["simulate", "watertank", "--agent", "pretrained/watertank_td3.zip"]) == 0
    assert '"return"' in capsys.readouterr().out


def test_init_from_checks_the_file_before_training(capsys, tmp_path):
    run_dir = tmp_path / "run"
    argv = ["train", "watertank", "--run-dir", str(run_dir), "--no-progress", "--init-from"]
    code, err = cli_error(capsys, [*argv, "pretrained/quadruped_ddpg.zip"])
    assert_one_line(code, err, "--init-from pretrained/quadruped_ddpg.zip is a DDPG agent", "lesson 'watertank'")
    code, err = cli_error(capsys, [*argv, str(tmp_path / "missing.zip")])
    assert_one_line(code, err, "--init-from", "does not exist")
    broken = tmp_path / "broken.zip"
    broken.write_text("x")
    code, err = cli_error(capsys, [*argv, str(broken)])
    assert_one_line(code, err, "is not a readable agent file")
    assert not run_dir.exists()


# ----------------------------------------------------------------------------- --ray-address
def free_loopback_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # nothing listens there once the socket is closed


@pytest.mark.skipif(not HAS_RAY, reason="Ray is an optional dependency")
def test_an_unreachable_ray_cluster_fails_at_once_in_one_line(tmp_path):
    run_dir = tmp_path / "run"
    for port in (1, free_loopback_port()):
        address = f"127.0.0.1:{port}"
        t0 = time.perf_counter()
        out = run_cli("train", "biped", "--ray-address", address, "--run-dir", str(run_dir), "--no-progress")
        assert time.perf_counter() - t0 < 30  # the TCP check, not Ray's minutes of retries (the imports take most)
        assert_process_one_line(out, f"Cannot reach a Ray cluster at '{address}', named by --ray-address", "ray start --head")
    assert not run_dir.exists()


@pytest.mark.skipif(not HAS_RAY, reason="Ray is an optional dependency")
@pytest.mark.parametrize("address", ["nonsense", "127.0.0.1:70000", "127.0.0.1:http"])
def test_a_malformed_ray_address_is_one_line(capsys, tmp_path, address):
    code, err = cli_error(capsys, ["train", "biped", "--ray-address", address, "--run-dir", str(tmp_path / "run")])
    assert_one_line(code, err, f"{address!r}", "is not HOST:PORT", "ray start --head")


def test_the_ray_address_check_is_a_tcp_connect():
    from course_lib.training.es_rl.workers import check_ray_address

    t0 = time.perf_counter()
    with pytest.raises(ConnectionError, match="Cannot reach a Ray cluster at '127.0.0.1:1', named by the address argument"):
        check_ray_address("127.0.0.1:1")
    assert time.perf_counter() - t0 < 10
    with socket.socket() as listening:
        listening.bind(("127.0.0.1", 0))
        listening.listen()
        address = f"127.0.0.1:{listening.getsockname()[1]}"
        assert check_ray_address(address) == address
        assert check_ray_address(f"ray://{address}") == f"ray://{address}"
    assert check_ray_address("local") is None and check_ray_address("auto") == "auto"


@pytest.mark.parametrize("address", ["nonsense", "127.0.0.1:70000"])
def test_a_malformed_ray_address_variable_is_one_line(capsys, monkeypatch, tmp_path, address):
    """$RAY_ADDRESS is the default of --ray-address for the ES lessons, checked as it is."""
    monkeypatch.setenv("RAY_ADDRESS", address)
    run_dir = tmp_path / "run"
    code, err = cli_error(capsys, ["train", "biped", "--run-dir", str(run_dir), "--no-progress"])
    assert_one_line(code, err, f"RAY_ADDRESS={address!r} is not a Ray cluster address", "HOST:PORT", "unset it")
    assert not run_dir.exists()


@pytest.mark.skipif(not HAS_RAY, reason="Ray is an optional dependency")
def test_an_unreachable_ray_address_variable_is_one_line(capsys, monkeypatch, tmp_path):
    address = f"127.0.0.1:{free_loopback_port()}"
    monkeypatch.setenv("RAY_ADDRESS", address)
    run_dir = tmp_path / "run"
    code, err = cli_error(capsys, ["train", "biped", "--run-dir", str(run_dir), "--no-progress"])
    assert_one_line(code, err, f"Cannot reach a Ray cluster at '{address}', named by $RAY_ADDRESS", "unset RAY_ADDRESS")
    assert not run_dir.exists()


class _Captured(Exception):
    """Stops the CLI at the start of ES training, once the trainer's options have been looked at."""


@pytest.mark.skipif(not HAS_RAY, reason="Ray is an optional dependency")
def test_the_ray_address_variable_is_the_default_of_ray_address(monkeypatch, tmp_path):
    from course_lib.training import ESTrainer

    monkeypatch.setenv("COURSE_SHORT", "1")
    seen = []

    def look(trainer, resume=False, overwrite=False, expect_seed=None):
        seen.append((trainer.options.parallel_backend, trainer.options.ray_address))
        raise _Captured

    monkeypatch.setattr(ESTrainer, "train", look)
    with socket.socket() as listening:
        listening.bind(("127.0.0.1", 0))
        listening.listen()
        address = f"127.0.0.1:{listening.getsockname()[1]}"
        monkeypatch.setenv("RAY_ADDRESS", address)
        for argv in (["train", "biped"], ["train", "biped", "--ray-address", "auto"], ["train", "biped", "--workers", "3"]):
            with pytest.raises(_Captured):
                main([*argv, "--run-dir", str(tmp_path / "run"), "--no-progress"])
    assert seen == [("ray", address), ("ray", "auto"), ("ray", address)]  # the option wins over the variable


def test_the_ray_address_variable_is_not_read_for_one_agent_on_one_env(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("COURSE_SHORT", "1")
    monkeypatch.setenv("RAY_ADDRESS", "nonsense")  # Ray's business, not the lesson's
    assert main(["train", "watertank", "--max-episodes", "1", "--run-dir", str(tmp_path / "run"), "--no-progress"]) == 0
    capsys.readouterr()


# ----------------------------------------------------------------------------- the other settings
@pytest.mark.parametrize(
    "argv", [["train", "watertank"], ["train", "biped", "--workers", "0"], ["baseline", "biped", "--steps", "10"]]
)
def test_a_bad_short_mode_variable_is_one_line(capsys, monkeypatch, tmp_path, argv):
    monkeypatch.setenv("COURSE_SHORT", "sometimes")
    run_dir = tmp_path / "run"
    code, err = cli_error(capsys, [*argv, "--run-dir", str(run_dir), "--no-progress"])
    assert_one_line(code, err, "COURSE_SHORT='sometimes' is neither on nor off", "set it to 1 or 0, or unset it")
    assert not run_dir.exists()


def test_a_pretrained_folder_that_is_a_file_is_one_line(capsys, monkeypatch, tmp_path):
    folder = tmp_path / "agents"
    folder.write_text("")
    monkeypatch.setenv("COURSE_PRETRAINED_DIR", str(folder))
    code, err = cli_error(capsys, ["simulate", "watertank"])
    assert_one_line(code, err, f"COURSE_PRETRAINED_DIR={str(folder)!r} is a file, not a folder", "unset it")
    run_dir = tmp_path / "run"
    code, err = cli_error(capsys, ["train", "watertank", "--publish", "--run-dir", str(run_dir), "--no-progress"])
    assert_one_line(code, err, "COURSE_PRETRAINED_DIR=", "is a file, not a folder")
    assert not run_dir.exists()  # refused before training, not after


def test_a_bad_short_mode_variable_in_a_subprocess_is_one_line(tmp_path):
    out = run_cli("train", "watertank", "--run-dir", str(tmp_path / "run"), env={"COURSE_SHORT": "2"})
    assert out.returncode == 1 and out.stdout == ""
    assert_process_one_line(out, "COURSE_SHORT='2'")


# ----------------------------------------------------------------------------- Ctrl-C
def test_ctrl_c_during_training_says_how_to_resume(tmp_path):
    from course_lib.training.checkpoints import checkpoint_exists

    run_dir = tmp_path / "run"
    env = {k: v for k, v in os.environ.items() if k != "COURSE_SHORT"}  # a full-length run, interrupted
    # the ball's SAC: hundreds of episodes before its stop value (the water tank's may stop within 10)
    argv = ["train", "ball_balance", "--seed", "0", "--max-episodes", "100000", "--run-dir", str(run_dir), "--no-progress"]
    process = subprocess.Popen(
        [sys.executable, "-m", "course_lib", *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )
    try:
        deadline = time.monotonic() + 240
        while not checkpoint_exists(run_dir) and process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.5)
        assert process.poll() is None, process.communicate()
        assert checkpoint_exists(run_dir), "no checkpoint was written in time"
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 130, err
    assert "Traceback" not in out + err and "KeyboardInterrupt" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0] == (
        f"interrupted; the last checkpoint is in {run_dir}: continue with `python -m course_lib train ball_balance --seed 0 "
        f"--max-episodes 100000 --run-dir {run_dir} --no-progress --resume`"
    )


def test_ctrl_c_in_the_other_commands_is_one_line(capsys, monkeypatch):
    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "cmd_evaluate", interrupted)
    assert main(["evaluate", "watertank"]) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines() == ["interrupted: nothing was saved; run the command again to start over."]


# ----------------------------------------------------------------------------- files
def test_a_figure_that_cannot_be_written_is_refused_before_the_episode(capsys, tmp_path):
    for plot, words in (
        (tmp_path / "run.xyz", ["end the file name with .png, .svg or .pdf"]),
        (tmp_path / "missing" / "run.png", ["the folder", "does not exist"]),
        (tmp_path, ["is a folder"]),
    ):
        code, err = cli_error(capsys, ["simulate", "watertank", "--plot", str(plot)])
        assert_one_line(code, err, f"--plot {plot}", *words)


def test_baseline_paths_are_checked_before_training(capsys, tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    code, err = cli_error(capsys, ["baseline", "biped", "--steps", "10", "--output", str(tmp_path)])
    assert_one_line(code, err, f"--output {tmp_path} is a folder")
    code, err = cli_error(capsys, ["baseline", "biped", "--steps", "10", "--run-dir", str(a_file)])
    assert_one_line(code, err, f"--run-dir {a_file} is a file")


def test_a_file_system_error_is_one_line(capsys, monkeypatch):
    def denied(args):
        raise PermissionError(13, "Permission denied", "/nowhere/run.png")

    monkeypatch.setattr(cli, "cmd_list", denied)
    code, err = cli_error(capsys, ["list"])
    assert_one_line(code, err, "cannot use /nowhere/run.png: Permission denied")


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid`` (Linux's /proc)."""
    found = []
    for stat in pathlib.Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _running(pid: int) -> bool:
    """Is ``pid`` a live process (not gone, not a zombie waiting for its parent)?"""
    try:
        return pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.slow
@pytest.mark.skipif(not pathlib.Path("/proc/self/stat").exists(), reason="reads processes from Linux's /proc")
def test_ctrl_c_in_a_terminal_stops_the_es_workers_without_their_tracebacks(tmp_path):
    """A terminal's Ctrl-C reaches the whole process group, the evaluation workers included."""
    run_dir = tmp_path / "run"
    env = {k: v for k, v in os.environ.items() if k != "COURSE_SHORT"}
    argv = ["train", "biped", "--seed", "0", "--workers", "2", "--run-dir", str(run_dir), "--no-progress"]
    process = subprocess.Popen(
        [sys.executable, "-m", "course_lib", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,  # its own process group, as a terminal gives a command
    )
    try:
        deadline = time.monotonic() + 120
        while len(_children(process.pid)) < 2 and process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.5)
        assert process.poll() is None, process.communicate()
        time.sleep(5)  # the workers started and evaluating
        workers = _children(process.pid)
        os.killpg(process.pid, signal.SIGINT)
        out, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.communicate()
    assert process.returncode == 130, err
    assert "Traceback" not in out + err and "KeyboardInterrupt" not in err, err
    assert len(err.strip().splitlines()) == 1 and err.startswith("interrupted"), err
    time.sleep(1)
    assert len(workers) >= 2 and not [pid for pid in workers if _running(pid)]  # none left behind
