"""The evaluators of this machine: the interface every backend shares (an evaluator evaluates
parameter vectors on their seeds, in the order of the tasks, and is closed, or used with
``with``), backend ``"none"`` (:class:`InProcessEvaluator`) and backend ``"processes"``
(:class:`ProcessEvaluator`, a pool whose workers ignore Ctrl-C, which the driver handles).

``submit(param_vectors, seeds)`` hands the same work over and returns at once with a handle
whose ``get()`` gives what ``evaluate`` would have: the process pool starts on it while the
caller goes on (the ES loop trains its TD3 agent meanwhile); an evaluator without workers of
its own evaluates when ``get()`` is called. The results are the same either way."""

from __future__ import annotations

import os
import pathlib
import pickle
import tempfile

import numpy as np

from ...torch_setup import configure_torch, torch_threads
from .runner import PolicyRunner, Transitions, _actor_bytes, _actor_from_bytes, _serialise_env_fn, actor_copy

__all__ = ["InProcessEvaluator", "Pending", "ProcessEvaluator"]


class Pending:
    """Work handed to an evaluator: ``get()`` waits for it and returns its results (once)."""

    def __init__(self, get):
        self._get = get

    def get(self) -> list[tuple[list[float], Transitions]]:
        return self._get()


class _Evaluator:
    backend = "?"

    def evaluate(self, param_vectors, seeds) -> list[tuple[list[float], Transitions]]:
        raise NotImplementedError

    def submit(self, param_vectors, seeds) -> Pending:
        """The work of :meth:`evaluate`, handed over; here done when the handle's ``get()`` is
        called (a backend with workers of its own starts on it at once)."""
        tasks = self._tasks(param_vectors, seeds)  # checked now, as evaluate would
        return Pending(lambda: self.evaluate([p for p, _ in tasks], [s for _, s in tasks]))

    def close(self, abort: bool = False) -> None:
        """Free the workers; ``abort`` drops work still queued (leaving on an error or Ctrl-C)."""

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        self.close(abort=exc_type is not None)

    @staticmethod
    def _tasks(param_vectors, seeds) -> list[tuple[np.ndarray, list[int]]]:
        param_vectors = np.asarray(param_vectors, dtype=np.float32)
        if param_vectors.ndim != 2:
            raise ValueError(f"param_vectors must be 2-D (individuals, parameters), got shape {param_vectors.shape}.")
        if len(seeds) != len(param_vectors):
            raise ValueError(f"{len(param_vectors)} parameter vectors but {len(seeds)} seed lists.")
        return [(p, [int(s) for s in np.atleast_1d(sd)]) for p, sd in zip(param_vectors, seeds, strict=True)]


class InProcessEvaluator(_Evaluator):
    """Backend ``"none"``: evaluates one individual after the other in this process."""

    backend = "none"

    def __init__(self, env_fn, actor, max_steps: int):
        self.runner = PolicyRunner(env_fn, actor_copy(actor), max_steps)

    def evaluate(self, param_vectors, seeds):
        with torch_threads(1):  # what the workers use
            return [self.runner.run(p, s) for p, s in self._tasks(param_vectors, seeds)]

    def close(self, abort: bool = False):
        self.runner.close()


_WORKER: PolicyRunner | None = None
_WORKER_ERROR: str | None = None


def _init_worker(setup_path: str) -> None:
    # A failing initializer would make the pool start replacement workers forever: keep the
    # error and report it from the first task instead.
    global _WORKER, _WORKER_ERROR
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # see _WorkersIgnoreCtrlC; also where it could not block Ctrl-C
    configure_torch(1)  # as the driver runs torch (one thread, subnormals flushed): the same numbers
    try:
        with open(setup_path, "rb") as f:  # written by this run's driver (ProcessEvaluator), only for it
            env_fn_blob, actor_blob, max_steps = pickle.load(f)
        _WORKER = PolicyRunner(pickle.loads(env_fn_blob), _actor_from_bytes(actor_blob), max_steps)
    except BaseException as exc:
        _WORKER_ERROR = f"{type(exc).__name__}: {exc}"


def _run_task(task):
    if _WORKER is None:
        raise RuntimeError(f"An evaluation worker could not build its env and actor: {_WORKER_ERROR}")
    params, seeds = task
    return _WORKER.run(params, seeds)


class _WorkersIgnoreCtrlC:
    """Processes started inside the block ignore Ctrl-C, and the driver still gets a Ctrl-C that
    came meanwhile, once the block ends.

    A terminal's Ctrl-C reaches the whole process group; the driver, which says how to resume,
    ends its workers itself. In the block SIGINT is ignored (a started program keeps an ignored
    signal ignored, and Python then installs no handler of its own) and blocked (on Linux a
    blocked signal stays pending even while ignored); on leaving, the driver's handler is put
    back first, then the signal unblocked. Off the main thread the block does nothing; where
    signals cannot be blocked (Windows) it only ignores.
    """

    def __enter__(self):
        import signal
        import threading

        self._previous = None
        if threading.current_thread() is not threading.main_thread():
            return self
        self._block = hasattr(signal, "pthread_sigmask")
        if self._block:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        self._previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        return self

    def __exit__(self, *exc):
        import signal

        if self._previous is None:
            return
        signal.signal(signal.SIGINT, self._previous)
        if self._block:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # a Ctrl-C held meanwhile arrives now


class ProcessEvaluator(_Evaluator):
    """Backend ``"processes"``: a pool of ``num_workers`` processes (``spawn`` or ``forkserver``).

    Fork is not offered: a forked child inherits torch's thread pools and locks mid-state.
    Workers start once (importing torch takes seconds) and are reused every generation.
    """

    backend = "processes"

    def __init__(self, env_fn, actor, max_steps: int, num_workers: int = 2, context: str = "spawn"):
        import multiprocessing as mp

        if context not in ("spawn", "forkserver"):
            raise ValueError(f"context must be 'spawn' or 'forkserver', got {context!r}.")
        env_blob = _serialise_env_fn(env_fn, self.backend)
        blob = _actor_bytes(actor_copy(actor))
        self.num_workers = int(num_workers)
        self._pool = None
        # The workers read their env and actor from a file: with arguments that small, starting
        # the pool only starts the processes (it does not wait for each to read its arguments),
        # so the moment in which Ctrl-C is held back from the driver is short.
        fd, self._setup_path = tempfile.mkstemp(prefix="course_lib-workers-", suffix=".pkl")
        with os.fdopen(fd, "wb") as f:
            pickle.dump((env_blob, blob, max_steps), f)
        try:
            with _WorkersIgnoreCtrlC():
                self._pool = mp.get_context(context).Pool(
                    self.num_workers, initializer=_init_worker, initargs=(self._setup_path,)
                )
        except BaseException:  # Ctrl-C while the workers started: none is left running
            self.close(abort=True)
            raise

    def evaluate(self, param_vectors, seeds):
        # map keeps the order of the tasks; chunks of one balance uneven episode lengths
        return self._pool.map(_run_task, self._tasks(param_vectors, seeds), chunksize=1)

    def submit(self, param_vectors, seeds) -> Pending:
        """The work of :meth:`evaluate`, queued on the pool at once; ``get()`` waits for it."""
        return Pending(self._pool.map_async(_run_task, self._tasks(param_vectors, seeds), chunksize=1).get)

    def close(self, abort: bool = False):
        if self._pool is not None:
            if abort:  # leaving on an error or Ctrl-C: the queued episodes are not wanted
                self._pool.terminate()
            else:
                self._pool.close()
            self._pool.join()
            self._pool = None
        if getattr(self, "_setup_path", None):
            pathlib.Path(self._setup_path).unlink(missing_ok=True)
            self._setup_path = None


def default_num_workers(n_tasks: int, reserve: int = 0) -> int:
    """Workers for ``n_tasks`` tasks: the CPU count less ``reserve`` (the cores kept for the
    training process), at least one, at most ``n_tasks``."""
    return max(1, min((os.cpu_count() or 1) - int(reserve), int(n_tasks)))
