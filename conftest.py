"""Test-wide settings: short mode for the notebooks, headless rendering, quiet viewers.

These are set at import time: pytest loads this root-level file before it collects the tests and
the notebooks (and before nbval starts their kernels, which inherit the environment), also when
only one notebook is named on the command line.
"""

import os

os.environ.setdefault("COURSE_SHORT", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("RERUN_NOTEBOOK_ASSET", "serve-local")
os.environ.setdefault("MPLBACKEND", "Agg")

import torch  # noqa: E402

# The course's networks are small: one thread is faster than two that fight over two cores.
torch.set_num_threads(1)
