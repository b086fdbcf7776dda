"""benchmarks/updates.py in a smoke run on the cheapest lesson: the plain reference update computes
finite losses on the agent's networks, its FLOP count is the one torch counts, the split covers
the whole update and the report has every column. Structure only: no speed is asserted."""

import importlib.util
import math
import pathlib
import sys

import pytest
import torch
from torch.utils.flop_counter import FlopCounterMode

from course_lib.lessons import LESSONS

LESSON = "watertank"


def _load_benchmark():
    path = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "updates.py"
    spec = importlib.util.spec_from_file_location("benchmark_updates", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up by name
    sys.path.insert(0, str(path.parent))  # its sibling modules (update_plain, ...), as when run as a script
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(path.parent))
    return module


updates = _load_benchmark()
TINY = updates.Budget("test", updates=2, repeats=1, gemm_repeats=1, thread_check_updates=2)


@pytest.fixture(scope="module")
def built():
    agent, algorithm = updates.build(LESSONS[LESSON])
    return agent, algorithm


def test_buffer_is_filled_without_updates(built):
    agent, _ = built
    assert agent.replay_buffer.pos == agent.learning_starts + agent.batch_size
    assert agent._n_updates == 0


def test_plain_update_uses_the_agents_networks(built):
    agent, algorithm = built
    plain = updates.PlainUpdate(agent, algorithm)
    obs, actions = plain.data[0][:5], plain.data[1][:5]
    with torch.no_grad():
        expected = agent.critic(obs, actions)
        assert all(torch.allclose(q(obs, actions), e) for q, e in zip(plain.critics, expected, strict=True))
        assert torch.allclose(plain.actor(obs), agent.actor(obs))
    losses = {}
    for _ in range(plain.policy_delay):
        losses.update(plain.step())
    assert set(losses) == {"critic", "actor"}
    assert all(math.isfinite(float(value)) for value in losses.values())


def test_flop_count_is_torchs(built):
    agent, algorithm = built
    plain = updates.PlainUpdate(agent, algorithm)
    with FlopCounterMode(display=False) as counter:
        for _ in range(plain.policy_delay):
            plain.step()
    assert updates.update_flops(plain) == counter.get_total_flops() / plain.policy_delay
    with FlopCounterMode(display=False) as counter:
        agent.train(gradient_steps=plain.policy_delay, batch_size=agent.batch_size)
    course = counter.get_total_flops() / plain.policy_delay
    assert updates.update_flops(plain) <= course <= 1.01 * updates.update_flops(plain)


def test_split_restores_the_agent(built):
    agent, _ = built
    timer = updates.Timer()
    backward, sample = torch.Tensor.backward, agent.replay_buffer.sample
    with updates.instrumented(agent, timer):
        agent.train(gradient_steps=2, batch_size=agent.batch_size)
    assert torch.Tensor.backward is backward and agent.replay_buffer.sample == sample
    assert "forward" not in agent.critic.__dict__ and "step" not in agent.critic.optimizer.__dict__
    for part in ("sampling", "forward", "backward", "optimiser step", "target update", "gradient threshold"):
        assert timer.seconds[part] > 0, part


def test_report_has_every_column(tmp_path):
    result = updates.measure_lesson(LESSONS[LESSON], TINY)
    assert all(math.isfinite(value) for value in result.losses.values()) and "critic" in result.losses
    # the course's update has every part (its rates cost no hook); the plain update has no gradient threshold
    assert set(result.split_s) == set(updates.PARTS)
    assert set(result.plain_split_s) == set(updates.PARTS) - {"gradient threshold"}
    assert sum(result.split_s.values()) == pytest.approx(result.split_total_s)
    assert sum(result.plain_split_s.values()) == pytest.approx(result.plain_split_total_s)
    assert result.flops > 0 and result.gemm_rate > 0 and result.limit_s > 0
    text = updates.report([result], TINY, seconds=1.0)
    lines = text.splitlines()
    headers = [line for line in lines if line.startswith("| lesson |")]
    assert len(headers) == 3
    tables = (updates.SUMMARY_COLUMNS, updates.SPLIT_COLUMNS, update_threads_columns())
    for header, columns in zip(headers, tables, strict=True):
        cells = [cell.strip() for cell in header.strip("|").split("|")]
        assert cells == list(columns)
    rows = [line for line in lines if line.startswith((f"| {LESSON} |", f"| {LESSON}, plain |"))]
    widths = [len(tables[0]), len(tables[1]), len(tables[1]), len(tables[2])]
    assert [row.count("|") - 1 for row in rows] == widths
    assert text.startswith(updates.HEADING) and torch.__version__ in text


def test_command_line_writes_the_report(tmp_path, capsys):
    out = tmp_path / "updates.md"
    assert updates.main(["--lessons", LESSON, "--updates", "2", "--repeats", "1", "--output", str(out)]) == 0
    assert out.read_text().strip() == capsys.readouterr().out.strip()
    with pytest.raises(SystemExit):
        updates.main(["--lessons", "no_such_lesson"])


def update_threads_columns() -> tuple[str, ...]:
    return sys.modules["update_report"].THREAD_COLUMNS


def _parameters(agent) -> dict[str, torch.Tensor]:
    return {name: value.detach().clone() for name, value in agent.policy.state_dict().items()}


def test_the_thread_check_compares_two_thread_counts_and_restores_the_agent(built, monkeypatch):
    agent, _ = built
    threads = sys.modules["update_threads"]
    before = _parameters(agent)
    check = threads.thread_check(agent, updates=2)
    assert check.repeatable and check.updates == 2  # two whole rounds of TD3's policy delay
    assert all(torch.equal(before[k], v) for k, v in _parameters(agent).items())  # the agent as it was
    assert torch.get_num_threads() == 1
    train = agent.train

    def drifting(*args, **kwargs):  # a stand-in for MKL splitting a product's sums at two threads
        train(*args, **kwargs)
        if torch.get_num_threads() == 2:
            with torch.no_grad():
                next(agent.actor.parameters()).add_(1e-6)

    monkeypatch.setattr(agent, "train", drifting)
    drifted = threads.thread_check(agent, updates=2)
    assert drifted.repeatable and not drifted.same and drifted.max_difference == pytest.approx(1e-6, rel=0.1)
    assert str(drifted).startswith("no (")
    assert all(torch.equal(before[k], v) for k, v in _parameters(agent).items())
