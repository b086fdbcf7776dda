"""Test setup: torch as the course runs it (one thread, subnormal floats flushed), set once."""

from course_lib import configure_torch

configure_torch()
