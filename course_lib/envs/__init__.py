"""The course's environments, one module each (Gymnasium envs; each lesson's record registers
its env, see :func:`course_lib.lessons.register_envs`)."""

from __future__ import annotations

from .water_tank import WaterTankEnv

__all__ = ["WaterTankEnv"]  # the MuJoCo envs load by their modules (they import MuJoCo)
