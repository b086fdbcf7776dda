"""Backend ``"ray"``: which Ray cluster an evaluator joins (:func:`ray_address`, from the
argument or ``$RAY_ADDRESS``), the check that it answers before anything is built for it
(:func:`check_ray_address`, without importing Ray), and :class:`RayEvaluator`, whose Ray actors
each run a :class:`~course_lib.training.es_rl.runner.PolicyRunner` on one CPU."""

from __future__ import annotations

import os
import pickle
import socket
import warnings

from ... import settings
from ...settings import RAY_ADDRESS_VARIABLE, is_ray_address
from ...torch_setup import configure_torch
from .evaluators import Pending, _Evaluator, default_num_workers
from .runner import PolicyRunner, _actor_bytes, _actor_from_bytes, _serialise_env_fn, actor_copy

__all__ = ["RayEvaluator", "ray_address", "check_ray_address"]


def _import_ray():
    try:
        import ray
    except ImportError:
        raise ImportError(
            "parallel_backend='ray' needs Ray, an optional dependency: pip install 'ray' "
            "(or use parallel_backend='processes', which needs nothing extra)."
        ) from None
    return ray


class _RayRunner:
    """The Ray actor class body (wrapped with ``ray.remote`` on first use)."""

    def __init__(self, env_fn_blob: bytes, actor_blob: bytes, max_steps: int):
        configure_torch(1)  # as the driver runs torch (one thread, subnormals flushed): the same numbers
        self.runner = PolicyRunner(pickle.loads(env_fn_blob), _actor_from_bytes(actor_blob), max_steps)

    def run(self, params, seeds):
        return self.runner.run(params, seeds)


CONNECT_TIMEOUT_S = 5.0  # for the TCP check of a named cluster before Ray, which retries for minutes


def ray_address(address: str | None = None) -> tuple[str | None, str]:
    """The Ray cluster an evaluator joins and where it was named: ``(address, source)``.

    ``address`` if given, else ``$RAY_ADDRESS`` if set and non-empty
    (:func:`course_lib.settings.ray_address`, a :class:`ValueError` for a value that is no
    address), else ``(None, "")``: no cluster is named and a local runtime is started.
    ``"local"`` also means no cluster.
    """
    source = "the address argument"
    if address is None:
        address, source = settings.ray_address(), f"${RAY_ADDRESS_VARIABLE}"
    if address is not None:
        address = address.strip()
    if not address or address == "local":
        return None, ""
    return address, source


def _unreachable(address: str, source: str, why: str) -> str:
    unset = f" (unset {RAY_ADDRESS_VARIABLE} for that)" if source.startswith("$") else ""
    return (
        f"Cannot reach a Ray cluster at {address!r}, named by {source}: {why.rstrip('.')}. Start one with "
        "`ray start --head` on its head machine (join others with `ray start --address=<head-ip>:6379`) "
        f"and pass the address it prints, or name no cluster{unset} to evaluate on a local Ray runtime."
    )


def _check_reachable(address: str, source: str, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """Raise ConnectionError at once when nothing listens at ``host:port`` (``ray.init`` would retry
    for many minutes). Addresses that are not ``host:port`` (``"auto"``) are left to Ray."""
    host, sep, port = address.split("://", 1)[-1].rpartition(":")
    if not sep or not port.isdigit() or not host:
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise ConnectionError(_unreachable(address, source, f"no answer on TCP port {port} ({exc})")) from exc


def check_ray_address(
    address: str | None = None, timeout_s: float = CONNECT_TIMEOUT_S, named_by: str | None = None
) -> str | None:
    """Check a Ray cluster's address before anything is built for it: returns the address that
    :func:`ray_address` resolves (``None``: no cluster named, a local runtime is started).

    ``host:port`` (or ``ray://host:port``) must answer a TCP connection within ``timeout_s``,
    else :class:`ConnectionError`; ``"auto"`` is left to Ray; any other form raises
    :class:`ValueError`; Ray is not imported. ``named_by`` is what the messages say named
    the address (a command-line option, say) when it is given.
    """
    resolved, source = ray_address(address)
    if address is not None and named_by:
        source = named_by
    if resolved is None or resolved == "auto":
        return resolved
    if not is_ray_address(resolved):
        raise ValueError(
            f"The Ray cluster address {resolved!r}, named by {source}, is not HOST:PORT (a port from 1 to 65535): pass "
            "what `ray start --head` prints (<head-ip>:6379), 'auto' for the cluster `ray start` started on this "
            "machine, or 'local' for a local Ray runtime."
        )
    _check_reachable(resolved, source, timeout_s)
    return resolved


def _connect_ray(ray, address: str, source: str) -> None:
    from ray.exceptions import AuthenticationError

    _check_reachable(address, source)
    try:
        ray.init(address=address, log_to_driver=False)
    except (ConnectionError, RuntimeError, AuthenticationError) as exc:
        if ray.is_initialized():
            ray.shutdown()
        chain, e = [], exc
        while e is not None and len(chain) < 10:
            chain.append(e)
            e = e.__cause__ or e.__context__
        # Ray's retry loop reports the AuthenticationError of its last try inside a RuntimeError's text
        if any(isinstance(e, AuthenticationError) or "InvalidAuthToken" in str(e) for e in chain):
            raise ConnectionError(
                f"The Ray cluster at {address!r}, named by {source}, asks for an authentication token: set "
                "RAY_AUTH_MODE=token for this process too (before it imports Ray), with the cluster's token in "
                f"~/.ray/auth_token or RAY_AUTH_TOKEN. Ray said: {exc}"
            ) from exc
        raise ConnectionError(_unreachable(address, source, f"{type(exc).__name__}: {exc}")) from exc


class RayEvaluator(_Evaluator):
    """Backend ``"ray"``: ``num_workers`` Ray actors, each with its env and actor copy and one CPU.

    ``address`` (else ``$RAY_ADDRESS``) names a running cluster to join with
    ``ray.init(address=...)``; with neither, a local runtime with ``num_cpus=num_workers`` is
    started. A runtime this process already has (``ray.init`` called before) is used as it is.
    :meth:`close` kills the actors and shuts down only what this evaluator started or joined
    (``ray.shutdown()``, which for a joined cluster only disconnects). ``num_workers=None``: one
    actor per CPU of the cluster (locally: of this machine), at most ``n_tasks``. A cluster that
    cannot be reached raises :class:`ConnectionError` within seconds, naming the address.
    """

    backend = "ray"

    def __init__(
        self,
        env_fn,
        actor,
        max_steps: int,
        num_workers: int | None = 2,
        address: str | None = None,
        n_tasks: int | None = None,
    ):
        ray = _import_ray()
        env_blob = _serialise_env_fn(env_fn, self.backend)
        self._ray = ray
        self._workers = []
        self.address, source = ray_address(address)
        self._owns = not ray.is_initialized()  # else: this process's runtime, whoever set it up, stays
        if self._owns and self.address is None:
            num_workers = num_workers or default_num_workers(n_tasks or os.cpu_count() or 1)
            ray.init(address="local", num_cpus=int(num_workers), include_dashboard=False, log_to_driver=False)
        elif self._owns:
            _connect_ray(ray, self.address, source)
        try:
            cpus = int(ray.cluster_resources().get("CPU", 0))
            if num_workers is None:
                num_workers = max(1, min(cpus, int(n_tasks)) if n_tasks else cpus)
            self.num_workers = int(num_workers)
            if self.num_workers > cpus:
                warnings.warn(
                    f"{self.num_workers} Ray workers asked, each needing a CPU, but the Ray runtime has {cpus} CPUs: "
                    "the evaluation waits until the others get one. Ask for fewer workers or add machines.",
                    stacklevel=2,
                )
            blob = ray.put(_actor_bytes(actor_copy(actor)))
            remote = ray.remote(num_cpus=1)(_RayRunner)
            self._workers = [remote.remote(env_blob, blob, max_steps) for _ in range(self.num_workers)]
        except BaseException:
            self.close()  # no `with` block closes an evaluator whose constructor failed
            raise

    def evaluate(self, param_vectors, seeds):
        return self.submit(param_vectors, seeds).get()

    def submit(self, param_vectors, seeds) -> Pending:
        """The work of :meth:`evaluate`, sent to the Ray actors at once; ``get()`` waits for it."""
        tasks = self._tasks(param_vectors, seeds)
        futures = [self._workers[i % len(self._workers)].run.remote(p, s) for i, (p, s) in enumerate(tasks)]
        return Pending(lambda: self._ray.get(futures))  # in the order of the tasks

    def close(self, abort: bool = False):
        ray = self._ray
        for w in getattr(self, "_workers", []):
            ray.kill(w)
        self._workers = []
        if getattr(self, "_owns", False) and ray.is_initialized():
            ray.shutdown()
            self._owns = False
