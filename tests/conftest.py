"""Test-wide settings: short mode for the notebooks, headless rendering, quiet viewers.

These are set at import time: pytest loads this file before it collects (and nbval starts
kernels for) the notebooks, and the kernels inherit the environment.
"""

import os

os.environ.setdefault("COURSE_SHORT", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("RERUN_NOTEBOOK_ASSET", "serve-local")
os.environ.setdefault("MPLBACKEND", "Agg")

import torch  # noqa: E402

# The course's networks are small: one thread is faster than two that fight over two cores.
torch.set_num_threads(1)
