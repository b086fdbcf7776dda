"""Test-wide settings: short mode for the notebooks, MuJoCo's renderer, quiet viewers.

These are set at import time: pytest loads this root-level file before it collects the tests and
the notebooks (and before nbval starts their kernels, which inherit the environment), also when
only one notebook is named on the command line. MuJoCo's renderer (``MUJOCO_GL``) is chosen for
the machine by :func:`course_lib.configure_rendering`, as for a learner (EGL on a headless Linux
machine that has it).
"""

import os

os.environ.setdefault("COURSE_SHORT", "1")
os.environ.setdefault("RERUN_NOTEBOOK_ASSET", "serve-local")
os.environ.setdefault("MPLBACKEND", "Agg")

from course_lib.rendering import configure_rendering  # noqa: E402

configure_rendering()  # before anything imports mujoco; sets MUJOCO_GL for the notebooks' kernels too

import torch  # noqa: E402

# The course's networks are small: one thread is faster than two that fight over two cores.
torch.set_num_threads(1)
