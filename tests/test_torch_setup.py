"""configure_torch: the one place that sets torch's threads and subnormal handling."""

import os
import subprocess
import sys

import pytest
import torch

from course_lib import configure_torch


def test_import_changes_nothing_in_torch():
    code = (
        "import torch; torch.set_num_threads(2); import course_lib; "
        "assert torch.get_num_threads() == 2, torch.get_num_threads(); "
        "x = torch.tensor([1e-40]); assert float(x * 1.0) != 0.0"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_configure_torch_sets_threads_and_flushes_subnormals(monkeypatch):
    before = torch.get_num_threads()
    try:
        monkeypatch.setenv("COURSE_TORCH_THREADS", "2")
        assert configure_torch() == 2 and torch.get_num_threads() == 2
        assert configure_torch(1) == 1 and torch.get_num_threads() == 1
        assert float(torch.tensor([1e-40]) * 1.0) == 0.0
    finally:
        configure_torch(before)


def test_bad_thread_counts_are_refused(monkeypatch):
    monkeypatch.setenv("COURSE_TORCH_THREADS", "many")
    with pytest.raises(ValueError, match="COURSE_TORCH_THREADS='many'"):
        configure_torch()
    with pytest.raises(ValueError, match="at least one thread"):
        configure_torch(0)


def test_portable_floats_are_asked_for_by_argument_or_variable(monkeypatch):
    from course_lib.torch_setup import environment_portable_floats, portable_floats_set

    for variable in ("MKL_CBWR", "ATEN_CPU_CAPABILITY"):  # unset here, and after the test as before it:
        monkeypatch.setenv(variable, "")  # setenv records the value before (or its absence) for the teardown;
        monkeypatch.delenv(variable)  # a delenv of an unset variable would record nothing, and configure_torch sets it
    for raw, on in (("", False), ("0", False), ("off", False), ("1", True), ("Yes", True)):
        monkeypatch.setenv("COURSE_PORTABLE_FLOATS", raw)
        assert environment_portable_floats() is on
    monkeypatch.setenv("COURSE_PORTABLE_FLOATS", "maybe")
    with pytest.raises(ValueError, match="COURSE_PORTABLE_FLOATS='maybe'.*1 or 0"):
        configure_torch(1)
    monkeypatch.delenv("COURSE_PORTABLE_FLOATS")
    configure_torch(1)
    assert "MKL_CBWR" not in os.environ and "ATEN_CPU_CAPABILITY" not in os.environ  # not the default: it costs speed
    assert not portable_floats_set()
    configure_torch(1, portable_floats=True)
    assert os.environ["MKL_CBWR"] == "COMPATIBLE"  # for this process's MKL and those it starts
    assert os.environ["ATEN_CPU_CAPABILITY"] == "default"  # and torch's baseline kernels
    assert portable_floats_set()  # what a published agent's record states
    monkeypatch.setenv("MKL_CBWR", "AVX2")
    with pytest.raises(ValueError, match="MKL_CBWR='AVX2' is set"):
        configure_torch(1, portable_floats=True)
    monkeypatch.setenv("MKL_CBWR", "COMPATIBLE")
    monkeypatch.setenv("ATEN_CPU_CAPABILITY", "avx2")
    with pytest.raises(ValueError, match="ATEN_CPU_CAPABILITY='avx2' is set"):
        configure_torch(1, portable_floats=True)
