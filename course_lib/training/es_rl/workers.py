"""Population evaluation for the evolution-strategy trainer, in-process or in parallel.

Every backend has one interface::

    with make_evaluator("processes", env_fn, actor, max_steps, num_workers=2) as ev:
        results = ev.evaluate(param_vectors, seeds)   # one (returns, Transitions) per vector

``param_vectors[i]`` is a flat parameter vector of the actor (the order of
``torch.nn.utils.parameters_to_vector(actor.parameters())``) and ``seeds[i]`` the reset seeds of
its greedy episodes, one per episode. An episode depends only on its parameters and its seed,
never on which worker runs it, and results come back in the order of the tasks, so every backend
returns identical results. On a Ray cluster of several machines that holds as long as they run
the same library versions on the same kind of CPU (torch and MuJoCo may round differently on
another).

Backends
--------
``"none"``       in this process (its own env and actor copy; the agent's actor is untouched).
``"processes"``  a :mod:`multiprocessing` pool (``spawn`` or ``forkserver`` context); each worker
                 builds its env and its actor copy once, then receives parameter vectors as numpy.
                 The env factory travels by value (cloudpickle), so a lambda or a function defined
                 in a notebook works.
``"ray"``        Ray actors (optional dependency, imported only when chosen), each needing one CPU.
                 ``address`` names a running cluster (``"<head-ip>:6379"``, what ``ray start
                 --head`` prints; ``"auto"``: the one ``ray start`` started on this machine); left
                 out, the ``RAY_ADDRESS`` environment variable names it, as for Ray's own tools.
                 With neither (or ``"local"``), a local Ray runtime with ``num_workers`` CPUs is
                 started for the evaluator and stopped with it. A driver that joined a cluster
                 only disconnects when closed; the cluster keeps running. Every machine of the
                 cluster needs the course installed (``pip install -r environment.txt``).

Workers run torch with one thread: the course's networks are small, and processes that each
start several threads only fight over the cores.

Modules
-------
:mod:`~course_lib.training.es_rl.runner` holds what every worker runs (the env factory, the actor
copy, :class:`PolicyRunner`), :mod:`~course_lib.training.es_rl.evaluators` the evaluators of this
machine (``"none"``, ``"processes"``) and :mod:`~course_lib.training.es_rl.ray_backend` the Ray
backend; all of them are importable from here, where :func:`make_evaluator` chooses among them.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import torch as th

from .evaluators import InProcessEvaluator, ProcessEvaluator, default_num_workers
from .evaluators import _init_worker as _init_worker
from .evaluators import _run_task as _run_task
from .ray_backend import CONNECT_TIMEOUT_S as CONNECT_TIMEOUT_S
from .ray_backend import RayEvaluator, check_ray_address, ray_address
from .runner import EnvMaker, PolicyRunner, Transitions, actor_copy, make_env_fn
from .runner import _actor_bytes as _actor_bytes

__all__ = [
    "BACKENDS",
    "EnvMaker",
    "Transitions",
    "PolicyRunner",
    "InProcessEvaluator",
    "ProcessEvaluator",
    "RayEvaluator",
    "make_env_fn",
    "make_evaluator",
    "ray_address",
    "check_ray_address",
    "actor_copy",
]


BACKENDS = ("none", "processes", "ray")


def make_evaluator(
    backend: str,
    env_fn: Callable[[], gym.Env],
    actor: th.nn.Module,
    max_steps: int,
    num_workers: int | None = None,
    context: str = "spawn",
    n_tasks: int | None = None,
    address: str | None = None,
) -> Any:
    """The evaluator of ``backend`` (see the module docstring); close it (or use ``with``) when done.

    ``env_fn`` may also be a gym env id. ``num_workers`` defaults to one worker per CPU, at most
    ``n_tasks`` (on a Ray cluster: per CPU of the cluster). ``address`` names the Ray cluster of
    the ``"ray"`` backend (default: ``$RAY_ADDRESS``, else a local runtime); the other backends
    take none.
    """
    backend = backend.lower()
    env_fn = make_env_fn(env_fn)
    if address is not None and backend != "ray":
        raise ValueError(f"address names a Ray cluster: it goes with backend 'ray', not {backend!r}.")
    if backend == "ray":
        return RayEvaluator(env_fn, actor, max_steps, num_workers, address=address, n_tasks=n_tasks)
    if backend == "none":
        return InProcessEvaluator(env_fn, actor, max_steps)
    # one core stays with the training process, which runs the TD3 update while the workers evaluate
    workers = num_workers or default_num_workers(n_tasks or os.cpu_count() or 1, reserve=1)
    if backend == "processes":
        return ProcessEvaluator(env_fn, actor, max_steps, workers, context)
    raise ValueError(f"Unknown parallel backend {backend!r}; choose one of {BACKENDS}.")
